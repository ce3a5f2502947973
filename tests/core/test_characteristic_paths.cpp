#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <set>

#include "geometry/features.hpp"
#include "geometry/shapes.hpp"
#include "geometry/surface_domain.hpp"
#include "src/characteristic_paths.hpp"
#include "src/common/errors.hpp"
#include "src/mesh_topology.hpp"
#include "src/primitive_mesh.hpp"
#include "support/analytic_domain.hpp"
#include "support/path_shapes.hpp"

using namespace hf;

namespace {

struct Case {
  test::AnalyticShape shape;
  PrimitiveMesh primitive;
  CharacteristicNodes nodes;
};

Case run(test::AnalyticShape shape, const ExpectedTopology& topo, GridOptions grid, PathOptions paths = {}) {
  Case c;
  c.shape = std::move(shape);
  test::PolyhedronDomain domain(c.shape);
  c.primitive = build_primitive_mesh(domain, topo, grid);
  c.nodes = select_characteristic_nodes(c.primitive.mesh, domain, c.shape.surface, c.shape.features, paths);
  return c;
}

std::string failures(const PathReport& r) {
  std::string s;
  for (const auto& f : r.failures) s += std::string(to_string(f.kind)) + ": " + f.message + "\n";
  return s;
}

// Every path is a simple chain of boundary edges from its start junction node to its end junction
// node (closed: back to its first node); paths share nodes only at junction nodes; roles match.
void expect_consistent(const Case& c) {
  const HexMesh& m = c.primitive.mesh;
  const FeatureGraph& g = c.shape.features;
  std::set<std::pair<int, int>> edges;
  std::set<int> boundary;
  for (const auto& q : boundary_quads(m))
    for (int k = 0; k < 4; ++k) {
      const int a = q.nodes[k], b = q.nodes[(k + 1) % 4];
      edges.insert({std::min(a, b), std::max(a, b)});
      boundary.insert(a);
    }
  EXPECT_EQ(c.nodes.report.boundary_quads, static_cast<int>(boundary_quads(m).size()));
  EXPECT_EQ(c.nodes.report.boundary_nodes, static_cast<int>(boundary.size()));
  ASSERT_EQ(c.nodes.paths.size(), g.curves.size());
  ASSERT_EQ(c.nodes.junction_nodes.size(), g.junctions.size());
  std::set<int> junction_nodes(c.nodes.junction_nodes.begin(), c.nodes.junction_nodes.end());
  EXPECT_EQ(junction_nodes.size(), g.junctions.size()) << "junction nodes must be distinct";
  for (size_t j = 0; j < g.junctions.size(); ++j) {
    const int v = c.nodes.junction_nodes[j];
    ASSERT_GE(v, 0);
    EXPECT_TRUE(boundary.count(v));
    EXPECT_EQ(m.constraints[v], (NodeConstraint{NodeRole::Junction, static_cast<int>(j)}));
  }
  std::map<int, int> owner;
  std::set<std::pair<int, int>> used_edges;
  for (size_t ci = 0; ci < g.curves.size(); ++ci) {
    const auto& p = c.nodes.paths[ci];
    const auto& cv = g.curves[ci];
    ASSERT_GE(p.nodes.size(), 2u) << "curve " << ci;
    EXPECT_EQ(p.curve, static_cast<int>(ci));
    EXPECT_EQ(p.closed, cv.closed || (cv.start_junction >= 0 && cv.start_junction == cv.end_junction));
    if (!cv.closed) {
      if (cv.start_junction >= 0) {
        EXPECT_EQ(p.nodes.front(), c.nodes.junction_nodes[cv.start_junction]);
      }
      if (cv.end_junction >= 0 && !p.closed) {
        EXPECT_EQ(p.nodes.back(), c.nodes.junction_nodes[cv.end_junction]);
      }
    }
    std::set<int> seen;
    const size_t n = p.nodes.size();
    for (size_t i = 0; i < n; ++i) {
      const int v = p.nodes[i];
      EXPECT_TRUE(seen.insert(v).second) << "curve " << ci << " repeats node " << v;
      if (!junction_nodes.count(v)) {
        EXPECT_EQ(m.constraints[v], (NodeConstraint{NodeRole::Curve, static_cast<int>(ci)}));
        EXPECT_TRUE(owner.emplace(v, static_cast<int>(ci)).second) << "node " << v << " on two paths";
      }
      if (i + 1 < n || p.closed) {
        const int a = v, b = p.nodes[(i + 1) % n];
        const std::pair<int, int> e{std::min(a, b), std::max(a, b)};
        EXPECT_TRUE(edges.count(e)) << "curve " << ci << ": step " << a << "-" << b << " is not a boundary edge";
        EXPECT_TRUE(used_edges.insert(e).second) << "edge used twice";
      }
    }
  }
  for (int v = 0; v < m.node_count(); ++v) {
    if (!boundary.count(v)) {
      EXPECT_EQ(m.constraints[v].role, NodeRole::Interior);
    } else if (m.constraints[v].role == NodeRole::Surface) {
      EXPECT_GE(m.constraints[v].id, 0);
      EXPECT_LT(m.constraints[v].id, g.patch_count);
    }
  }
}

// Each path stays within one cell of what the primitive boundary allows: from every curve sample,
// the path is at most one cell farther than the nearest boundary node.
void expect_close_to_curves(const Case& c) {
  const HexMesh& m = c.primitive.mesh;
  const double h = c.primitive.grid.cell_size_world;
  std::vector<Vec3> bnodes;
  std::set<int> boundary;
  for (const auto& q : boundary_quads(m))
    for (int v : q.nodes)
      if (boundary.insert(v).second) bnodes.push_back(m.positions[v]);
  for (size_t ci = 0; ci < c.shape.features.curves.size(); ++ci) {
    const auto& cv = c.shape.features.curves[ci];
    double nearest_worst = 0.0;
    for (int v : cv.vertices) {
      double d = 1e300;
      for (const auto& b : bnodes) d = std::min(d, (b - c.shape.surface.vertices[v]).norm());
      nearest_worst = std::max(nearest_worst, d);
    }
    const auto& r = c.nodes.report.curves[ci];
    EXPECT_LE(r.hausdorff_curve_to_path_world, nearest_worst + h) << "curve " << ci;
    EXPECT_LE(r.hausdorff_path_to_curve_world, nearest_worst + h) << "curve " << ci;
  }
}

Eigen::Matrix3d rotation_30_30() {
  return (Eigen::AngleAxisd(M_PI / 6, Vec3::UnitX()) * Eigen::AngleAxisd(M_PI / 6, Vec3::UnitY())).toRotationMatrix();
}

}  // namespace

