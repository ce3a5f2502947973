// Scale and place independence (issue 19, class 1): the same part in metres, millimetres or
// kilometres, or a million units from the origin, gives the same mesh up to that transform: the
// same node and hex counts, nodes at the transformed positions, the same scaled Jacobians.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "geometry/shapes.hpp"
#include "src/pipeline/pipeline.hpp"
#include "src/quality.hpp"

namespace hf {
namespace {

SurfaceMesh scaled(SurfaceMesh s, double scale, const Vec3& shift) {
  for (Vec3& v : s.vertices) v = scale * v + shift;
  return s;
}

PipelineResult mesh_of(const SurfaceMesh& s, int cells, bool skip_smoothing) {
  PipelineOptions o;
  o.grid.cells_along_longest = cells;
  o.threads = 1;
  o.skip_smoothing = skip_smoothing;
  return run_pipeline(s, o);
}

struct Transform {
  double scale;
  Vec3 shift;
  std::string name;
};

const Transform kTransforms[] = {{1e-3, Vec3::Zero(), "x 1e-3 (mm in metres)"},
                                 {1e3, Vec3::Zero(), "x 1e3"},
                                 {1.0, Vec3(1e6, -1e6, 1e6), "+ 1e6"},
                                 {1e-3, Vec3(1e3, 0, 0), "x 1e-3 + 1e3"}};

// The reference is the part as generated (about 2 units, at the origin). Tolerances: per hex and
// for the smallest scaled Jacobian, and node positions relative to the diagonal.
void expect_same_mesh_up_to(const PipelineResult& ref, const PipelineResult& r, const Transform& t,
                            double sj_tolerance, double min_sj_tolerance, double position_tolerance_relative) {
  ASSERT_EQ(r.mesh.node_count(), ref.mesh.node_count()) << t.name;
  ASSERT_EQ(r.mesh.hex_count(), ref.mesh.hex_count()) << t.name;
  double sj_diff = 0.0, pos_diff = 0.0;
  for (int h = 0; h < ref.mesh.hex_count(); ++h) {
    EXPECT_EQ(r.mesh.hexes[h], ref.mesh.hexes[h]) << t.name << " hex " << h;
    sj_diff = std::max(sj_diff, std::abs(r.quality.per_hex[h].scaled_jacobian - ref.quality.per_hex[h].scaled_jacobian));
  }
  const Box3 b = bounding_box(ref.surface);
  const double diagonal = b.diagonal();
  for (int v = 0; v < ref.mesh.node_count(); ++v)
    pos_diff = std::max(pos_diff, ((r.mesh.positions[v] - t.shift) / t.scale - ref.mesh.positions[v]).norm() / diagonal);
  // The measured differences, so that a tolerance can be judged against what holds (README, issue 19).
  std::printf("[ scale    ] %-22s SJ per hex %.2e, min SJ %.2e, positions %.2e of the diagonal\n", t.name.c_str(),
              sj_diff, std::abs(r.quality.scaled_jacobian.min - ref.quality.scaled_jacobian.min), pos_diff);
  EXPECT_LE(sj_diff, sj_tolerance) << t.name;
  EXPECT_LE(pos_diff, position_tolerance_relative) << t.name;
  EXPECT_NEAR(r.quality.scaled_jacobian.min, ref.quality.scaled_jacobian.min, min_sj_tolerance) << t.name;
}

// Everything before smoothing (grid, characteristic nodes, enveloping, the starting geometry) is
// the same up to the transform to a small multiple of the rounding in the input: e = half an ulp of
// the largest transformed coordinate relative to the transformed diagonal (what the transform itself
// rounds), or of 1.0 when that is smaller (what the arithmetic rounds in any case). e = 1.1e-16 for
// x 1e-3 and x 1e3; 1.9e-11 at 10^6 from the origin, where the part's coordinates are rounded to
// 1.2e-10. Measured (l_block, 10 cells, session 7): positions within 4.2 e, scaled Jacobians
// within 51 e (x 1e3: 5.0e-15; + 1e6: 9.9e-10). The limits are 20 e and 200 e: a fixed 1e-9 would
// be loose by 10^5 for a pure scale and, at 10^6, barely above what holds (9.9e-10).
double input_rounding(const SurfaceMesh& part, const Transform& t) {
  const Box3 b = bounding_box(scaled(part, t.scale, t.shift));
  const double largest = std::max(b.lo.cwiseAbs().maxCoeff(), b.hi.cwiseAbs().maxCoeff());
  const double transform = 0.5 * (std::nextafter(largest, 2 * largest) - largest) / b.diagonal();
  return std::max(transform, 0.5 * std::numeric_limits<double>::epsilon());
}

TEST(Scale, StartingMeshIsTheSameAtAnyScaleAndPlace) {
  const SurfaceMesh part = shapes::generate_shape("l_block");
  const PipelineResult ref = mesh_of(part, 10, true);
  ASSERT_GT(ref.mesh.hex_count(), 0);
  for (const Transform& t : kTransforms) {
    const PipelineResult r = mesh_of(scaled(part, t.scale, t.shift), 10, true);
    const double e = input_rounding(part, t);
    expect_same_mesh_up_to(ref, r, t, 200 * e, 200 * e, 20 * e);
  }
}

// The smoothed mesh: the same connectivity always. Bit for bit the same geometry (1e-12) when the
// transform is exact in binary (x 2, x 2^-10: the smoother works in the part's unit frame,
// solvers/normalized_domain.hpp). A decimal scale or a far place perturbs the input by rounding
// (1e-16 of the part; 1e-10 at 10^6 from the origin), and the smoother's stopping rules (Ceres'
// function tolerance 1e-5, the tail rule's 1e-4) turn that into differences of the size of its
// convergence tolerance: measured 2.5e-3 per hex in scaled Jacobian for x 1e-3, 1.8e-2 for + 1e6,
// 3.9e-4 in the smallest one; they shrink with a tighter --function-tolerance (to 3.8e-4 and
// 1.7e-3 at 1e-12), so they are the solver's tolerance, not a scale-dependent tolerance.
// Measured again (session 7, l_block, 10 cells, without the worst-hex phase): per hex SJ 2.5e-3
// (x 1e-3), 1.3e-3 (x 1e3), 1.9e-2 (+ 1e6), 8.7e-3 (x 1e-3 + 1e3); smallest SJ within 3.9e-4;
// positions within 3.1e-4 of the diagonal. The worst-hex phase (solvers/worst_hex.cpp, in the
// default preset) depends on the worst frames only, so the nodes of its region are weakly
// determined and the rounding moves them up to 5.8e-3 of the diagonal (about 0.1 cell here,
// measured) while the quality figures stay within the tolerances below. Session 12: with the nodes
// one hex ring around the starting tangle freed (solvers/smoothing_setup.cpp) the Oddy phase ends
// less determined (without the worst-hex phase: per hex SJ 0.09-0.11, smallest 1.4e-2), and the
// worst-hex phase, its free nodes now weakly anchored, brings that to per hex SJ 1.5e-2-4.6e-2,
// smallest SJ within 1.0e-3, positions within 3.2e-3-1.5e-2 of the diagonal (l_block's worst
// hexes lie at the tangle); hence 2e-2 for positions.
TEST(Scale, SmoothedMeshIsTheSameAtAnyScaleAndPlace) {
  const SurfaceMesh part = shapes::generate_shape("l_block");
  const PipelineResult ref = mesh_of(part, 10, false);
  ASSERT_GT(ref.mesh.hex_count(), 0);
  const Transform exact[] = {{2.0, Vec3::Zero(), "x 2"}, {std::ldexp(1.0, -10), Vec3::Zero(), "x 2^-10"}};
  for (const Transform& t : exact)
    expect_same_mesh_up_to(ref, mesh_of(scaled(part, t.scale, t.shift), 10, false), t, 1e-12, 1e-12, 1e-12);
  for (const Transform& t : kTransforms)
    expect_same_mesh_up_to(ref, mesh_of(scaled(part, t.scale, t.shift), 10, false), t, 0.05, 2e-3, 2e-2);
}

// The reproduction of the issue: a 1 mm cube given in metres, at the default 24 cells, and a unit
// cube at x = 1e9; both used to stop in the distance field (an OpenVDB ArithmeticError, "surface too
// large for voxel size").
TEST(Scale, MillimetreCubeInMetresAndFarCubeMesh) {
  PipelineOptions unsmoothed;  // the default 24 cells; the field and the grid are what failed
  unsmoothed.skip_smoothing = true;
  const PipelineResult ref = run_pipeline(shapes::box({0, 0, 0}, {1, 1, 1}), unsmoothed);
  const PipelineResult mm = run_pipeline(shapes::box({0, 0, 0}, {1e-3, 1e-3, 1e-3}), unsmoothed);
  EXPECT_EQ(mm.mesh.hex_count(), ref.mesh.hex_count());
  EXPECT_NEAR(mm.quality.scaled_jacobian.min, ref.quality.scaled_jacobian.min, 1e-9);
  PipelineOptions coarse;
  coarse.grid.cells_along_longest = 8;
  const PipelineResult unit = run_pipeline(shapes::box({0, 0, 0}, {1, 1, 1}), coarse);
  const PipelineResult tiny = run_pipeline(shapes::box({0, 0, 0}, {1e-12, 1e-12, 1e-12}), coarse);
  EXPECT_EQ(tiny.mesh.hex_count(), unit.mesh.hex_count());
  EXPECT_NEAR(tiny.quality.scaled_jacobian.min, unit.quality.scaled_jacobian.min, 1e-6);
  const PipelineResult far = run_pipeline(shapes::box({1e9, 0, 0}, {1e9 + 1, 1, 1}), coarse);
  EXPECT_EQ(far.mesh.hex_count(), unit.mesh.hex_count());
  EXPECT_GT(far.quality.scaled_jacobian.min, 0.0);
}

}  // namespace
}  // namespace hf
