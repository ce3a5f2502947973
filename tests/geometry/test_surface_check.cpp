// Surface checks on small broken meshes built procedurally (exact counts and places), topology
// and nesting, self-intersections against CGAL's own halfedge-mesh implementation, and every
// benchmark model (accepted ones valid, rejected ones with the defects their manifest names).
#include "geometry/surface_check.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "geometry/shapes.hpp"
#include "geometry/surface_io.hpp"
#include "src/common/errors.hpp"

namespace hf {
namespace {

namespace fs = std::filesystem;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;

SurfaceMesh unit_cube() { return shapes::box(Vec3(0, 0, 0), Vec3(1, 1, 1)); }

SurfaceReport checked(SurfaceMesh s, const CheckOptions& opts = {}) { return check_surface(s, opts); }

std::set<DefectKind> kinds(const SurfaceReport& r) {
  std::set<DefectKind> k;
  for (const auto& d : r.defects) k.insert(d.kind);
  return k;
}

// Index of the vertex at p (exact), -1 if none.
int vertex_at(const SurfaceMesh& s, const Vec3& p) {
  for (std::size_t i = 0; i < s.vertices.size(); ++i)
    if (s.vertices[i] == p) return static_cast<int>(i);
  return -1;
}

TEST(SurfaceCheck, CleanCubeHasNoDefectsAndExactTopology) {
  SurfaceMesh cube = shapes::box(Vec3(0, 0, 0), Vec3(2, 3, 4));
  SurfaceReport r = check_surface(cube);
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(r.defects.empty()) << r.text();
  EXPECT_TRUE(r.self_intersections_checked);
  EXPECT_EQ(r.vertex_count, 8u);
  EXPECT_EQ(r.triangle_count, 12u);
  ASSERT_EQ(r.topology.shells.size(), 1u);
  const ShellTopology& sh = r.topology.shells[0];
  EXPECT_TRUE(sh.closed);
  EXPECT_EQ(sh.vertices, 8);
  EXPECT_EQ(sh.edges, 18);
  EXPECT_EQ(sh.triangles, 12);
  EXPECT_EQ(sh.euler_characteristic, 2);
  EXPECT_EQ(sh.genus, 0);
  EXPECT_NEAR(sh.signed_volume, 24.0, 1e-12);
  EXPECT_EQ(sh.nesting_depth, 0);
  EXPECT_EQ(sh.parent, -1);
  EXPECT_FALSE(sh.cavity);
  EXPECT_EQ(r.topology.bodies, 1);
  EXPECT_EQ(r.topology.cavities, 0);
  EXPECT_EQ(r.topology.genus_sum, 0);
  EXPECT_EQ(r.topology.shell_of_triangle, std::vector<int>(12, 0));
  EXPECT_NE(r.text().find("status: valid"), std::string::npos);
  EXPECT_NO_THROW(require_valid_surface(r, "cube.stl"));
}

TEST(SurfaceCheck, TorusHasGenusOne) {
  SurfaceTopology t = surface_topology(shapes::torus(Vec3(0, 0, 0), 3.0, 1.0, 16, 8));
  ASSERT_EQ(t.shells.size(), 1u);
  EXPECT_TRUE(t.shells[0].closed);
  EXPECT_EQ(t.shells[0].euler_characteristic, 0);
  EXPECT_EQ(t.shells[0].genus, 1);
  EXPECT_GT(t.shells[0].signed_volume, 0.0);
  EXPECT_EQ(t.genus_sum, 1);
}

TEST(SurfaceCheck, CubeWithOneTriangleRemovedHasThreeOpenEdges) {
  SurfaceMesh cube = unit_cube();
  const Triangle removed = cube.triangles[0];
  cube.triangles.erase(cube.triangles.begin());
  SurfaceReport r = check_surface(cube);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(kinds(r), (std::set<DefectKind>{DefectKind::open_boundary_edges}));
  const SurfaceDefect* d = r.find(DefectKind::open_boundary_edges);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->count, 3u);
  EXPECT_EQ(d->severity, Severity::error);
  ASSERT_EQ(d->places.size(), 3u);
  for (const auto& p : d->places) {
    ASSERT_EQ(p.triangles.size(), 1u);
    // The midpoint of an edge of the removed triangle.
    bool found = false;
    for (int k = 0; k < 3; ++k)
      found = found || (p.point - 0.5 * (cube.vertices[removed[k]] + cube.vertices[removed[(k + 1) % 3]])).norm() < 1e-15;
    EXPECT_TRUE(found);
  }
  EXPECT_FALSE(r.topology.shells[0].closed);
  EXPECT_EQ(r.topology.shells[0].genus, -1);
  EXPECT_EQ(r.topology.open_shells, 1);
  EXPECT_EQ(r.topology.bodies, 0);
  // Euler characteristic of a disc: 8 - 18 + 11 = 1.
  EXPECT_EQ(r.topology.shells[0].euler_characteristic, 1);
}

TEST(SurfaceCheck, DuplicatedTriangle) {
  SurfaceMesh cube = unit_cube();
  cube.triangles.push_back(cube.triangles[5]);
  SurfaceReport r = check_surface(cube);
  const SurfaceDefect* d = r.find(DefectKind::duplicate_triangles);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->count, 1u);
  EXPECT_EQ(d->places[0].triangles, (std::vector<int>{5, 12}));
  // Its edges now have three triangles, and each directed edge of triangle 5 is used twice.
  EXPECT_EQ(r.count(DefectKind::non_manifold_edges), 3u);
  EXPECT_EQ(r.count(DefectKind::inconsistent_orientation), 3u);
  EXPECT_EQ(r.count(DefectKind::self_intersections), 0u);  // a duplicate is not also an intersection