TEST(CharacteristicPaths, AlignedBoxExact) {
  const Case c = run(test::box_shape(Vec3(0, 0, 0), Vec3(1, 1, 1)), {1, 0, 0}, GridOptions{});
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_consistent(c);
  expect_close_to_curves(c);
  const double h = 1.0 / 24;
  EXPECT_NEAR(c.nodes.report.cell_size_world, h, 1e-12);
  EXPECT_EQ(c.nodes.report.regions, 6);
  for (const auto& p : c.nodes.report.patches) {
    EXPECT_EQ(p.regions, 1);
    EXPECT_EQ(p.quads, 22 * 22);
    EXPECT_EQ(p.quads_closer_to_other_patch, 0);
  }
  for (const auto& p : c.nodes.paths) EXPECT_EQ(p.nodes.size(), 23u);  // along the primitive's edge
  for (const auto& r : c.nodes.report.curves) {
    EXPECT_NEAR(r.hausdorff_path_to_curve_world, std::sqrt(2.0) * h, 1e-9);
    EXPECT_NEAR(r.hausdorff_curve_to_path_world, std::sqrt(3.0) * h, 1e-9);
  }
  // Roles: 8 junctions, 12 x 21 curve nodes, 6 x 21 x 21 surface nodes.
  std::map<NodeRole, int> count;
  for (const auto& k : c.primitive.mesh.constraints) ++count[k.role];
  EXPECT_EQ(count[NodeRole::Junction], 8);
  EXPECT_EQ(count[NodeRole::Curve], 12 * 21);
  EXPECT_EQ(count[NodeRole::Surface], 6 * 21 * 21);
  EXPECT_EQ(count[NodeRole::Interior], 21 * 21 * 21);
  // Surface nodes carry the patch of their face: the top face (patch 0) is z = 23/24.
  for (int v = 0; v < c.primitive.mesh.node_count(); ++v)
    if (c.primitive.mesh.constraints[v].role == NodeRole::Surface && c.primitive.mesh.constraints[v].id == 0) {
      EXPECT_NEAR(c.primitive.mesh.positions[v].z(), 23.0 / 24, 1e-12);
    }
}

