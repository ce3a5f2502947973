#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "src/common/errors.hpp"
#include "src/envelope.hpp"
#include "src/quality.hpp"
#include "src/mesh_topology.hpp"
#include "support/envelope_domain.hpp"
#include "support/grid_mesh.hpp"

using namespace hf;

namespace {

// A box-like primitive: the n x n x n block with its 12 edge paths and 8 junctions.
struct BoxCase {
  HexMesh mesh;
  std::vector<CharacteristicPath> paths;
};
BoxCase box_case(int n, double h = 1.0) {
  BoxCase b;
  b.mesh = test::block_mesh(n, n, n, h);
  b.paths = test::label_prism_block(b.mesh, test::EnvelopePrismDomain::box(Vec3::Zero(), Vec3::Constant(n * h)));
  return b;
}

int node_at(const HexMesh& m, const Vec3& p) {
  for (int v = 0; v < m.node_count(); ++v)
    if ((m.positions[v] - p).norm() < 1e-12) return v;
  return -1;
}

int hex_at(const HexMesh& m, const Vec3& centroid) {
  for (int h = 0; h < m.hex_count(); ++h) {
    Vec3 c = Vec3::Zero();
    for (int v : m.hexes[h]) c += m.positions[v] / 8.0;
    if ((c - centroid).norm() < 1e-12) return h;
  }
  return -1;
}

// Primitive edges (both nodes below `primitive_nodes`) that are edges of a boundary quad.
std::set<std::pair<int, int>> primitive_boundary_edges(const HexMesh& m, int primitive_nodes) {
  std::set<std::pair<int, int>> edges;
  for (const auto& q : boundary_quads(m))
    for (int k = 0; k < 4; ++k) {
      const int a = q.nodes[k], b = q.nodes[(k + 1) % 4];
      if (a < primitive_nodes && b < primitive_nodes) edges.insert({std::min(a, b), std::max(a, b)});
    }
  return edges;
}

// Boundary nodes lying in only two boundary quads (the bottom of a pocket).
int two_face_boundary_nodes(const HexMesh& m) {
  std::map<int, int> faces;
  for (const auto& q : boundary_quads(m))
    for (int v : q.nodes) ++faces[v];
  int n = 0;
  for (const auto& [v, f] : faces) n += f == 2;
  return n;
}

void expect_invariants(const HexMesh& m, const std::vector<CharacteristicPath>& paths, int euler) {
  const TopologyReport r = check_topology(m);
  EXPECT_TRUE(r.closed_manifold()) << r.describe();
  EXPECT_EQ(r.euler_characteristic, euler);
  EXPECT_EQ(path_defects(m, paths), 0);
}

bool same_paths(const std::vector<CharacteristicPath>& a, const std::vector<CharacteristicPath>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].curve != b[i].curve || a[i].nodes != b[i].nodes || a[i].closed != b[i].closed) return false;
  return true;
}

TypeCounts counts(int internal, int t0, int t1, int t2, int t3) {
  TypeCounts c;
  c.internal = internal, c.type0 = t0, c.type1 = t1, c.type2 = t2, c.type3 = t3;
  return c;
}

EnvelopeOptions scheme(EnvelopeScheme s) {
  EnvelopeOptions o;
  o.scheme = s;
  return o;
}

}  // namespace

// ---- Classification -----------------------------------------------------------------------------

TEST(EnvelopeTypes, LabelledBoxBlock) {
  // 3x3x3 with edge paths: 8 corner cells have a face with 3 characteristic nodes (Type 3), the 12
  // edge-middle cells two boundary faces (Type 2), the 6 face centres one face and 4 boundary nodes
  // (Type 0), the centre cell none.
  const BoxCase b = box_case(3);
  EXPECT_EQ(classify_boundary_elements(b.mesh), counts(1, 6, 0, 12, 8));
  // Without roles the corners are only Type 2.
  EXPECT_EQ(classify_boundary_elements(test::block_mesh(3, 3, 3)), counts(1, 6, 0, 20, 0));
}