  SurfaceMesh reversed = unit_cube();
  Triangle t = reversed.triangles[5];
  reversed.triangles.push_back({t[0], t[2], t[1]});
  SurfaceReport rr = check_surface(reversed);
  EXPECT_EQ(rr.count(DefectKind::duplicate_triangles), 1u);
  EXPECT_EQ(rr.count(DefectKind::non_manifold_edges), 3u);
}

TEST(SurfaceCheck, TwoCubesSharingAnEdge) {
  SurfaceMesh s = shapes::merged(unit_cube(), shapes::box(Vec3(1, 1, 0), Vec3(2, 2, 1)));
  weld_vertices(s, 0.0);
  ASSERT_EQ(s.vertices.size(), 14u);
  SurfaceReport r = check_surface(s);
  EXPECT_EQ(kinds(r), (std::set<DefectKind>{DefectKind::non_manifold_edges, DefectKind::inconsistent_orientation}))
      << r.text();
  const SurfaceDefect* d = r.find(DefectKind::non_manifold_edges);
  EXPECT_EQ(d->count, 1u);
  EXPECT_EQ(d->places[0].triangles.size(), 4u);
  EXPECT_EQ(d->places[0].point, Vec3(1, 1, 0.5));
  const int a = vertex_at(s, Vec3(1, 1, 0)), b = vertex_at(s, Vec3(1, 1, 1));
  EXPECT_EQ(d->places[0].edge, (std::array<int, 2>{std::min(a, b), std::max(a, b)}));
  EXPECT_EQ(d->places[0].vertex, -1);
  // Each cube traverses the edge once each way: both directed half-edges are repeated (one place).
  EXPECT_EQ(r.count(DefectKind::inconsistent_orientation), 2u);
  EXPECT_EQ(r.find(DefectKind::inconsistent_orientation)->places.size(), 1u);
  EXPECT_EQ(r.topology.shells.size(), 1u);  // edge-connected
}

TEST(SurfaceCheck, TwoCubesSharingAVertex) {
  SurfaceMesh s = shapes::merged(unit_cube(), shapes::box(Vec3(1, 1, 1), Vec3(2, 2, 2)));
  weld_vertices(s, 0.0);
  SurfaceReport r = check_surface(s);
  EXPECT_EQ(kinds(r), (std::set<DefectKind>{DefectKind::non_manifold_vertices})) << r.text();
  const SurfaceDefect* d = r.find(DefectKind::non_manifold_vertices);
  EXPECT_EQ(d->count, 1u);
  EXPECT_EQ(d->places[0].vertex, vertex_at(s, Vec3(1, 1, 1)));
  EXPECT_EQ(d->places[0].point, Vec3(1, 1, 1));
  // Two closed shells (they share only a vertex), two bodies.
  ASSERT_EQ(r.topology.shells.size(), 2u);
  EXPECT_TRUE(r.topology.shells[0].closed && r.topology.shells[1].closed);
  EXPECT_EQ(r.topology.shells[1].euler_characteristic, 2);
  EXPECT_EQ(r.topology.bodies, 2);
}