TEST(CharacteristicPaths, RotatedBoxGivesTwelvePathsAndSixRegions) {
  GridOptions o;
  o.cells_along_longest = 20;
  const Case c = run(test::transformed_shape(test::box_shape(Vec3(0, 0, 0), Vec3(1, 1, 1)), rotation_30_30(),
                                             Vec3(0.01, 0.02, 0.03)),
                     {1, 0, 0}, o);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_consistent(c);
  expect_close_to_curves(c);
  EXPECT_EQ(c.nodes.paths.size(), 12u);
  EXPECT_EQ(c.nodes.junction_nodes.size(), 8u);
  EXPECT_EQ(c.nodes.report.regions, 6);
  for (const auto& p : c.nodes.report.patches) EXPECT_EQ(p.regions, 1);
}

TEST(CharacteristicPaths, CylinderGivesTwoClosedPaths) {
  GridOptions o;
  o.cells_along_longest = 16;
  const Case c = run(test::cylinder_shape(0, 0, 1.0, 0.0, 1.2, 48), {1, 0, 0}, o);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_consistent(c);
  expect_close_to_curves(c);
  ASSERT_EQ(c.nodes.paths.size(), 2u);
  for (const auto& p : c.nodes.paths) EXPECT_TRUE(p.closed);
  EXPECT_TRUE(c.nodes.junction_nodes.empty());
  EXPECT_EQ(c.nodes.report.regions, 3);
}