TEST(EnvelopeTypes, HandBuiltType3Type2Type1) {
  HexMesh cube = test::block_mesh(1, 1, 1);
  // Two characteristic nodes on every face: six boundary faces, eight boundary nodes: Type 2.
  cube.constraints[0] = {NodeRole::Junction, 0};
  cube.constraints[1] = {NodeRole::Curve, 0};
  EXPECT_EQ(boundary_element_types(cube), std::vector<ElementType>{ElementType::Type2});
  // A third on the bottom face (0, 1, 3): Type 3 wins over Type 2.
  cube.constraints[3] = {NodeRole::Curve, 1};
  EXPECT_EQ(boundary_element_types(cube), std::vector<ElementType>{ElementType::Type3});
  // A slab cell with its top and bottom on the boundary: Type 2 though only a Surface role anywhere.
  const HexMesh slab = test::block_mesh(3, 3, 1);
  EXPECT_EQ(boundary_element_types(slab)[hex_at(slab, Vec3(1.5, 1.5, 0.5))], ElementType::Type2);
  // 5x5x5 with a cavity at the centre cell: cell (1,1,1) touches the cavity at one node only.
  const HexMesh hollow = test::block_mesh(5, 5, 5, 1.0, [](int i, int j, int k) { return !(i == 2 && j == 2 && k == 2); });
  const auto types = boundary_element_types(hollow);
  EXPECT_EQ(types[hex_at(hollow, Vec3(1.5, 1.5, 1.5))], ElementType::Type1);
  EXPECT_EQ(types[hex_at(hollow, Vec3(2.5, 2.5, 1.5))], ElementType::Type0);  // below the cavity
  EXPECT_EQ(types[hex_at(hollow, Vec3(1.5, 2.5, 2.5))], ElementType::Type0);
}

// ---- Mode 1 -------------------------------------------------------------------------------------

TEST(EnvelopeMode1, SingleCubeGivesSevenHexesSixteenNodesAndHandsOverRoles) {
  HexMesh cube = test::block_mesh(1, 1, 1);
  cube.constraints[0] = {NodeRole::Junction, 3};
  cube.constraints[1] = {NodeRole::Curve, 5};
  cube.constraints[2] = {NodeRole::Surface, 1};
  const std::vector<CharacteristicPath> paths{{5, {0, 1}, false}};
  const EnvelopeLayer l = envelope_mode1(cube, paths);
  EXPECT_EQ(l.mesh.hex_count(), 7);
  EXPECT_EQ(l.mesh.node_count(), 16);
  EXPECT_EQ(l.exposed_edges, 0);
  expect_invariants(l.mesh, l.paths, 2);
  // One new node above each old node; the old ones go inside.
  for (int v = 0; v < 8; ++v) EXPECT_EQ(l.mesh.constraints[v], NodeConstraint{}) << v;
  std::vector<int> above(8, -1);
  for (int n = 8; n < 16; ++n) above[l.stands_over[n]] = n;
  for (int v = 0; v < 8; ++v) ASSERT_GE(above[v], 0);
  EXPECT_EQ(l.mesh.constraints[above[0]], (NodeConstraint{NodeRole::Junction, 3}));
  EXPECT_EQ(l.mesh.constraints[above[1]], (NodeConstraint{NodeRole::Curve, 5}));
  EXPECT_EQ(l.mesh.constraints[above[2]], (NodeConstraint{NodeRole::Surface, 1}));
  EXPECT_EQ(l.mesh.constraints[above[7]], NodeConstraint{});
  ASSERT_EQ(l.paths.size(), 1u);
  EXPECT_EQ(l.paths[0].nodes, (std::vector<int>{above[0], above[1]}));
  // Zero volume: the new nodes start where their old node is.
  for (int n = 8; n < 16; ++n) EXPECT_EQ(l.mesh.positions[n], cube.positions[l.stands_over[n]]);
  EXPECT_EQ(l.mesh.layer[0], HexLayer::Primitive);
  for (int h = 1; h < 7; ++h) EXPECT_EQ(l.mesh.layer[h], HexLayer::EnvelopeStep1);
  EXPECT_EQ(classify_boundary_elements(l.mesh), counts(1, 6, 0, 0, 0));
}

TEST(EnvelopeMode1, KeepsTheType3CornersOfABox) {
  // 3x3x3: 54 new hexes; the 24 on corner quads carry 3 characteristic nodes on top (Type 3),
  // the other 30 at most 2 (Type 0); all 27 old cells lose their boundary nodes.
  const BoxCase b = box_case(3);
  const EnvelopeResult r = envelope(b.mesh, b.paths, nullptr, scheme(EnvelopeScheme::Mode1));
  EXPECT_EQ(r.mesh.hex_count(), 81);
  EXPECT_EQ(r.mesh.node_count(), 64 + 56);
  EXPECT_EQ(r.report.types_final, counts(27, 30, 0, 0, 24));
  expect_invariants(r.mesh, r.paths, 2);
}

