// The validity rescue (released constraints let the smoother untangle what they pinned) and the
// topology retry at the suggested cell size.
#include <gtest/gtest.h>

#include "geometry/shapes.hpp"
#include "src/common/errors.hpp"
#include "src/pipeline/pipeline.hpp"
#include "src/quality.hpp"
#include "support/smoothing_domain.hpp"

namespace hf {
namespace {

int inverted(const HexMesh& m) {
  int n = 0;
  for (int h = 0; h < m.hex_count(); ++h) n += hex_scaled_jacobian(hex_corners(m, h)) > 0.0 ? 0 : 1;
  return n;
}

TEST(ValidityRescue, ReleasedNodesUntangleAndRolesStay) {
  const test::SmoothingBoxDomain box({0, 0, 0}, {3, 3, 3});
  HexMesh m = test::smoothing_block(3, 3, 3);
  // A node of the face x = 3 pushed through its hexes to x = 1.5: they invert.
  int moved = -1;
  for (int v = 0; v < m.node_count(); ++v)
    if (m.positions[v] == Vec3(3, 1, 1)) moved = v;
  ASSERT_GE(moved, 0);
  m.positions[moved] = Vec3(1.5, 1, 1);
  ASSERT_GT(inverted(m), 0);
  const std::vector<NodeConstraint> roles = m.constraints;

  PipelineOptions o = resolve_options(PipelineOptions{});
  const RescueReport r = rescue_validity(m, box, o);
  EXPECT_EQ(r.inverted_after, 0);
  EXPECT_EQ(inverted(m), 0);
  EXPECT_GT(r.inverted_before, 0);
  EXPECT_GE(r.rounds, 1);
  EXPECT_GE(r.released_nodes, 1);
  EXPECT_GE(r.max_release_distance_world, 0.0);
  ASSERT_EQ(m.constraints.size(), roles.size());
  for (size_t v = 0; v < roles.size(); ++v) {
    EXPECT_EQ(m.constraints[v].role, roles[v].role) << v;
    EXPECT_EQ(m.constraints[v].id, roles[v].id) << v;
  }
}

TEST(ValidityRescue, ZeroRoundsLeaveTheMeshAlone) {
  const test::SmoothingBoxDomain box({0, 0, 0}, {3, 3, 3});
  HexMesh m = test::smoothing_block(3, 3, 3);
  for (Vec3& p : m.positions)
    if (p == Vec3(3, 1, 1)) p = Vec3(1.5, 1, 1);
  const std::vector<Vec3> before = m.positions;
  PipelineOptions o = resolve_options(PipelineOptions{});
  o.rescue_rounds = 0;
  const RescueReport r = rescue_validity(m, box, o);
  EXPECT_EQ(r.rounds, 0);
  EXPECT_EQ(r.released_nodes, 0);
  EXPECT_EQ(r.inverted_after, r.inverted_before);
  EXPECT_EQ(m.positions, before);
}

}  // namespace
}  // namespace hf

namespace hf {
namespace {

TEST(TopologyRefinement, RetriesAtTheSuggestedCellSize) {
  // A 10 x 10 x 1 plate at 10 cells (1.0 each) keeps no cell: a TopologyError with a suggestion.
  const SurfaceMesh plate = shapes::box(Vec3(0, 0, 0), Vec3(10, 10, 1));
  PipelineOptions o;
  o.grid.cells_along_longest = 10;
  o.skip_smoothing = true;
  try {
    run_pipeline(plate, o);
    ADD_FAILURE() << "no TopologyError";
  } catch (const TopologyError& e) {
    EXPECT_GT(e.suggested_cell_size_world(), 0.0);
    EXPECT_LT(e.suggested_cell_size_world(), 1.0);
  }
  o.refine_attempts = 3;
  const PipelineResult r = run_pipeline(plate, o);
  ASSERT_FALSE(r.refinements.empty());
  EXPECT_LE(r.refinements.size(), 3u);
  EXPECT_LT(r.grid.cell_size_world, 1.0);
  EXPECT_GT(r.mesh.hex_count(), 0);
  EXPECT_NE(r.refinements.front().find("retrying at cell size"), std::string::npos) << r.refinements.front();
}

}  // namespace
}  // namespace hf