TEST(CharacteristicPaths, LBlockGetsItsConcavePath) {
  GridOptions o;
  o.cell_size_world = 0.1;
  const Case c = run(test::prism_shape({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, {}, 0, 0.8), {1, 0, 0}, o);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_consistent(c);
  expect_close_to_curves(c);
  EXPECT_EQ(c.nodes.paths.size(), 18u);
  EXPECT_EQ(c.nodes.report.regions, 8);
  // The concave vertical edge at (1, 1): its path runs at x, y within a cell and a half of (1, 1).
  int concave = -1;
  for (size_t ci = 0; ci < c.shape.features.curves.size(); ++ci) {
    const auto& cv = c.shape.features.curves[ci];
    const Vec3 a = c.shape.surface.vertices[cv.vertices.front()];
    const Vec3 b = c.shape.surface.vertices[cv.vertices.back()];
    if (std::abs(a.x() - 1) < 1e-12 && std::abs(a.y() - 1) < 1e-12 && std::abs(b.x() - 1) < 1e-12 &&
        std::abs(b.y() - 1) < 1e-12)
      concave = static_cast<int>(ci);
  }
  ASSERT_GE(concave, 0);
  for (int v : c.nodes.paths[concave].nodes) {
    const Vec3& p = c.primitive.mesh.positions[v];
    EXPECT_LE((Eigen::Vector2d(p.x(), p.y()) - Eigen::Vector2d(1, 1)).norm(), 1.5 * 0.1 * std::sqrt(2.0) + 1e-9);
  }
}

TEST(CharacteristicPaths, PlateWithHoleGetsHoleEdgePaths) {
  GridOptions o;
  o.cell_size_world = 0.1;
  const Case c = run(test::prism_shape({{0, 0}, {3, 0}, {3, 2}, {0, 2}}, {test::regular_polygon(1.5, 1.0, 0.5, 32)}, 0, 0.8),
                     {1, 0, 1}, o);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_consistent(c);
  expect_close_to_curves(c);
  EXPECT_EQ(c.nodes.paths.size(), 14u);  // 12 box edges + 2 hole rims
  int closed = 0;
  for (const auto& p : c.nodes.paths) closed += p.closed;
  EXPECT_EQ(closed, 2);
  EXPECT_EQ(c.nodes.report.regions, 7);
}

TEST(CharacteristicPaths, IsDeterministic) {
  GridOptions o;
  o.cells_along_longest = 14;
  const auto shape = test::transformed_shape(test::box_shape(Vec3(0, 0, 0), Vec3(1, 0.7, 0.5)), rotation_30_30(),
                                             Vec3::Zero());
  const Case a = run(shape, {1, 0, 0}, o);
  const Case b = run(shape, {1, 0, 0}, o);
  for (size_t i = 0; i < a.nodes.paths.size(); ++i) EXPECT_EQ(a.nodes.paths[i].nodes, b.nodes.paths[i].nodes);
  EXPECT_EQ(a.nodes.junction_nodes, b.nodes.junction_nodes);
}

TEST(CharacteristicPaths, InvalidOptionsNameTheOption) {
  test::PolyhedronDomain d(test::box_shape(Vec3(0, 0, 0), Vec3(1, 1, 1)));
  GridOptions g;
  g.cells_along_longest = 6;
  PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, g);
  auto option_of = [&](PathOptions o) {
    try {
      select_characteristic_nodes(p.mesh, d, d.shape().surface, d.shape().features, o);
    } catch (const OptionError& e) {
      return e.option();
    }
    return std::string("none");
  };
  PathOptions o;
  o.tube_radius_cells = 0;
  EXPECT_EQ(option_of(o), "tube_radius_cells");
  o = {};
  o.samples_per_edge = 1;
  EXPECT_EQ(option_of(o), "samples_per_edge");
  o = {};
  o.reroute_passes = 0;
  EXPECT_EQ(option_of(o), "reroute_passes");
  o = {};
  o.length_weight = -1;
  EXPECT_EQ(option_of(o), "length_weight");
  o = {};
  o.hausdorff_spacing_cells = 0;
  EXPECT_EQ(option_of(o), "hausdorff_spacing_cells");
  o = {};
  o.max_path_distance_cells = -1;
  EXPECT_EQ(option_of(o), "max_path_distance_cells");
  o = {};
  o.min_curve_length_cells = std::nan("");
  EXPECT_EQ(option_of(o), "min_curve_length_cells");
}

TEST(CharacteristicPaths, CoarsestBoxStillRoutes) {
  // A 2 x 2 x 2 block of cells for a box: 8 junctions on a boundary of 26 nodes; each path is
  // corner - edge midpoint - corner and each face one region of 4 quads.
  test::PolyhedronDomain d(test::box_shape(Vec3(0, 0, 0), Vec3(1, 1, 1)));
  GridOptions g;
  g.cells_along_longest = 4;
  g.min_component_cells = 1;
  PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, g);
  ASSERT_EQ(p.mesh.hex_count(), 8);
  const auto r = select_characteristic_nodes(p.mesh, d, d.shape().surface, d.shape().features, {});
  EXPECT_EQ(r.paths.size(), 12u);
  EXPECT_EQ(r.report.regions, 6);
  EXPECT_TRUE(r.report.ok()) << failures(r.report);
  for (const auto& p : r.paths) EXPECT_EQ(p.nodes.size(), 3u);
}