// ---- Mode 2 -------------------------------------------------------------------------------------

TEST(EnvelopeMode2, SingleCube) {
  // 6 new hexes, each with its own 4 top nodes: 8 + 6*4 = 32 nodes, 7 hexes. Boundary: 6 tops and
  // 2 walls per cube edge = 30 quads; V = 32, E = 12 cube edges + 24 top edges + 24 vertical = 60,
  // V - E + F = 2. The cube becomes Type 1, every new hex Type 2.
  const HexMesh cube = test::block_mesh(1, 1, 1);
  const EnvelopeLayer l = envelope_mode2(cube, {});
  EXPECT_EQ(l.mesh.hex_count(), 7);
  EXPECT_EQ(l.mesh.node_count(), 32);
  EXPECT_EQ(l.exposed_edges, 12);
  const TopologyReport t = check_topology(l.mesh);
  EXPECT_TRUE(t.closed_manifold()) << t.describe();
  EXPECT_EQ(t.boundary_quads, 30);
  EXPECT_EQ(t.boundary_nodes, 32);
  EXPECT_EQ(t.boundary_edges, 60);
  EXPECT_EQ(t.euler_characteristic, 2);
  const auto types = boundary_element_types(l.mesh);
  EXPECT_EQ(types[0], ElementType::Type1);
  EXPECT_EQ(count_types(types), counts(0, 0, 1, 6, 0));
}

TEST(EnvelopeMode2, OriginalsBecomeType1NewOnesType2OnALabelledBox) {
  // The Type 3 corner quads lie at the bottom of the new hexes now: no face with 3 characteristic
  // nodes is left on the boundary. Old cells: 26 with a boundary node (Type 1) and the centre.
  const BoxCase b = box_case(3);
  const EnvelopeLayer l = envelope_mode2(b.mesh, b.paths);
  EXPECT_EQ(classify_boundary_elements(l.mesh), counts(1, 0, 26, 54, 0));
  expect_invariants(l.mesh, l.paths, 2);
  EXPECT_TRUE(same_paths(l.paths, b.paths));  // roles stay on the primitive nodes at the bottom of the slits
}

// ---- Non-isomorphic -----------------------------------------------------------------------------

TEST(EnvelopeNonIsomorphic, OneCharacteristicEdgeOfA2x1x1Block) {
  // Path a-b along the block edge y = z = 0, x in [0, 1]: both ends isolated. A slit over a-b
  // alone would close into pockets at a and b where top nodes cannot differ, so the end cap exposes
  // the other three edges of one quad beside a-b (the bottom quad of cell 0, the lower boundary
  // quad index): its new hex is split off, every other new hex shares its top nodes.
  // Sectors: 4 cap nodes x 2 + 8 other nodes x 1 = 16 top nodes: 12 + 16 = 28 nodes, 2 + 10 = 12
  // hexes. Boundary: 10 tops + 2 walls x 4 exposed edges = 18 quads on 16 tops + 4 cap nodes.
  HexMesh block = test::block_mesh(2, 1, 1);
  const int a = node_at(block, Vec3(0, 0, 0)), b = node_at(block, Vec3(1, 0, 0));
  block.constraints[a] = {NodeRole::Junction, 0};
  block.constraints[b] = {NodeRole::Junction, 1};
  const std::vector<CharacteristicPath> paths{{0, {a, b}, false}};
  const EnvelopeLayer l = envelope_nonisomorphic(block, paths);
  EXPECT_EQ(l.capped_path_ends, 1);
  EXPECT_EQ(l.exposed_edges, 4);
  EXPECT_EQ(l.mesh.hex_count(), 12);
  EXPECT_EQ(l.mesh.node_count(), 28);
  const TopologyReport t = check_topology(l.mesh);
  EXPECT_TRUE(t.closed_manifold()) << t.describe();
  EXPECT_EQ(t.boundary_quads, 18);
  EXPECT_EQ(t.boundary_nodes, 20);
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_EQ(path_defects(l.mesh, l.paths), 0);
  EXPECT_EQ(two_face_boundary_nodes(l.mesh), 0);
  // The slit: exactly the characteristic edge and the cap quad's other edges, each with two walls.
  const int c = node_at(block, Vec3(1, 1, 0)), d = node_at(block, Vec3(0, 1, 0));
  const std::set<std::pair<int, int>> expected{{std::min(a, b), std::max(a, b)},
                                               {std::min(b, c), std::max(b, c)},
                                               {std::min(c, d), std::max(c, d)},
                                               {std::min(d, a), std::max(d, a)}};
  EXPECT_EQ(primitive_boundary_edges(l.mesh, block.node_count()), expected);
  EXPECT_TRUE(same_paths(l.paths, paths));  // a and b stay at the bottom of the slit with their roles

  // Double: Step 2 adds one hex and one node per Step-1 boundary quad / node: 30 hexes, 48 nodes.
  const EnvelopeResult r = envelope(block, paths, nullptr, {});
  EXPECT_EQ(r.mesh.hex_count(), 30);
  EXPECT_EQ(r.mesh.node_count(), 48);
  EXPECT_TRUE(r.report.non_type0_boundary_hexes.empty());
  EXPECT_EQ(r.report.types_final, counts(12, 18, 0, 0, 0));
}