TEST(SurfaceCheck, FlippedTriangleGivesThreeRepeatedHalfEdges) {
  SurfaceMesh cube = unit_cube();
  std::swap(cube.triangles[7][1], cube.triangles[7][2]);
  SurfaceReport r = check_surface(cube);
  EXPECT_EQ(kinds(r), (std::set<DefectKind>{DefectKind::inconsistent_orientation}));
  const SurfaceDefect* d = r.find(DefectKind::inconsistent_orientation);
  EXPECT_EQ(d->count, 3u);
  for (const auto& p : d->places) {
    ASSERT_EQ(p.triangles.size(), 2u);
    EXPECT_TRUE(p.triangles[0] == 7 || p.triangles[1] == 7);
  }
  EXPECT_FALSE(r.topology.shells[0].closed);
}

// Reference: every pair of triangles, one from each of two disjoint shells, CGAL::do_intersect.
std::size_t brute_force_pairs(const SurfaceMesh& a, const SurfaceMesh& b) {
  auto tri = [](const SurfaceMesh& s, const Triangle& t) {
    auto p = [&](int i) { return K::Point_3(s.vertices[i].x(), s.vertices[i].y(), s.vertices[i].z()); };
    return K::Triangle_3(p(t[0]), p(t[1]), p(t[2]));
  };
  std::size_t n = 0;
  for (const auto& ta : a.triangles)
    for (const auto& tb : b.triangles) n += CGAL::do_intersect(tri(a, ta), tri(b, tb));
  return n;
}

TEST(SurfaceCheck, TwoIntersectingCubes) {
  SurfaceMesh a = unit_cube();
  SurfaceMesh b = shapes::box(Vec3(0.5, 0.25, 0.125), Vec3(1.5, 1.25, 1.125));
  SurfaceMesh s = shapes::merged(a, b);
  SurfaceReport r = check_surface(s);
  EXPECT_EQ(kinds(r), (std::set<DefectKind>{DefectKind::self_intersections})) << r.text();
  const std::size_t expected = brute_force_pairs(a, b);
  EXPECT_GT(expected, 0u);
  EXPECT_EQ(r.count(DefectKind::self_intersections), expected);
  for (const auto& p : r.find(DefectKind::self_intersections)->places) {
    ASSERT_EQ(p.triangles.size(), 2u);
    EXPECT_LT(p.triangles[0], 12);  // one triangle from each cube
    EXPECT_GE(p.triangles[1], 12);
  }
  CheckOptions no_si;
  no_si.self_intersections = false;
  SurfaceReport fast = checked(s, no_si);
  EXPECT_TRUE(fast.ok());
  EXPECT_FALSE(fast.self_intersections_checked);
  EXPECT_NE(fast.text().find("self-intersections not checked"), std::string::npos);
}

TEST(SelfIntersections, NeighbourCasesSharingAVertexOrAnEdge) {
  SurfaceMesh s;
  s.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  auto pairs_with = [&](std::vector<Vec3> extra, std::vector<Triangle> tris) {
    SurfaceMesh m = s;
    m.vertices.insert(m.vertices.end(), extra.begin(), extra.end());
    m.triangles = tris;
    return self_intersecting_pairs(m);
  };
  using Pairs = std::vector<std::array<int, 2>>;
  // Shared vertex, the other triangle's far edge pierces the first: a fold.
  EXPECT_EQ(pairs_with({{0.2, 0.2, -1}, {0.2, 0.2, 1}}, {{0, 1, 2}, {0, 3, 4}}), (Pairs{{0, 1}}));
  // Shared vertex, touching only there.
  EXPECT_EQ(pairs_with({{-1, -1, -1}, {-1, -1, 1}}, {{0, 1, 2}, {0, 3, 4}}), Pairs{});
  // Shared vertex, coplanar, one inside the other's corner.
  EXPECT_EQ(pairs_with({{0.5, 0.1, 0}, {0.1, 0.5, 0}}, {{0, 1, 2}, {0, 3, 4}}), (Pairs{{0, 1}}));
  // Shared vertex, coplanar, side by side.
  EXPECT_EQ(pairs_with({{-0.5, 0.1, 0}, {-0.1, 0.5, 0}}, {{0, 1, 2}, {0, 4, 3}}), Pairs{});
  // Shared edge: coplanar and folded onto each other / coplanar and flat / bent.
  EXPECT_EQ(pairs_with({{0.5, 0.5, 0}}, {{0, 1, 2}, {1, 0, 3}}), (Pairs{{0, 1}}));
  EXPECT_EQ(pairs_with({{0.5, -0.5, 0}}, {{0, 1, 2}, {1, 0, 3}}), Pairs{});
  EXPECT_EQ(pairs_with({{0.5, 0.5, 1}}, {{0, 1, 2}, {1, 0, 3}}), Pairs{});
  // No shared vertex: coplanar overlap, touching at a point, apart.
  EXPECT_EQ(pairs_with({{0.1, 0.1, 0}, {1.1, 0.1, 0}, {0.1, 1.1, 0}}, {{0, 1, 2}, {3, 4, 5}}), (Pairs{{0, 1}}));
  EXPECT_EQ(pairs_with({{1, 0, 0.0}, {2, 0, 1}, {2, 1, 0}}, {{0, 1, 2}, {3, 4, 5}}), (Pairs{{0, 1}}));
  EXPECT_EQ(pairs_with({{0.6, 0.6, 0}, {1, 1, 0}, {0.6, 1, 0}}, {{0, 1, 2}, {3, 4, 5}}), Pairs{});
  // Degenerate triangles are left out (they are reported as degenerate).
  EXPECT_EQ(pairs_with({{0.1, 0.1, -1}, {0.1, 0.1, 1}}, {{0, 1, 2}, {3, 3, 4}}), Pairs{});
}