TEST(CharacteristicPaths, RotatedLBlockKeepsCurveOrderAtConcaveJunctions) {
  // Rotated so that the junction nodes at the concave edge are staircase corners whose edges fit
  // the curves badly; independent shortest paths used to swap two curves there.
  GridOptions o;
  o.cell_size_world = 0.1;
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(0.3, Vec3::UnitX()) * Eigen::AngleAxisd(0.4, Vec3::UnitY())).toRotationMatrix();
  const Case c = run(test::transformed_shape(
                         test::prism_shape({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, {}, 0, 0.8), r, Vec3::Zero()),
                     {1, 0, 0}, o);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_consistent(c);
  expect_close_to_curves(c);
  EXPECT_EQ(c.nodes.report.regions, 8);
}

// ---- the real stage-1 chain: hf::shapes + find_features + make_surface_domain --------------------
namespace {

struct RealCase {
  SurfaceMesh surface;
  FeatureGraph features;
  std::unique_ptr<Domain> domain;
  PrimitiveMesh primitive;
  CharacteristicNodes nodes;
};

RealCase run_real(SurfaceMesh s, const ExpectedTopology& topo, const GridOptions& grid, double voxel_cells = 0.25,
                  const PathOptions& paths = {}) {
  RealCase c;
  c.surface = std::move(s);
  c.features = find_features(c.surface);
  const double h = resolve_cell_size(grid, bounding_box(c.surface));
  DomainOptions d;
  d.voxel_size_world = voxel_cells * h;
  d.band_width_world = 3 * h;
  c.domain = make_surface_domain(c.surface, c.features, d);
  c.primitive = build_primitive_mesh(*c.domain, topo, grid);
  c.nodes = select_characteristic_nodes(c.primitive.mesh, *c.domain, c.surface, c.features, paths);
  return c;
}

// The same checks as for the analytic shapes.
void expect_real_consistent(const RealCase& r) {
  Case c;
  c.shape.surface = r.surface;
  c.shape.features = r.features;
  c.primitive = r.primitive;
  c.nodes = r.nodes;
  expect_consistent(c);
  expect_close_to_curves(c);
  const TopologyReport t = check_topology(r.primitive.mesh);
  EXPECT_TRUE(t.closed_manifold()) << t.describe();
}

}  // namespace

TEST(CharacteristicPathsReal, BoxAndRotatedBox) {
  {
    const RealCase c = run_real(shapes::box(Vec3(0, 0, 0), Vec3(1, 1, 1)), {1, 0, 0}, GridOptions{});
    EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
    expect_real_consistent(c);
    EXPECT_EQ(c.primitive.mesh.hex_count(), 22 * 22 * 22);
    EXPECT_EQ(c.nodes.paths.size(), 12u);
    EXPECT_EQ(c.nodes.junction_nodes.size(), 8u);
    EXPECT_EQ(c.nodes.report.regions, 6);
  }
  {
    GridOptions o;
    o.cells_along_longest = 20;
    const RealCase c = run_real(shapes::transformed(shapes::box(Vec3(0, 0, 0), Vec3(1, 1, 1)), rotation_30_30(),
                                                    Vec3(0.01, 0.02, 0.03)),
                                {1, 0, 0}, o);
    EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
    expect_real_consistent(c);
    EXPECT_EQ(c.nodes.paths.size(), 12u);
    EXPECT_EQ(c.nodes.junction_nodes.size(), 8u);
    EXPECT_EQ(c.nodes.report.regions, 6);
  }
}

TEST(CharacteristicPathsReal, Cylinder) {
  GridOptions o;
  o.cells_along_longest = 16;
  const RealCase c = run_real(shapes::cylinder(Vec3(0, 0, 0), Vec3(0, 0, 1.2), 1.0, 48), {1, 0, 0}, o);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_real_consistent(c);
  ASSERT_EQ(c.nodes.paths.size(), 2u);
  for (const auto& p : c.nodes.paths) EXPECT_TRUE(p.closed);
  EXPECT_EQ(c.nodes.report.regions, 3);
}