TEST(EnvelopeNonIsomorphic, NoPathsIsMode1AndOpenPathsGetCapsNotPockets) {
  const HexMesh cube = test::block_mesh(1, 1, 1);
  const EnvelopeLayer l = envelope_nonisomorphic(cube, {});
  EXPECT_EQ(l.mesh.hex_count(), 7);
  EXPECT_EQ(l.mesh.node_count(), 16);
  // A straight open path across the top of a 4x3x1 slab: (1,1,1)-(2,1,1)-(3,1,1). Each end is
  // capped by one quad beside the last edge; no boundary node is left with only two faces.
  HexMesh slab = test::block_mesh(4, 3, 1);
  const std::vector<CharacteristicPath> paths{
      {0, {node_at(slab, Vec3(1, 1, 1)), node_at(slab, Vec3(2, 1, 1)), node_at(slab, Vec3(3, 1, 1))}, false}};
  for (int v : paths[0].nodes) slab.constraints[v] = {NodeRole::Curve, 0};
  const EnvelopeLayer s = envelope_nonisomorphic(slab, paths);
  EXPECT_EQ(s.capped_path_ends, 2);
  EXPECT_EQ(s.exposed_edges, 2 + 3 + 2);  // the second cap shares an edge with the first
  expect_invariants(s.mesh, s.paths, 2);
  EXPECT_EQ(two_face_boundary_nodes(s.mesh), 0);
  const EnvelopeResult r = envelope(slab, paths, nullptr, {});
  EXPECT_TRUE(r.report.non_type0_boundary_hexes.empty());
}

TEST(EnvelopeNonIsomorphic, ClosedPathNeedsNoCap) {
  // A closed path around the top face of a 3x3x1 slab's centre cell: 4 edges, every node has 2.
  HexMesh slab = test::block_mesh(3, 3, 1);
  const std::vector<CharacteristicPath> paths{{0,
                                               {node_at(slab, Vec3(1, 1, 1)), node_at(slab, Vec3(2, 1, 1)),
                                                node_at(slab, Vec3(2, 2, 1)), node_at(slab, Vec3(1, 2, 1))},
                                               true}};
  const EnvelopeLayer l = envelope_nonisomorphic(slab, paths);
  EXPECT_EQ(l.capped_path_ends, 0);
  EXPECT_EQ(l.exposed_edges, 4);
  // 32 nodes, all on the boundary; the 4 path nodes have 2 sectors: 36 top nodes.
  EXPECT_EQ(l.mesh.node_count(), 32 + 36);
  expect_invariants(l.mesh, l.paths, 2);
}

// ---- Double enveloping --------------------------------------------------------------------------