// CGAL's halfedge-mesh implementation, for manifold inputs, as the reference.
std::vector<std::array<int, 2>> cgal_pairs(const SurfaceMesh& s) {
  CGAL::Surface_mesh<K::Point_3> m;
  using V = CGAL::Surface_mesh<K::Point_3>::Vertex_index;
  std::vector<V> vs;
  for (const auto& p : s.vertices) vs.push_back(m.add_vertex(K::Point_3(p.x(), p.y(), p.z())));
  for (const auto& t : s.triangles) m.add_face(vs[t[0]], vs[t[1]], vs[t[2]]);
  using F = CGAL::Surface_mesh<K::Point_3>::Face_index;
  std::vector<std::pair<F, F>> out;
  CGAL::Polygon_mesh_processing::self_intersections(m, std::back_inserter(out));
  std::vector<std::array<int, 2>> pairs;
  for (const auto& [f, g] : out) {
    int a = static_cast<int>(f.idx()), b = static_cast<int>(g.idx());
    pairs.push_back({std::min(a, b), std::max(a, b)});
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

TEST(SelfIntersections, MatchesCgalOnOverlappingSpheresAndTiltedGridBoxes) {
  // 2 x 20480 triangles: large enough for the parallel slab split.
  SurfaceMesh spheres = shapes::merged(shapes::sphere(Vec3(0, 0, 0), 1.0, 5), shapes::sphere(Vec3(0.7, 0.3, 0.2), 0.9, 5));
  std::vector<std::array<int, 2>> ours = self_intersecting_pairs(spheres);
  EXPECT_GT(ours.size(), 100u);
  EXPECT_EQ(ours, cgal_pairs(spheres));

  // Finely split boxes with coplanar overlapping faces, tilted so that coplanarity is inexact.
  SurfaceMesh a = shapes::box(Vec3(0, 0, 0), Vec3(1, 1, 1));
  SurfaceMesh b = shapes::box(Vec3(0.5, 0, 0), Vec3(1.5, 1, 1));  // shares the planes y, z = 0, 1
  SurfaceMesh boxes = shapes::merged(a, b);
  EXPECT_EQ(self_intersecting_pairs(boxes), cgal_pairs(boxes));
  EXPECT_FALSE(self_intersecting_pairs(boxes).empty());
  Eigen::Matrix3d rot = Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  SurfaceMesh tilted = shapes::transformed(boxes, rot, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(self_intersecting_pairs(tilted), cgal_pairs(tilted));
}

TEST(SurfaceCheck, InsideOutCubeIsFlippedAndReported) {
  SurfaceMesh s = shapes::inverted(shapes::box(Vec3(0, 0, 0), Vec3(1, 2, 3)));
  SurfaceReport r = check_surface(s);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(kinds(r), (std::set<DefectKind>{DefectKind::inverted_orientation}));
  const SurfaceDefect* d = r.find(DefectKind::inverted_orientation);
  EXPECT_EQ(d->severity, Severity::info);
  EXPECT_EQ(d->count, 1u);
  EXPECT_EQ(r.shells_flipped, 1);
  EXPECT_NEAR(r.topology.shells[0].signed_volume, 6.0, 1e-12);
  EXPECT_NE(r.text().find("(flipped)"), std::string::npos);
  // The surface itself was turned around: a second check finds nothing.
  SurfaceReport again = check_surface(s);
  EXPECT_TRUE(again.defects.empty()) << again.text();
  EXPECT_NEAR(surface_topology(s).shells[0].signed_volume, 6.0, 1e-12);
}

TEST(SurfaceCheck, CubeInACubeIsACavity) {
  SurfaceMesh s = shapes::merged(shapes::box(Vec3(0, 0, 0), Vec3(3, 3, 3)),
                                 shapes::inverted(shapes::box(Vec3(1, 1, 1), Vec3(2, 2, 2))));
  SurfaceReport r = check_surface(s);
  EXPECT_TRUE(r.defects.empty()) << r.text();
  ASSERT_EQ(r.topology.shells.size(), 2u);
  const auto& outer = r.topology.shells[0];
  const auto& inner = r.topology.shells[1];
  EXPECT_NEAR(outer.signed_volume, 27.0, 1e-12);
  EXPECT_NEAR(inner.signed_volume, -1.0, 1e-12);
  EXPECT_EQ(outer.nesting_depth, 0);
  EXPECT_EQ(inner.nesting_depth, 1);
  EXPECT_EQ(inner.parent, 0);
  EXPECT_TRUE(inner.cavity);
  EXPECT_FALSE(outer.cavity);
  EXPECT_EQ(r.topology.bodies, 1);
  EXPECT_EQ(r.topology.cavities, 1);
  EXPECT_EQ(r.topology.shell_of_triangle[12], 1);
}

TEST(SurfaceCheck, OutwardFacingCavityIsFlippedInward) {
  SurfaceMesh s = shapes::merged(shapes::box(Vec3(0, 0, 0), Vec3(3, 3, 3)), shapes::box(Vec3(1, 1, 1), Vec3(2, 2, 2)));
  SurfaceReport r = check_surface(s);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.count(DefectKind::inverted_orientation), 1u);
  EXPECT_EQ(r.find(DefectKind::inverted_orientation)->places[0].triangles, (std::vector<int>{12}));
  EXPECT_EQ(r.shells_flipped, 1);
  EXPECT_NEAR(r.topology.shells[1].signed_volume, -1.0, 1e-12);
  EXPECT_NEAR(surface_topology(s).shells[1].signed_volume, -1.0, 1e-12);
  EXPECT_NEAR(surface_topology(s).shells[0].signed_volume, 27.0, 1e-12);
}

TEST(SurfaceCheck, BodyInACavityInABody) {
  SurfaceMesh s = shapes::merged(shapes::merged(shapes::box(Vec3(0, 0, 0), Vec3(5, 5, 5)),
                                                shapes::inverted(shapes::box(Vec3(1, 1, 1), Vec3(4, 4, 4)))),
                                 shapes::box(Vec3(2, 2, 2), Vec3(3, 3, 3)));
  SurfaceMesh side = shapes::box(Vec3(6, 0, 0), Vec3(7, 1, 1));  // a separate body beside them
  s = shapes::merged(s, side);
  SurfaceReport r = check_surface(s);
  EXPECT_TRUE(r.defects.empty()) << r.text();
  ASSERT_EQ(r.topology.shells.size(), 4u);
  EXPECT_EQ(r.topology.shells[0].nesting_depth, 0);
  EXPECT_EQ(r.topology.shells[1].nesting_depth, 1);
  EXPECT_EQ(r.topology.shells[2].nesting_depth, 2);
  EXPECT_EQ(r.topology.shells[3].nesting_depth, 0);
  EXPECT_EQ(r.topology.shells[1].parent, 0);
  EXPECT_EQ(r.topology.shells[2].parent, 1);
  EXPECT_EQ(r.topology.shells[3].parent, -1);
  EXPECT_EQ(r.topology.bodies, 3);
  EXPECT_EQ(r.topology.cavities, 1);
}

TEST(SurfaceCheck, InvertedShellIsNotFlippedWhenTheSurfaceHasErrors) {
  SurfaceMesh s = shapes::inverted(unit_cube());
  s.vertices.push_back(Vec3(5, 5, 5));
  s.vertices.push_back(Vec3(6, 5, 5));
  s.vertices.push_back(Vec3(5, 6, 5));
  s.triangles.push_back({8, 9, 10});  // a stray open triangle
  const auto before = s.triangles;
  SurfaceReport r = check_surface(s);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.count(DefectKind::inverted_orientation), 1u);
  EXPECT_EQ(r.shells_flipped, 0);
  EXPECT_EQ(s.triangles, before);
  EXPECT_NE(r.text().find("not flipped"), std::string::npos);
}

TEST(SurfaceCheck, DegenerateTriangles) {
  SurfaceMesh s;
  s.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {0.5, 1e-13, 0}};
  s.triangles = {{0, 1, 2}, {0, 1, 3}, {0, 0, 2}, {0, 1, 4}};  // fine, collinear, repeated id, tiny
  SurfaceReport r = checked(s);
  const SurfaceDefect* d = r.find(DefectKind::degenerate_triangles);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->count, 3u);
  EXPECT_EQ(d->places[0].triangles, (std::vector<int>{1}));
  EXPECT_EQ(d->places[1].triangles, (std::vector<int>{2}));
  EXPECT_EQ(d->places[2].triangles, (std::vector<int>{3}));
  CheckOptions exact;
  exact.degenerate_area_relative = 0.0;
  EXPECT_EQ(checked(s, exact).count(DefectKind::degenerate_triangles), 2u);
  exact.degenerate_area_relative = -1.0;
  EXPECT_THROW(checked(s, exact), OptionError);
}