TEST(CharacteristicPathsReal, LBlockAndPlateWithHole) {
  GridOptions o;
  o.cell_size_world = 0.1;
  {
    const RealCase c =
        run_real(shapes::extrusion({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, {}, 0, 0.8), {1, 0, 0}, o);
    EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
    expect_real_consistent(c);
    EXPECT_EQ(c.nodes.paths.size(), 18u);
    EXPECT_EQ(c.nodes.report.regions, 8);
  }
  {
    std::vector<shapes::Point2> hole;
    for (const auto& p : test::regular_polygon(1.5, 1.0, 0.5, 32)) hole.push_back({p[0], p[1]});
    const RealCase c = run_real(shapes::extrusion({{0, 0}, {3, 0}, {3, 2}, {0, 2}}, {hole}, 0, 0.8), {1, 0, 1}, o);
    EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
    expect_real_consistent(c);
    EXPECT_EQ(c.nodes.paths.size(), 14u);
    EXPECT_EQ(c.nodes.report.regions, 7);
  }
}

TEST(CharacteristicPathsReal, ThinPlateIsATopologyError) {
  EXPECT_THROW(run_real(shapes::box(Vec3(0, 0, 0), Vec3(1, 1, 0.03)), {1, 0, 0}, GridOptions{}), TopologyError);
}

TEST(CharacteristicPathsReal, CrankshaftQuarter) {
  // The default case: 27 curves (arcs, steps of 2 mm, the collar's concentric arcs 4.8 cells apart)
  // and 18 junctions on the symmetry planes.
  GridOptions o;
  o.target_hex_count = 30000;
  const RealCase c = run_real(shapes::crankshaft_quarter(), {1, 0, 0}, o, 0.5);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_real_consistent(c);
  EXPECT_EQ(c.nodes.paths.size(), c.features.curves.size());
  EXPECT_EQ(c.nodes.report.regions, c.features.patch_count);
  for (const auto& p : c.nodes.report.patches) EXPECT_EQ(p.regions, 1);
}

TEST(CharacteristicPathsReal, WallAboutACellHighKeepsItsOwnPatch) {
  // The T-slot's lips: the neck wall x = 2.25, 1.0 high, is 3.3 cells of 0.3 high, but the primitive
  // mesh (gap 0.5 cell) keeps only 2 of them, so the wall's region is the strip between the paths of
  // its two edges, 0.45 inside the wall and only 0.35 below the lip's top and above the slot's
  // ceiling. Votes of closest patches alone gave the strip the ceiling's patch (5 failures).
  GridOptions o;
  o.cells_along_longest = 20;
  const RealCase c = run_real(shapes::generate_shape("t_slot_block", {}), {1, 0, 0}, o);
  EXPECT_TRUE(c.nodes.report.ok()) << failures(c.nodes.report);
  expect_real_consistent(c);
  EXPECT_EQ(c.nodes.report.regions, c.features.patch_count);
  for (const auto& p : c.nodes.report.patches) EXPECT_EQ(p.regions, 1) << "patch " << p.patch;
  // Every Surface node of the primitive's face under the lip (x = 1.8, between the paths at y = 3.2
  // and 3.8) lies on the neck wall's patch.
  const int wall = c.domain->closest_patch(Vec3(2.25, 3.5, 3.0));
  int on_strip = 0;
  for (int v = 0; v < c.primitive.mesh.node_count(); ++v) {
    const Vec3& p = c.primitive.mesh.positions[v];
    const NodeConstraint& k = c.primitive.mesh.constraints[v];
    if (k.role != NodeRole::Surface || p.x() < 1.6 || p.x() > 2.25 || p.y() < 3.3 || p.y() > 3.7) continue;
    ++on_strip;
    EXPECT_EQ(k.id, wall) << "node " << v << " at " << p.transpose();
  }
  EXPECT_GT(on_strip, 0);
}

// ---- curves the cells cannot follow -------------------------------------------------------------
namespace {

double curve_length(const SurfaceMesh& s, const CharacteristicCurve& c) {
  double L = 0.0;
  for (size_t i = 0; i + 1 < c.vertices.size(); ++i) L += (s.vertices[c.vertices[i + 1]] - s.vertices[c.vertices[i]]).norm();
  if (c.closed) L += (s.vertices[c.vertices.front()] - s.vertices[c.vertices.back()]).norm();
  return L;
}

}  // namespace

TEST(CharacteristicPathsUnresolved, CurvesShorterThanHalfACellAreAbsent) {
  // A pyramid 0.06 wide on a box, cell 0.2: its 8 curves (0.06 and 0.052 long) get no path, its 5
  // junctions no node (no routed curve ends there), the box's 12 edges keep theirs.
  GridOptions o;
  o.cell_size_world = 0.2;
  const RealCase c = run_real(test::box_with_pyramid_bump(0.03), {1, 0, 0}, o);
  ASSERT_EQ(c.features.curves.size(), 20u);
  ASSERT_EQ(c.features.junctions.size(), 13u);
  const PathReport& rep = c.nodes.report;
  std::set<int> short_curves, unresolved;
  for (size_t k = 0; k < c.features.curves.size(); ++k) {
    const bool is_short = curve_length(c.surface, c.features.curves[k]) < 0.1;
    if (is_short) short_curves.insert(static_cast<int>(k));
    EXPECT_EQ(c.nodes.paths[k].nodes.empty(), is_short) << "curve " << k;
  }
  EXPECT_EQ(short_curves.size(), 8u);
  for (const auto& u : rep.unresolved) {
    unresolved.insert(u.curve);
    EXPECT_NEAR(u.length_world, curve_length(c.surface, c.features.curves[u.curve]), 1e-12);
  }
  EXPECT_EQ(unresolved, short_curves);
  int short_failures = 0;
  for (const auto& f : rep.failures) short_failures += f.kind == PathFailureKind::ShorterThanCell;
  EXPECT_EQ(short_failures, 8);
  // Half the shortest distance between a short curve's ends: a ridge, 0.03 sqrt(3).
  EXPECT_NEAR(rep.suggested_cell_size_world, 0.5 * 0.03 * std::sqrt(3.0), 1e-12);
  int bump_junctions = 0;
  for (size_t j = 0; j < c.features.junctions.size(); ++j) {
    const Vec3 p = c.surface.vertices[c.features.junctions[j].vertex];
    const bool on_bump = p.z() > 0.59 && (p - Vec3(1, 0.5, 0.6)).norm() < 0.05;
    bump_junctions += on_bump;
    EXPECT_EQ(c.nodes.junction_nodes[j] < 0, on_bump) << "junction " << j;
  }
  EXPECT_EQ(bump_junctions, 5);
  int junction_roles = 0;
  for (const NodeConstraint& k : c.primitive.mesh.constraints) {
    junction_roles += k.role == NodeRole::Junction;
    if (k.role == NodeRole::Surface) EXPECT_GE(k.id, 0);  // every top node is next to a path here
  }
  EXPECT_EQ(junction_roles, 8);
  EXPECT_EQ(rep.repatched_nodes, 0);
  EXPECT_EQ(rep.released_junctions, 0);  // never chosen: no routed curve ends there
}

TEST(CharacteristicPathsUnresolved, NodesOfARegionCrossedByUnresolvedCurvesGoToTheSurface) {
  // Cell 0.1 and curves under a cell skipped: the top face's region spans the pyramid's 4 patches
  // too, so under UnresolvedPatch::Any its nodes not next to a path are tied to the closest surface
  // point (patch -1), only there; with Region (the default) they keep the region's patch.
  GridOptions o;
  o.cell_size_world = 0.1;
  PathOptions p;
  p.min_curve_length_cells = 1.0;
  p.unresolved_patch = UnresolvedPatch::Any;
  const RealCase c = run_real(test::box_with_pyramid_bump(0.03), {1, 0, 0}, o, 0.25, p);
  EXPECT_EQ(c.nodes.report.unresolved.size(), 8u);
  int any_patch = 0;
  for (int v = 0; v < c.primitive.mesh.node_count(); ++v) {
    const NodeConstraint& k = c.primitive.mesh.constraints[v];
    if (k.role != NodeRole::Surface || k.id >= 0) continue;
    ++any_patch;
    EXPECT_GT(c.primitive.mesh.positions[v].z(), 0.4) << "node " << v;
  }
  EXPECT_GT(any_patch, 0);
  EXPECT_EQ(any_patch, c.nodes.report.repatched_nodes);
  p.unresolved_patch = UnresolvedPatch::Region;
  const RealCase r = run_real(test::box_with_pyramid_bump(0.03), {1, 0, 0}, o, 0.25, p);
  EXPECT_EQ(r.nodes.report.repatched_nodes, 0);
  for (const NodeConstraint& k : r.primitive.mesh.constraints)
    if (k.role == NodeRole::Surface) EXPECT_GE(k.id, 0);
  EXPECT_EQ(parse_unresolved_patch("closest"), UnresolvedPatch::Closest);
  EXPECT_EQ(unresolved_patch_name(UnresolvedPatch::Any), "any");
  EXPECT_THROW(parse_unresolved_patch("nearest"), OptionError);
}

TEST(CharacteristicPathsUnresolved, RoutingEveryCurvePinsTheBumpJunctions) {
  // min_curve_length_cells 0 routes the pyramid's curves too: whatever gets a path keeps its junctions.
  GridOptions o;
  o.cell_size_world = 0.2;
  PathOptions p;
  p.min_curve_length_cells = 0.0;
  const RealCase c = run_real(test::box_with_pyramid_bump(0.03), {1, 0, 0}, o, 0.25, p);
  for (const auto& f : c.nodes.report.failures) EXPECT_NE(f.kind, PathFailureKind::ShorterThanCell);
  for (size_t j = 0; j < c.features.junctions.size(); ++j) {
    bool routed_end = false;
    for (size_t k = 0; k < c.features.curves.size(); ++k) {
      const auto& cv = c.features.curves[k];
      routed_end = routed_end || (!c.nodes.paths[k].nodes.empty() &&
                                  (cv.start_junction == static_cast<int>(j) || cv.end_junction == static_cast<int>(j)));
    }
    EXPECT_EQ(c.nodes.junction_nodes[j] >= 0, routed_end) << "junction " << j;
  }
}

TEST(CharacteristicPathsUnresolved, PathsFartherThanTheLimitAreDropped) {
  // A cylinder's circles become chords of the circle on the returned mesh: a few hundredths of a
  // cell off. A limit below that drops both paths (FarFromCurve); the default keeps them.
  GridOptions o;
  o.cells_along_longest = 16;
  const SurfaceMesh cyl = shapes::cylinder(Vec3(0, 0, 0), Vec3(0, 0, 1.2), 1.0, 48);
  const RealCase keep = run_real(cyl, {1, 0, 0}, o);
  EXPECT_TRUE(keep.nodes.report.ok()) << failures(keep.nodes.report);
  EXPECT_TRUE(keep.nodes.report.unresolved.empty());
  PathOptions tight;
  tight.max_path_distance_cells = 1e-6;
  const RealCase drop = run_real(cyl, {1, 0, 0}, o, 0.25, tight);
  ASSERT_EQ(drop.nodes.report.unresolved.size(), 2u);
  int far = 0;
  for (const auto& f : drop.nodes.report.failures) far += f.kind == PathFailureKind::FarFromCurve;
  EXPECT_EQ(far, 2);
  for (const auto& p : drop.nodes.paths) EXPECT_TRUE(p.nodes.empty());
  for (const NodeConstraint& k : drop.primitive.mesh.constraints) EXPECT_NE(k.role, NodeRole::Curve);
  EXPECT_DOUBLE_EQ(drop.nodes.report.suggested_cell_size_world, 0.5 * keep.nodes.report.cell_size_world);
}