TEST(EnvelopeDouble, SingleCubeCounts) {
  const HexMesh cube = test::block_mesh(1, 1, 1);
  // Double Mode 2: Step 1 gives 7 hexes, 32 nodes, 30 boundary quads on all 32 nodes; Step 2 adds
  // 30 hexes and 32 nodes: 37 hexes, 64 nodes.
  const EnvelopeResult m2 = envelope(cube, {}, nullptr, scheme(EnvelopeScheme::DoubleMode2));
  EXPECT_EQ(m2.mesh.hex_count(), 37);
  EXPECT_EQ(m2.mesh.node_count(), 64);
  EXPECT_EQ(m2.report.types_after_step1, counts(0, 0, 1, 6, 0));
  EXPECT_EQ(m2.report.types_final, counts(7, 30, 0, 0, 0));
  expect_invariants(m2.mesh, m2.paths, 2);
  // Double non-isomorphic without paths is Mode 1 twice: 1 + 6 + 6 hexes, 8 + 8 + 8 nodes.
  const EnvelopeResult ni = envelope(cube, {}, nullptr, {});
  EXPECT_EQ(ni.mesh.hex_count(), 13);
  EXPECT_EQ(ni.mesh.node_count(), 24);
  // With the 12 cube edges as one-edge paths between 8 junctions every edge is slit: as Mode 2.
  BoxCase b = box_case(1);
  const EnvelopeResult all = envelope(b.mesh, b.paths, nullptr, {});
  EXPECT_EQ(all.report.exposed_edges, 12);
  EXPECT_EQ(all.report.capped_path_ends, 0);
  EXPECT_EQ(all.mesh.hex_count(), 37);
  EXPECT_EQ(all.mesh.node_count(), 64);
  EXPECT_TRUE(all.report.non_type0_boundary_hexes.empty());
}

TEST(EnvelopeDouble, NonIsomorphicBoxBlockIsAllType0) {
  // 3x3x3, 12 edge paths (36 characteristic edges), 8 junctions. Step 1: 54 new hexes; top nodes:
  // 8 junctions x 3 sectors + 24 edge nodes x 2 + 24 face nodes x 1 = 96; 160 nodes. Boundary:
  // 54 tops + 72 walls = 126 quads on 96 tops + 32 path nodes = 128 nodes. Step 2: +126 hexes,
  // +128 nodes: 207 hexes, 288 nodes.
  const BoxCase b = box_case(3);
  const EnvelopeResult r = envelope(b.mesh, b.paths, nullptr, {});
  const EnvelopeReport& rep = r.report;
  EXPECT_EQ(rep.types_primitive, counts(1, 6, 0, 12, 8));
  EXPECT_EQ(rep.characteristic_edges, 36);
  EXPECT_EQ(rep.exposed_edges, 36);
  EXPECT_EQ(rep.capped_path_ends, 0);
  EXPECT_EQ(rep.hexes_after_step1, 81);
  EXPECT_EQ(rep.nodes_after_step1, 160);
  // Step 1: corner and edge cells become Type 1, face-centre cells internal; new hexes on corner
  // and edge quads have walls (Type 2), those on face centres only a top (Type 0).
  EXPECT_EQ(rep.types_after_step1, counts(7, 6, 20, 48, 0));
  EXPECT_EQ(rep.types_after_step2, counts(81, 126, 0, 0, 0));
  EXPECT_EQ(rep.types_final, counts(81, 126, 0, 0, 0));
  EXPECT_TRUE(rep.non_type0_boundary_hexes.empty());
  EXPECT_EQ(r.mesh.hex_count(), 207);
  EXPECT_EQ(r.mesh.node_count(), 288);
  EXPECT_EQ(rep.boundary_quads_final, 126);
  expect_invariants(r.mesh, r.paths, 2);
  for (int h = 0; h < 27; ++h) EXPECT_EQ(r.mesh.layer[h], HexLayer::Primitive);
  for (int h = 27; h < 81; ++h) EXPECT_EQ(r.mesh.layer[h], HexLayer::EnvelopeStep1);
  for (int h = 81; h < 207; ++h) EXPECT_EQ(r.mesh.layer[h], HexLayer::EnvelopeStep2);

  // Roles: only the 128 outer nodes keep one. Those over the 32 primitive path nodes carry the
  // path's roles, the other 96 (over Step-1 top nodes) Surface: 16 per box face.
  std::map<NodeRole, int> roles;
  std::map<int, int> per_patch;
  for (int v = 0; v < 160; ++v) EXPECT_EQ(r.mesh.constraints[v], NodeConstraint{}) << v;
  for (int v = 160; v < 288; ++v) {
    ++roles[r.mesh.constraints[v].role];
    if (r.mesh.constraints[v].role == NodeRole::Surface) ++per_patch[r.mesh.constraints[v].id];
  }
  EXPECT_EQ(roles[NodeRole::Junction], 8);
  EXPECT_EQ(roles[NodeRole::Curve], 24);
  EXPECT_EQ(roles[NodeRole::Surface], 96);
  EXPECT_EQ(per_patch, (std::map<int, int>{{0, 16}, {1, 16}, {2, 16}, {3, 16}, {4, 16}, {5, 16}}));
  // Each path now runs over the outer nodes standing (in zero volume) at the old path nodes.
  ASSERT_EQ(r.paths.size(), 12u);
  for (int c = 0; c < 12; ++c) {
    ASSERT_EQ(r.paths[c].nodes.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      const int o = r.paths[c].nodes[i];
      EXPECT_GE(o, 160);
      EXPECT_EQ(r.mesh.positions[o], b.mesh.positions[b.paths[c].nodes[i]]);
      EXPECT_EQ(r.mesh.constraints[o], b.mesh.constraints[b.paths[c].nodes[i]]);
    }
  }
}

