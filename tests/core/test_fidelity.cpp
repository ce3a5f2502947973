// Fidelity: exact answers on boxes (a hex block against its own box surface, and against a box
// that is taller), curve distances of edge chains, and the volume difference.
#include <gtest/gtest.h>

#include <cmath>

#include "geometry/shapes.hpp"
#include "src/common/errors.hpp"
#include "src/fidelity.hpp"
#include "tests/support/grid_mesh.hpp"

namespace hf {
namespace {

int node_at(const HexMesh& m, const Vec3& p) {
  for (int v = 0; v < m.node_count(); ++v)
    if ((m.positions[v] - p).norm() < 1e-12) return v;
  ADD_FAILURE() << "no node at " << p.transpose();
  return -1;
}

int vertex_at(const SurfaceMesh& s, const Vec3& p) {
  for (int v = 0; v < static_cast<int>(s.vertices.size()); ++v)
    if ((s.vertices[v] - p).norm() < 1e-12) return v;
  ADD_FAILURE() << "no vertex at " << p.transpose();
  return -1;
}

TEST(Fidelity, BlockMatchesItsBoxExactly) {
  const HexMesh m = test::block_mesh(2, 2, 2);
  const SurfaceMesh box = shapes::box(Vec3(0, 0, 0), Vec3(2, 2, 2));
  const FidelityReport r = measure_fidelity(m, box, {}, {});
  EXPECT_NEAR(r.hausdorff, 0.0, 1e-12);
  EXPECT_NEAR(r.mean_distance, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.mesh_volume, 8.0);
  EXPECT_NEAR(r.surface_volume, 8.0, 1e-12);
  EXPECT_NEAR(r.volume_difference_relative, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.bbox_diagonal, std::sqrt(12.0));
  EXPECT_EQ(r.mesh_samples, 20000 + 26);
  EXPECT_EQ(r.surface_samples, 20000 + 8);
}

TEST(Fidelity, TallerBoxGivesExactHausdorffAndVolume) {
  const HexMesh m = test::block_mesh(2, 2, 2);
  const SurfaceMesh box = shapes::box(Vec3(0, 0, 0), Vec3(2, 2, 2.2));
  const FidelityReport r = measure_fidelity(m, box, {}, {});
  // The mesh top is 0.2 below the surface top; the surface's top corners are 0.2 from the mesh.
  EXPECT_NEAR(r.mesh_to_surface_max, 0.2, 1e-12);
  EXPECT_NEAR(r.surface_to_mesh_max, 0.2, 1e-12);
  EXPECT_NEAR(r.hausdorff, 0.2, 1e-12);
  EXPECT_NEAR(r.hausdorff_relative, 0.2 / std::sqrt(12.84), 1e-12);
  EXPECT_NEAR(r.volume_difference_relative, (8.0 - 8.8) / 8.8, 1e-12);
  // Area mean of min(0.2, distance to the square's rim) over the top [0,2]^2 is
  // int_0^0.2 (2 - 2s)^2 ds / 4 = 0.1626667; the top is 4 of the mesh boundary's 24 area units.
  EXPECT_NEAR(r.mesh_to_surface_mean, 4 * (1 - 0.512) / 3 / 24, 1.5e-3);
  // From the surface: the top (area 4) at 0.2 and the side strips z in [2, 2.2] (area 1.6) at
  // z - 2, mean 0.1; total area 25.6.
  EXPECT_NEAR(r.surface_to_mesh_mean, (4 * 0.2 + 1.6 * 0.1) / 25.6, 1.5e-3);
}

TEST(Fidelity, MaximumInsideATriangleIsFoundFromFewSamples) {
  // Octahedron through the face centres of the block [0,2]^3. On its face x + y + z = 4 the
  // distance to the cube boundary is min(2-x, 2-y, 2-z), largest (2/3) at the face centroid:
  // no vertex sees it, 20 random samples alone would not, their refinement does.
  const HexMesh m = test::block_mesh(2, 2, 2);
  SurfaceMesh octa;
  const Vec3 c(1, 1, 1);
  for (int a = 0; a < 3; ++a)
    for (double sgn : {1.0, -1.0}) {
      Vec3 v = c;
      v[a] += sgn;
      octa.vertices.push_back(v);  // index 2a: +, 2a+1: -
    }
  for (int sx = 0; sx < 2; ++sx)
    for (int sy = 0; sy < 2; ++sy)
      for (int sz = 0; sz < 2; ++sz) {
        const int x = sx, y = 2 + sy, z = 4 + sz;
        const bool positive = (sx + sy + sz) % 2 == 0;  // an even number of minus signs
        octa.triangles.push_back(positive ? Triangle{x, y, z} : Triangle{x, z, y});
      }
  ASSERT_NEAR(enclosed_volume(octa), 4.0 / 3.0, 1e-12);
  FidelityOptions o;
  o.surface_samples = 20;
  const FidelityReport r = measure_fidelity(m, octa, {}, {}, o);
  EXPECT_NEAR(r.surface_to_mesh_max, 2.0 / 3.0, 1e-7);
  EXPECT_EQ(r.surface_samples, 26);
}

TEST(Fidelity, SameSeedSameReportOtherSeedClose) {
  const HexMesh m = test::block_mesh(2, 2, 2);
  const SurfaceMesh box = shapes::box(Vec3(0, 0, 0), Vec3(2, 2, 2.2));
  FidelityOptions o;
  o.surface_samples = 3000;
  const FidelityReport a = measure_fidelity(m, box, {}, {}, o), b = measure_fidelity(m, box, {}, {}, o);
  EXPECT_EQ(a.mesh_to_surface_mean, b.mesh_to_surface_mean);
  EXPECT_EQ(a.surface_to_mesh_mean, b.surface_to_mesh_mean);
  o.seed = 99;
  const FidelityReport c = measure_fidelity(m, box, {}, {}, o);
  EXPECT_NE(a.mesh_to_surface_mean, c.mesh_to_surface_mean);
  EXPECT_NEAR(a.mesh_to_surface_mean, c.mesh_to_surface_mean, 3e-3);
}

TEST(Fidelity, CurveDistances) {
  const HexMesh m = test::block_mesh(2, 2, 2);
  const SurfaceMesh box = shapes::box(Vec3(0, 0, 0), Vec3(2, 2, 2));
  FeatureGraph g;
  // Curve 0: the edge y = z = 0. Curve 1: the closed loop around the top face. Curve 2: no path.
  CharacteristicCurve c0;
  c0.vertices = {vertex_at(box, {0, 0, 0}), vertex_at(box, {2, 0, 0})};
  CharacteristicCurve c1;
  c1.vertices = {vertex_at(box, {0, 0, 2}), vertex_at(box, {2, 0, 2}), vertex_at(box, {2, 2, 2}),
                 vertex_at(box, {0, 2, 2})};
  c1.closed = true;
  CharacteristicCurve c2 = c0;
  g.curves = {c0, c1, c2};
  auto chain = [&](std::initializer_list<Vec3> pts, bool closed) {
    CharacteristicPath p;
    for (const Vec3& q : pts) p.nodes.push_back(node_at(m, q));
    p.closed = closed;
    return p;
  };
  CharacteristicPath p0 = chain({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, false);
  p0.curve = 0;
  CharacteristicPath p1 =
      chain({{0, 0, 2}, {1, 0, 2}, {2, 0, 2}, {2, 1, 2}, {2, 2, 2}, {1, 2, 2}, {0, 2, 2}, {0, 1, 2}}, true);
  p1.curve = 1;
  FidelityReport r = measure_fidelity(m, box, g, {p0, p1});
  ASSERT_EQ(r.curves.size(), 3u);
  EXPECT_TRUE(r.curves[0].has_path);
  EXPECT_NEAR(r.curves[0].max_distance, 0.0, 1e-12);
  EXPECT_NEAR(r.curves[1].max_distance, 0.0, 1e-12);
  EXPECT_FALSE(r.curves[2].has_path);
  EXPECT_EQ(r.curves_without_path, 1);

  // A chain one cell off the curve, and a half chain.
  CharacteristicPath off = chain({{0, 1, 0}, {1, 1, 0}, {2, 1, 0}}, false);
  off.curve = 0;
  CharacteristicPath half = chain({{0, 0, 0}, {1, 0, 0}}, false);
  half.curve = 2;
  // The top loop left open: its closing segment (0,1,2)-(0,0,2) is missing. The curve's side
  // x = 0 runs from (0,2,2) to (0,0,2); the open chain ends at (0,1,2) and starts at (0,0,2),
  // so the curve point (0,0.5,2) is 0.5 from both (a maximum between samples, found by refinement).
  CharacteristicPath open1 = p1;
  open1.closed = false;
  r = measure_fidelity(m, box, g, {off, open1, half});
  EXPECT_NEAR(r.curves[0].curve_to_path_max, 1.0, 1e-12);
  EXPECT_NEAR(r.curves[0].path_to_curve_max, 1.0, 1e-12);
  EXPECT_NEAR(r.curves[0].max_distance_relative, 1.0 / std::sqrt(12.0), 1e-12);
  EXPECT_NEAR(r.curves[1].path_to_curve_max, 0.0, 1e-12);
  EXPECT_NEAR(r.curves[1].curve_to_path_max, 0.5, 1e-9);
  EXPECT_NEAR(r.curves[2].curve_to_path_max, 1.0, 1e-12);  // the far end (2,0,0) to (1,0,0)
  EXPECT_NEAR(r.curves[2].path_to_curve_max, 0.0, 1e-12);
  EXPECT_NEAR(r.curve_max_distance_relative, 1.0 / std::sqrt(12.0), 1e-12);
  EXPECT_EQ(r.curves_without_path, 0);
}

TEST(Fidelity, PolylineDistanceFindsMaximaBetweenSamples) {
  // A V-shaped chain against a straight segment: from the V the worst point is its tip (1 away).
  const std::vector<Vec3> v = {{0, 1, 0}, {1, 0, 0}, {2, 1, 0}};
  const std::vector<Vec3> line = {{0, 1, 0}, {2, 1, 0}};
  EXPECT_NEAR(polyline_max_distance(v, false, line, false, 0.3), 1.0, 1e-12);
  // From the line the worst point is its middle, sqrt(1/2) from the V's arms; a spacing of 0.3
  // puts no sample there.
  EXPECT_NEAR(polyline_max_distance(line, false, v, false, 0.3), std::sqrt(0.5), 1e-9);
  // A segment under a U-shaped chain (legs x = 0 and x = 1.4 ending at y = 1): the maximum sits
  // on the bisector x = 0.7, between the samples at 0.56 and 0.84.
  const std::vector<Vec3> u = {{0, 1, 0}, {0, 5, 0}, {1.4, 5, 0}, {1.4, 1, 0}};
  const std::vector<Vec3> axis = {{0, 0, 0}, {1.4, 0, 0}};
  EXPECT_NEAR(polyline_max_distance(axis, false, u, false, 0.3), std::hypot(0.7, 1.0), 1e-9);
  EXPECT_NEAR(polyline_max_distance(axis, false, u, true, 0.3), 1.0, 1e-9);  // closed: the bottom side
  EXPECT_THROW(polyline_max_distance(axis, false, u, false, 0.0), OptionError);
}

TEST(Fidelity, BadInputs) {
  const HexMesh m = test::block_mesh(1, 1, 1);
  const SurfaceMesh box = shapes::box(Vec3(0, 0, 0), Vec3(1, 1, 1));
  EXPECT_THROW(measure_fidelity(m, SurfaceMesh{}, {}, {}), InputError);
  EXPECT_THROW(measure_fidelity(HexMesh{}, box, {}, {}), InputError);
  FidelityOptions o;
  o.surface_samples = -1;
  EXPECT_THROW(measure_fidelity(m, box, {}, {}, o), OptionError);
  CharacteristicPath p;
  p.curve = 3;
  p.nodes = {0};
  EXPECT_THROW(measure_fidelity(m, box, {}, {p}), InvariantError);
}

}  // namespace
}  // namespace hf