TEST(SurfaceCheck, NonFiniteCoordinatesAreReportedWithoutCrashing) {
  SurfaceMesh s = unit_cube();
  s.vertices[3] = Vec3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  s.vertices[5].z() = std::numeric_limits<double>::infinity();
  SurfaceReport r = checked(s);
  const SurfaceDefect* d = r.find(DefectKind::non_finite_coordinates);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->count, 2u);
  EXPECT_EQ(d->places[0].vertex, 3);
  EXPECT_EQ(d->places[1].vertex, 5);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.topology.shells[0].signed_volume, 0.0);
}

TEST(SurfaceCheck, UnusedVerticesAreAWarning) {
  SurfaceMesh s = unit_cube();
  s.vertices.push_back(Vec3(9, 9, 9));
  SurfaceReport r = checked(s);
  EXPECT_TRUE(r.ok());
  const SurfaceDefect* d = r.find(DefectKind::unused_vertices);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->severity, Severity::warning);
  EXPECT_EQ(d->count, 1u);
  EXPECT_EQ(d->places[0].vertex, 8);
  EXPECT_NO_THROW(require_valid_surface(r, "x.stl"));
}

TEST(SurfaceCheck, EmptyAndInvalidIdsAreErrorsNotCrashes) {
  SurfaceReport e = checked(SurfaceMesh{});
  EXPECT_EQ(kinds(e), (std::set<DefectKind>{DefectKind::empty_mesh}));
  EXPECT_FALSE(e.ok());
  SurfaceMesh s = unit_cube();
  s.triangles[4][2] = 99;
  s.triangles[6][0] = -1;
  SurfaceReport r = checked(s);
  EXPECT_EQ(r.count(DefectKind::invalid_vertex_ids), 2u);
  EXPECT_EQ(r.topology.shell_of_triangle[4], -1);
  EXPECT_EQ(r.count(DefectKind::open_boundary_edges), 6u);  // the two triangles take part in nothing
}