TEST(EnvelopeDouble, Mode2BoxBlockCounts) {
  // Step 1: 54 x 4 = 216 top nodes (280 nodes); boundary 54 tops + 2 x 108 edges = 270 quads on
  // 272 nodes. Step 2: 351 hexes, 552 nodes.
  const BoxCase b = box_case(3);
  const EnvelopeResult r = envelope(b.mesh, b.paths, nullptr, scheme(EnvelopeScheme::DoubleMode2));
  EXPECT_EQ(r.report.nodes_after_step1, 280);
  EXPECT_EQ(r.mesh.hex_count(), 351);
  EXPECT_EQ(r.mesh.node_count(), 552);
  EXPECT_EQ(r.report.types_final, counts(81, 270, 0, 0, 0));
  EXPECT_TRUE(r.report.non_type0_boundary_hexes.empty());
  expect_invariants(r.mesh, r.paths, 2);
}

TEST(EnvelopeDouble, KeepsGenusOfARing) {
  // 3x3x1 ring (a torus, Euler characteristic 0), both double schemes.
  const HexMesh ring = test::block_mesh(3, 3, 1, 1.0, [](int i, int j, int) { return !(i == 1 && j == 1); });
  for (EnvelopeScheme s : {EnvelopeScheme::DoubleMode2, EnvelopeScheme::DoubleNonIsomorphic}) {
    const EnvelopeResult r = envelope(ring, {}, nullptr, scheme(s));
    EXPECT_EQ(r.report.euler_characteristic, 0);
    expect_invariants(r.mesh, r.paths, 0);
    EXPECT_TRUE(r.report.non_type0_boundary_hexes.empty());
  }
}

TEST(EnvelopeDouble, NoneReturnsThePrimitive) {
  const BoxCase b = box_case(2);
  const EnvelopeResult r = envelope(b.mesh, b.paths, nullptr, scheme(EnvelopeScheme::None));
  EXPECT_EQ(r.mesh.hexes, b.mesh.hexes);
  EXPECT_TRUE(same_paths(r.paths, b.paths));
  EXPECT_EQ(r.report.new_hexes, 0);
}

// ---- Starting geometry --------------------------------------------------------------------------

TEST(EnvelopeGeometry, BoxDomainGivesPositiveVolumesAndOuterNodesOnTheSurface) {
  // The primitive 3x3x3 block [0,3]^3 inside the domain box [-0.5,3.5]^3.
  const BoxCase b = box_case(3);
  const auto domain = test::EnvelopePrismDomain::box(Vec3::Constant(-0.5), Vec3::Constant(3.5));
  for (EnvelopeScheme s : {EnvelopeScheme::Mode1, EnvelopeScheme::DoubleMode2, EnvelopeScheme::DoubleNonIsomorphic}) {
    const EnvelopeResult r = envelope(b.mesh, b.paths, &domain, scheme(s));
    SCOPED_TRACE(std::string(envelope_scheme_name(s)));
    EXPECT_TRUE(r.report.geometry_placed);
    EXPECT_EQ(r.report.new_hexes, r.mesh.hex_count() - 27);
    // On a box every new hex starts with positive volume and all corners positive.
    EXPECT_EQ(r.report.new_hexes_positive_volume, r.report.new_hexes);
    EXPECT_EQ(r.report.new_hexes_positive_jacobians, r.report.new_hexes);
    EXPECT_GT(r.report.new_hexes_min_scaled_jacobian, 0.1);
    for (int v = 0; v < r.mesh.node_count(); ++v) {
      const NodeConstraint& c = r.mesh.constraints[v];
      if (c.role == NodeRole::Interior) continue;
      EXPECT_NEAR(domain.signed_distance(r.mesh.positions[v]), 0.0, 1e-12);
      if (c.role == NodeRole::Junction) EXPECT_EQ(r.mesh.positions[v], domain.junction_position(c.id));
      if (c.role == NodeRole::Curve)
        EXPECT_NEAR((r.mesh.positions[v] - domain.closest_on_curve(r.mesh.positions[v], c.id)).norm(), 0.0, 1e-12);
    }
    // Primitive nodes do not move.
    for (int v = 0; v < 64; ++v) EXPECT_EQ(r.mesh.positions[v], b.mesh.positions[v]);
    // Deterministic.
    const EnvelopeResult again = envelope(b.mesh, b.paths, &domain, scheme(s));
    EXPECT_EQ(again.mesh.positions, r.mesh.positions);
    EXPECT_EQ(again.mesh.hexes, r.mesh.hexes);
  }
}

