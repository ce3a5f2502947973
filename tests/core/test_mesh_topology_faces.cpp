// boundary_quads() and the face counts of check_topology() against a plain std::map reference
// on meshes built to hit every grouping case: shared faces, boundary faces, faces in three hexes,
// collapsed hexes whose faces coincide, and node ids in scrambled order.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <random>

#include "src/mesh_topology.hpp"
#include "support/grid_mesh.hpp"

using namespace hf;

namespace {

struct Reference {
  std::vector<BoundaryQuad> boundary;  // by hex, then face
  int overfull = 0;
};

Reference reference_faces(const HexMesh& m) {
  std::map<Quad, std::vector<std::pair<int, int>>> by_key;
  for (int h = 0; h < m.hex_count(); ++h)
    for (int f = 0; f < 6; ++f) {
      Quad k;
      for (int i = 0; i < 4; ++i) k[i] = m.hexes[h][kHexFaces[f][i]];
      std::sort(k.begin(), k.end());
      by_key[k].emplace_back(h, f);
    }
  Reference r;
  for (const auto& [k, v] : by_key) {
    if (v.size() > 2) ++r.overfull;
    if (v.size() != 1) continue;
    BoundaryQuad q;
    q.hex = v[0].first;
    q.face = v[0].second;
    for (int i = 0; i < 4; ++i) q.nodes[i] = m.hexes[q.hex][kHexFaces[q.face][i]];
    r.boundary.push_back(q);
  }
  std::sort(r.boundary.begin(), r.boundary.end(),
            [](const BoundaryQuad& a, const BoundaryQuad& b) { return a.hex != b.hex ? a.hex < b.hex : a.face < b.face; });
  return r;
}

void expect_matches_reference(const HexMesh& m) {
  const Reference ref = reference_faces(m);
  const auto quads = boundary_quads(m);
  ASSERT_EQ(quads.size(), ref.boundary.size());
  for (size_t i = 0; i < quads.size(); ++i) {
    EXPECT_EQ(quads[i].hex, ref.boundary[i].hex) << i;
    EXPECT_EQ(quads[i].face, ref.boundary[i].face) << i;
    EXPECT_EQ(quads[i].nodes, ref.boundary[i].nodes) << i;
  }
  const auto r = check_topology(m);
  EXPECT_EQ(r.boundary_quads, static_cast<int>(ref.boundary.size()));
  EXPECT_EQ(r.faces_in_more_than_two_hexes, ref.overfull);
}

// Renumbers nodes by a fixed pseudo-random permutation, so faces are not met in id order.
HexMesh scrambled(HexMesh m, unsigned seed) {
  std::vector<int> perm(m.node_count());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(seed));
  for (Hex& h : m.hexes)
    for (int& v : h) v = perm[v];
  return m;
}

}  // namespace

TEST(MeshTopologyFaces, TripledCubeHasSixOverfullFacesAndNoBoundary) {
  HexMesh m = test::block_mesh(1, 1, 1);
  m.hexes.push_back(m.hexes[0]);
  m.hexes.push_back(m.hexes[0]);
  const auto r = check_topology(m);
  EXPECT_EQ(r.faces_in_more_than_two_hexes, 6);
  EXPECT_EQ(r.boundary_quads, 0);
  EXPECT_EQ(r.duplicate_hexes, 2);
  expect_matches_reference(m);
}

TEST(MeshTopologyFaces, CollapsedHexFacesPairUp) {
  // Top face pulled onto the bottom: bottom and top coincide (no longer boundary); the four
  // degenerate sides, each on a different pair of nodes, stay boundary.
  HexMesh m = test::block_mesh(1, 1, 1);
  for (int i = 0; i < 4; ++i) m.hexes[0][4 + i] = m.hexes[0][i];
  const auto quads = boundary_quads(m);
  ASSERT_EQ(quads.size(), 4u);
  for (const auto& q : quads) EXPECT_GE(q.face, 2);
  expect_matches_reference(m);
}

TEST(MeshTopologyFaces, PerforatedScrambledBlocksMatchReference) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 6; ++trial) {
    std::bernoulli_distribution keep(0.6);
    std::vector<char> kept(5 * 4 * 3);
    for (auto& k : kept) k = keep(rng);
    HexMesh m = test::block_mesh(5, 4, 3, 1.0, [&](int i, int j, int k) { return kept[(k * 4 + j) * 5 + i] != 0; });
    if (m.hexes.empty()) continue;
    m = scrambled(m, 100 + trial);
    // A third copy of some hexes makes faces shared by three.
    for (int h = 0; h < m.hex_count(); h += 7) m.hexes.push_back(m.hexes[h]);
    SCOPED_TRACE(trial);
    expect_matches_reference(m);
  }
}

TEST(MeshTopologyFaces, LargeBlockMatchesReference) {
  const HexMesh m = scrambled(test::block_mesh(12, 9, 7), 3);
  expect_matches_reference(m);
  const auto r = check_topology(m);
  EXPECT_TRUE(r.closed_manifold()) << r.describe();
  EXPECT_EQ(r.boundary_quads, 2 * (12 * 9 + 12 * 7 + 9 * 7));
  EXPECT_EQ(r.euler_characteristic, 2);
}

TEST(MeshTopologyFaces, NodeIdsOutsideTheNodeRangeStillGroup) {
  // A broken mesh (ids past the positions, negative ids) takes the general path, same answers.
  HexMesh m = test::block_mesh(3, 2, 2);
  for (Hex& h : m.hexes)
    for (int& v : h) v = v % 3 == 0 ? -1000 - v : v + 100000;
  const auto quads = boundary_quads(m);
  EXPECT_EQ(quads.size(), 2u * (3 * 2 + 3 * 2 + 2 * 2));
  const Reference ref = reference_faces(m);
  ASSERT_EQ(quads.size(), ref.boundary.size());
  for (size_t i = 0; i < quads.size(); ++i) EXPECT_EQ(quads[i].nodes, ref.boundary[i].nodes) << i;
}