TEST(SurfaceCheck, MaxPlacesLimitsPlacesNotCounts) {
  SurfaceMesh cube = unit_cube();
  cube.triangles.erase(cube.triangles.begin() + 3);
  cube.triangles.erase(cube.triangles.begin());
  CheckOptions opts;
  opts.max_places = 1;
  SurfaceReport r = checked(cube, opts);
  const SurfaceDefect* d = r.find(DefectKind::open_boundary_edges);
  ASSERT_NE(d, nullptr);
  EXPECT_GT(d->count, 1u);
  EXPECT_EQ(d->places.size(), 1u);
  EXPECT_NE(r.text().find("more"), std::string::npos);
  opts.max_places = -1;
  EXPECT_THROW(checked(cube, opts), OptionError);
}

TEST(SurfaceCheck, RequireValidSurfaceNamesFileKindCountAndPlaces) {
  SurfaceMesh cube = unit_cube();
  cube.triangles.erase(cube.triangles.begin());
  SurfaceReport r = checked(cube);
  try {
    require_valid_surface(r, "part.stl");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "part.stl");
    EXPECT_NE(e.defect().find("open_boundary_edges: 3"), std::string::npos) << e.what();
    EXPECT_NE(e.where().find("triangle"), std::string::npos) << e.what();
    EXPECT_NE(e.where().find("edge "), std::string::npos) << e.what();
    EXPECT_NE(e.hint().find("--weld-tolerance"), std::string::npos) << e.what();
  }
  const std::string text = r.text();
  EXPECT_NE(text.find("open_boundary_edges: 3"), std::string::npos) << text;
  EXPECT_NE(text.find("status: INVALID"), std::string::npos);
  EXPECT_NE(text.find("topology: 1 shells"), std::string::npos);
}