TEST(EnvelopeGeometry, CappedOpenPathsStartPositive) {
  // A 4x4x4 box with its 12 edge paths plus two open paths on the top face (Surface roles, as a
  // path on a smooth region would be): one with two isolated ends, one from an isolated end to a
  // box edge. Three caps; every new hex starts with all corners positive.
  BoxCase b = box_case(4);
  b.paths.push_back({12, {node_at(b.mesh, Vec3(1, 2, 4)), node_at(b.mesh, Vec3(2, 2, 4)), node_at(b.mesh, Vec3(3, 2, 4))}, false});
  b.paths.push_back({13, {node_at(b.mesh, Vec3(1, 3, 4)), node_at(b.mesh, Vec3(1, 4, 4))}, false});
  const auto domain = test::EnvelopePrismDomain::box(Vec3::Constant(-0.5), Vec3::Constant(4.5));
  const EnvelopeResult r = envelope(b.mesh, b.paths, &domain, {});
  EXPECT_EQ(r.report.capped_path_ends, 3);
  EXPECT_TRUE(r.report.non_type0_boundary_hexes.empty());
  expect_invariants(r.mesh, r.paths, 2);
  EXPECT_EQ(r.report.new_hexes_positive_jacobians, r.report.new_hexes);
}

TEST(EnvelopeGeometry, ConcaveEdgeOfAnLShapedBlockOpensItsSlit) {
  // 4x4x2 minus the quadrant i, j >= 2: 24 cells, 18 edge paths, a concave vertical edge at (2, 2).
  // The domain is the same L grown by 0.5, so the concave curve lies outside the primitive's
  // concave edge and both sides of its slit would project onto it without the slit offset.
  HexMesh m = test::block_mesh(4, 4, 2, 1.0, [](int i, int j, int) { return i < 2 || j < 2; });
  const auto paths = test::label_prism_block(m, test::EnvelopePrismDomain::l_shape(2, 0.0));
  const auto domain = test::EnvelopePrismDomain::l_shape(2, 0.5);
  const EnvelopeResult r = envelope(m, paths, &domain, {});
  EXPECT_EQ(r.report.characteristic_edges, 2 * (4 + 2 + 2 + 2 + 2 + 4) + 6 * 2);
  EXPECT_EQ(r.report.capped_path_ends, 0);
  EXPECT_TRUE(r.report.non_type0_boundary_hexes.empty());
  expect_invariants(r.mesh, r.paths, 2);
  EXPECT_EQ(r.report.new_hexes_positive_volume, r.report.new_hexes);
  EXPECT_EQ(r.report.new_hexes_positive_jacobians, r.report.new_hexes);
  // Without the offset the walls of the concave slit collapse onto the curve.
  EnvelopeOptions flat;
  flat.slit_offset_fraction = 0.0;
  const EnvelopeResult f = envelope(m, paths, &domain, flat);
  EXPECT_LT(f.report.new_hexes_positive_jacobians, f.report.new_hexes);
}

// ---- Options and errors -------------------------------------------------------------------------

