#include <gtest/gtest.h>

#include "src/mesh_topology.hpp"
#include "support/grid_mesh.hpp"

using namespace hf;

TEST(MeshTopology, SingleCubeHasSixOutwardQuads) {
  const HexMesh m = test::block_mesh(1, 1, 1);
  const auto quads = boundary_quads(m);
  ASSERT_EQ(quads.size(), 6u);
  for (const auto& q : quads) {
    // Outward: the quad normal points away from the cube centre.
    const Vec3 c(0.5, 0.5, 0.5);
    const Vec3 n = (m.positions[q.nodes[1]] - m.positions[q.nodes[0]])
                       .cross(m.positions[q.nodes[3]] - m.positions[q.nodes[0]]);
    const Vec3 fc = 0.25 * (m.positions[q.nodes[0]] + m.positions[q.nodes[1]] + m.positions[q.nodes[2]] +
                            m.positions[q.nodes[3]]);
    EXPECT_GT(n.dot(fc - c), 0.0);
  }
  const auto r = check_topology(m);
  EXPECT_TRUE(r.closed_manifold()) << r.describe();
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_EQ(r.boundary_components, 1);
}

TEST(MeshTopology, BlockBoundaryIsASphere) {
  const auto r = check_topology(test::block_mesh(3, 2, 2));
  EXPECT_TRUE(r.closed_manifold()) << r.describe();
  EXPECT_EQ(r.boundary_quads, 2 * (3 * 2 + 3 * 2 + 2 * 2));
  EXPECT_EQ(r.euler_characteristic, 2);
}

TEST(MeshTopology, RingHasGenusOne) {
  // 3x3x1 with the centre removed: a torus, Euler characteristic 0.
  const auto r = check_topology(test::block_mesh(3, 3, 1, 1.0, [](int i, int j, int) { return !(i == 1 && j == 1); }));
  EXPECT_TRUE(r.closed_manifold()) << r.describe();
  EXPECT_EQ(r.euler_characteristic, 0);
}

TEST(MeshTopology, EdgeTouchingCellsAreNonManifold) {
  const auto r = check_topology(test::block_mesh(2, 2, 1, 1.0, [](int i, int j, int) { return i == j; }));
  EXPECT_FALSE(r.closed_manifold());
  EXPECT_EQ(r.non_manifold_boundary_edges, 1);
}

TEST(MeshTopology, VertexTouchingCellsAreNonManifold) {
  const auto r = check_topology(test::block_mesh(2, 2, 2, 1.0, [](int i, int j, int k) { return i == j && j == k; }));
  EXPECT_FALSE(r.closed_manifold());
  EXPECT_EQ(r.non_manifold_boundary_edges, 0);
  EXPECT_EQ(r.non_manifold_boundary_vertices, 1);
}

TEST(MeshTopology, DuplicateHexAndOverfullFaceAreCounted) {
  HexMesh m = test::block_mesh(1, 1, 1);
  m.hexes.push_back(m.hexes[0]);
  const auto r = check_topology(m);
  EXPECT_EQ(r.duplicate_hexes, 1);
  EXPECT_FALSE(r.closed_manifold());
}