TEST(DefectKindNames, RoundTripAndUnknownNameListsValidOnes) {
  for (DefectKind k : {DefectKind::empty_mesh, DefectKind::invalid_vertex_ids, DefectKind::non_finite_coordinates,
                       DefectKind::degenerate_triangles, DefectKind::duplicate_triangles, DefectKind::open_boundary_edges,
                       DefectKind::non_manifold_edges, DefectKind::non_manifold_vertices,
                       DefectKind::inconsistent_orientation, DefectKind::self_intersections,
                       DefectKind::inverted_orientation, DefectKind::unused_vertices})
    EXPECT_EQ(parse_defect_kind(to_string(k)), k);
  try {
    parse_defect_kind("holes");
    FAIL();
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("open_boundary_edges"), std::string::npos);
  }
}

TEST(SurfaceCheck, DeterministicAcrossRuns) {
  SurfaceMesh s = shapes::merged(shapes::sphere(Vec3(0, 0, 0), 1.0, 5), shapes::sphere(Vec3(0.7, 0.3, 0.2), 0.9, 5));
  SurfaceMesh t = s;
  EXPECT_EQ(checked(s).text(), checked(t).text());
}

// ---- The benchmark models (skipped when the shared folder is absent) ----

std::string models_dir() { return std::string(HEXFORGE_SHARED_DIR) + "/bench/models"; }

// Rows of a markdown table in MANIFEST.md following the heading that starts with `section`:
// file name -> last column.
std::map<std::string, std::string> manifest_rows(const std::string& section) {
  std::ifstream f(models_dir() + "/MANIFEST.md");
  std::map<std::string, std::string> rows;
  std::string line;
  bool in = false;
  while (std::getline(f, line)) {
    if (line.rfind("## ", 0) == 0) in = line.rfind("## " + section, 0) == 0;
    if (!in || line.rfind("| ", 0) != 0 || line.rfind("| file", 0) == 0 || line.rfind("|---", 0) == 0) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, '|')) cols.push_back(c);
    auto trim = [](std::string x) {
      x.erase(0, x.find_first_not_of(' '));
      x.erase(x.find_last_not_of(' ') + 1);
      return x;
    };
    if (cols.size() > 2) rows[trim(cols[1])] = trim(cols.back());
  }
  return rows;
}

// The defect kinds a manifest "reason" names. Unknown phrases fail, so new reasons get noticed.
std::set<DefectKind> reason_kinds(const std::string& reason) {
  std::set<DefectKind> k;
  std::stringstream ss(reason);
  std::string part;
  while (std::getline(ss, part, ';')) {
    auto has = [&](const char* w) { return part.find(w) != std::string::npos; };
    if (has("after welding")) continue;  // a note on the tolerance weld, checked separately
    if (has("open:")) k.insert(DefectKind::open_boundary_edges);
    else if (has("non-manifold edges")) k.insert(DefectKind::non_manifold_edges);
    else if (has("non-manifold vertices")) k.insert(DefectKind::non_manifold_vertices);
    else if (has("inconsistent orientation")) k.insert(DefectKind::inconsistent_orientation);
    else if (has("duplicate triangles")) k.insert(DefectKind::duplicate_triangles);
    else if (has("degenerate triangles")) k.insert(DefectKind::degenerate_triangles);
    else if (has("self-intersecting")) k.insert(DefectKind::self_intersections);
    else ADD_FAILURE() << "unknown manifest reason '" << part << "'";
  }
  return k;
}