TEST(EnvelopeOptions, ParseSchemeNames) {
  EXPECT_EQ(parse_envelope_scheme("none"), EnvelopeScheme::None);
  EXPECT_EQ(parse_envelope_scheme("mode1"), EnvelopeScheme::Mode1);
  EXPECT_EQ(parse_envelope_scheme("double-mode2"), EnvelopeScheme::DoubleMode2);
  EXPECT_EQ(parse_envelope_scheme("double-nonisomorphic"), EnvelopeScheme::DoubleNonIsomorphic);
  try {
    parse_envelope_scheme("mode3");
    FAIL() << "no error";
  } catch (const OptionError& e) {
    const std::string what = e.what();
    for (const char* name : {"mode3", "none", "mode1", "double-mode2", "double-nonisomorphic"})
      EXPECT_NE(what.find(name), std::string::npos) << what;
  }
  EnvelopeOptions o;
  o.first_layer_fraction = 1.0;
  EXPECT_THROW(validate(o), OptionError);
  o = {};
  o.slit_offset_fraction = -0.1;
  EXPECT_THROW(validate(o), OptionError);
  EXPECT_NO_THROW(validate(EnvelopeOptions{}));
}

TEST(EnvelopeErrors, BrokenInputIsAnInvariantError) {
  // Two cells touching along an edge only: not a closed 2-manifold.
  const HexMesh bad = test::block_mesh(2, 2, 1, 1.0, [](int i, int j, int) { return i == j; });
  EXPECT_THROW(envelope(bad, {}, nullptr, {}), InvariantError);
  // A path edge through the inside of the mesh (a diagonal is no edge at all).
  const HexMesh cube = test::block_mesh(1, 1, 1);
  EXPECT_THROW(envelope(cube, {{0, {0, 7}, false}}, nullptr, {}), InvariantError);
  EXPECT_THROW(envelope_mode2(cube, {{0, {0, 99}, false}}), InvariantError);
}

TEST(EnvelopeGeometry, StaircaseInACylinderStartsWithFewInvertedHexes) {
  // A voxel staircase (the cells of a 12 x 12 x 4 grid whose corners lie within 5 of the axis)
  // inside a 24-sided prism of radius 5.6 around it, grown 0.5 at both ends; every primitive
  // boundary node on its closest patch, no paths (so the rims are sharp edges nobody slits).
  // Closest points seen from the staircase nodes cross where the top / bottom faces meet the
  // steps: 96 of the 496 new hexes started inverted; targets sought along smoothed normals and
  // relaxed on their patches leave 16, all Step-1 hexes at the rims.
  constexpr int kSides = 24;
  constexpr double kRadius = 5.6, kCentre = 6.0;
  std::vector<test::EnvelopePrismDomain::Point2> polygon;
  for (int k = 0; k < kSides; ++k) {
    const double a = 2.0 * 3.14159265358979323846 * (k + 0.5) / kSides;
    polygon.push_back({kCentre + kRadius * std::cos(a), kCentre + kRadius * std::sin(a)});
  }
  const test::EnvelopePrismDomain domain(polygon, -0.5, 4.5);
  auto within = [&](double x, double y) { return std::hypot(x - kCentre, y - kCentre) <= 5.0; };
  HexMesh m = test::block_mesh(12, 12, 4, 1.0, [&](int i, int j, int) {
    return within(i, j) && within(i + 1, j) && within(i, j + 1) && within(i + 1, j + 1);
  });
  m.constraints.assign(m.positions.size(), {});
  for (const BoundaryQuad& q : boundary_quads(m))
    for (int v : q.nodes) m.constraints[v] = {NodeRole::Surface, domain.closest_patch(m.positions[v])};
  const EnvelopeResult r = envelope(m, {}, &domain, {});
  expect_invariants(r.mesh, r.paths, 2);
  EXPECT_GT(r.report.new_hexes, 300);
  // Away from the rims every new hex starts positive.
  int side_wall = 0, side_wall_positive = 0;
  for (int h = m.hex_count(); h < r.mesh.hex_count(); ++h) {
    const HexCorners x = hex_corners(r.mesh, h);
    double z_lo = 1e9, z_hi = -1e9;
    for (const Vec3& p : x) z_lo = std::min(z_lo, p.z()), z_hi = std::max(z_hi, p.z());
    if (z_lo < 0.5 || z_hi > 3.5) continue;
    ++side_wall;
    side_wall_positive += hex_jacobian(x) > 0.0;
  }
  EXPECT_GT(side_wall, 50);
  EXPECT_EQ(side_wall_positive, side_wall);
  EXPECT_GT(r.report.new_hexes_positive_jacobians, 0.95 * r.report.new_hexes);
  for (int v = 0; v < r.mesh.node_count(); ++v)
    if (r.mesh.constraints[v].role == NodeRole::Surface)
      EXPECT_NEAR(domain.signed_distance(r.mesh.positions[v]), 0.0, 1e-9) << "node " << v;
}