TEST(SurfaceModels, AcceptedModelsAreValid) {
  if (!fs::exists(models_dir() + "/MANIFEST.md")) GTEST_SKIP() << "no " << models_dir();
  const auto rows = manifest_rows("Models");
  ASSERT_GE(rows.size(), 40u);
  auto t0 = std::chrono::steady_clock::now();
  for (const auto& [file, notes] : rows) {
    SCOPED_TRACE(file);
    SurfaceMesh s = read_surface(models_dir() + "/" + file);
    SurfaceReport r = check_surface(s);
    EXPECT_TRUE(r.ok()) << r.text();
    EXPECT_EQ(r.topology.bodies, 1);
    EXPECT_EQ(r.topology.cavities, 0);
    if (file == "avax_Bunny.off") {
      EXPECT_EQ(r.count(DefectKind::inverted_orientation), 1u);
      EXPECT_EQ(r.shells_flipped, 1);
      EXPECT_GT(surface_topology(s).shells[0].signed_volume, 0.0);
    } else {
      EXPECT_TRUE(r.defects.empty()) << r.text();
    }
  }
  std::printf("[ info ] %zu accepted models read and checked in %.2f s\n", rows.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

TEST(SurfaceModels, AcceptedModelGenusMatchesManifest) {
  if (!fs::exists(models_dir() + "/MANIFEST.md")) GTEST_SKIP() << "no " << models_dir();
  // The genus column is the 8th; read it straight from the table.
  std::ifstream f(models_dir() + "/MANIFEST.md");
  std::string line;
  bool in = false;
  int checked_models = 0;
  while (std::getline(f, line)) {
    if (line.rfind("## ", 0) == 0) in = line.rfind("## Models", 0) == 0;
    if (!in || line.rfind("| ", 0) != 0 || line.rfind("| file", 0) == 0) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, '|')) cols.push_back(c);
    if (cols.size() < 9) continue;
    const std::string file = cols[1].substr(1, cols[1].size() - 2);
    const int genus = std::stoi(cols[8]);
    SurfaceTopology t = surface_topology(read_surface(models_dir() + "/" + file));
    EXPECT_EQ(t.genus_sum, genus) << file;
    ++checked_models;
  }
  EXPECT_GE(checked_models, 40);
}

TEST(SurfaceModels, RejectedModelsReportTheManifestDefects) {
  if (!fs::exists(models_dir() + "/MANIFEST.md")) GTEST_SKIP() << "no " << models_dir();
  const auto rows = manifest_rows("Rejected");
  ASSERT_GE(rows.size(), 35u);
  // The manifest counted after fan triangulation of polygon faces (its "#tris" column): read the
  // same way, so that fan artefacts it lists (eng_crankshaft's non-manifold edge) are there too.
  ReadOptions as_manifest;
  as_manifest.polygons = PolygonTriangulation::fan;
  auto t0 = std::chrono::steady_clock::now();
  for (const auto& [file, reason] : rows) {
    SCOPED_TRACE(file + ": " + reason);
    const std::string path = models_dir() + "/rejected/" + file;
    SurfaceMesh s = read_surface(path, as_manifest);
    // The faces of a 20^3 hex grid give ~10M touching box pairs (seconds of exact coplanar
    // predicates); its manifest reason names no self-intersection, so that test is skipped there.
    CheckOptions opts;
    opts.self_intersections = file != "igl_cube_40k.obj";
    SurfaceReport r = check_surface(s, opts);
    EXPECT_FALSE(r.ok());
    const std::set<DefectKind> found = kinds(r);
    for (DefectKind k : reason_kinds(reason)) EXPECT_TRUE(found.count(k)) << "missing " << to_string(k) << "\n" << r.text();
    EXPECT_THROW(require_valid_surface(r, path), InputError);

    // "after welding coincident verts: B boundary / N non-manifold edges": a weld at the
    // manifest's tolerance (1e-7 of the box diagonal) must give exactly those counts.
    const auto at = reason.find("after welding coincident verts: ");
    if (at != std::string::npos) {
      int boundary = -1, nonmanifold = -1;
      std::sscanf(reason.c_str() + at, "after welding coincident verts: %d boundary / %d non-manifold", &boundary,
                  &nonmanifold);
      ReadOptions weld = as_manifest;
      weld.weld_tolerance_world = 1e-7 * bounding_box(s).diagonal();
      SurfaceMesh w = read_surface(path, weld);
      CheckOptions topo_only;
      topo_only.self_intersections = false;
      SurfaceReport rw = check_surface(w, topo_only);
      EXPECT_EQ(rw.count(DefectKind::open_boundary_edges), static_cast<std::size_t>(boundary));
      EXPECT_EQ(rw.count(DefectKind::non_manifold_edges), static_cast<std::size_t>(nonmanifold));
    }
  }
  std::printf("[ info ] %zu rejected models read and checked in %.2f s\n", rows.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

}  // namespace
}  // namespace hf
