// Procedural shapes: closed, consistently oriented, outward, with the analytic volume and topology.
#include "geometry/shapes.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <vector>

#include "src/common/errors.hpp"

namespace hf::shapes {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct SurfaceFacts {
  bool closed_oriented = false;  // every directed edge once, and its reverse once
  bool degenerate_free = false;  // no triangle with a repeated vertex or zero area
  double volume = 0.0;
  int shells = 0;
  int euler = 0;  // V - E + F over vertices used by triangles
};

SurfaceFacts analyse(const SurfaceMesh& s) {
  SurfaceFacts f;
  std::map<std::pair<int, int>, int> directed;
  f.degenerate_free = true;
  for (const auto& t : s.triangles) {
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
    const Vec3& a = s.vertices[t[0]];
    const Vec3 n = (s.vertices[t[1]] - a).cross(s.vertices[t[2]] - a);
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || n.norm() == 0.0) f.degenerate_free = false;
    f.volume += a.dot((s.vertices[t[1]]).cross(s.vertices[t[2]])) / 6.0;
  }
  f.closed_oriented = !s.triangles.empty();
  for (const auto& [e, count] : directed) {
    auto rev = directed.find({e.second, e.first});
    if (count != 1 || rev == directed.end() || rev->second != 1) f.closed_oriented = false;
  }
  // Shells: connected components of triangles through shared vertices.
  std::vector<int> parent(s.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::set<int> used;
  for (const auto& t : s.triangles)
    for (int k = 0; k < 3; ++k) {
      used.insert(t[k]);
      parent[find(t[k])] = find(t[(k + 1) % 3]);
    }
  std::set<int> roots;
  for (int v : used) roots.insert(find(v));
  f.shells = static_cast<int>(roots.size());
  f.euler = static_cast<int>(used.size()) - static_cast<int>(directed.size() / 2) +
            static_cast<int>(s.triangles.size());
  return f;
}

bool self_intersects(const SurfaceMesh& s) {
  using Mesh = CGAL::Surface_mesh<CGAL::Exact_predicates_inexact_constructions_kernel::Point_3>;
  Mesh m;
  std::vector<Mesh::Vertex_index> ids;
  for (const auto& v : s.vertices) ids.push_back(m.add_vertex({v.x(), v.y(), v.z()}));
  for (const auto& t : s.triangles) m.add_face(ids[t[0]], ids[t[1]], ids[t[2]]);
  return CGAL::Polygon_mesh_processing::does_self_intersect(m);
}

// For looking at a shape: HEXFORGE_SHAPES_STL_DIR=/tmp ./test_geometry writes <name>.stl there.
void maybe_write_stl(const SurfaceMesh& s, const std::string& name) {
  const char* dir = std::getenv("HEXFORGE_SHAPES_STL_DIR");
  if (!dir) return;
  std::ofstream f(std::string(dir) + "/" + name + ".stl", std::ios::binary);
  char header[80] = {};
  f.write(header, 80);
  const auto count = static_cast<uint32_t>(s.triangles.size());
  f.write(reinterpret_cast<const char*>(&count), 4);
  for (const auto& t : s.triangles) {
    const Vec3& a = s.vertices[t[0]];
    const Vec3 n = (s.vertices[t[1]] - a).cross(s.vertices[t[2]] - a).normalized();
    float data[12];
    for (int k = 0; k < 3; ++k) data[k] = static_cast<float>(n[k]);
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) data[3 + 3 * c + k] = static_cast<float>(s.vertices[t[c]][k]);
    f.write(reinterpret_cast<const char*>(data), sizeof data);
    const uint16_t attribute = 0;
    f.write(reinterpret_cast<const char*>(&attribute), 2);
  }
}

void expect_closed_outward(const SurfaceMesh& s, int shells, int euler) {
  const SurfaceFacts f = analyse(s);
  EXPECT_TRUE(f.closed_oriented);
  EXPECT_TRUE(f.degenerate_free);
  EXPECT_GT(f.volume, 0.0);
  EXPECT_EQ(f.shells, shells);
  EXPECT_EQ(f.euler, euler);
}

TEST(Shapes, BoxIsClosedOutwardWithExactVolume) {
  const SurfaceMesh s = box(Vec3(-1, 0, 2), Vec3(2, 1, 4));
  EXPECT_EQ(s.vertices.size(), 8u);
  EXPECT_EQ(s.triangles.size(), 12u);
  expect_closed_outward(s, 1, 2);
  EXPECT_NEAR(analyse(s).volume, 3.0 * 1.0 * 2.0, 1e-12);
  EXPECT_THROW(box(Vec3(0, 0, 0), Vec3(1, 0, 1)), OptionError);
}

TEST(Shapes, CylinderHasPolygonVolumeAndVerticesOnSymmetryPlanes) {
  const int n = 64;
  const double r = 2.0, h = 5.0;
  const SurfaceMesh s = cylinder(Vec3(1, 2, 3), Vec3(0, 0, h), r, n);
  expect_closed_outward(s, 1, 2);
  const double polygon_volume = 0.5 * n * r * r * std::sin(2.0 * kPi / n) * h;
  EXPECT_NEAR(analyse(s).volume, polygon_volume, 1e-9);
  EXPECT_NEAR(analyse(s).volume, kPi * r * r * h, 0.01 * kPi * r * r * h);
  // Axis z starts at +x; the vertices at 0, 90, 180, 270 degrees lie exactly on the planes.
  EXPECT_EQ(s.vertices[0], Vec3(3, 2, 3));
  EXPECT_EQ(s.vertices[n / 4], Vec3(1, 4, 3));
  EXPECT_EQ(s.vertices[n / 2], Vec3(-1, 2, 3));
  // Axis x starts at +y, then +z.
  const SurfaceMesh sx = cylinder(Vec3(0, 0, 0), Vec3(4, 0, 0), 1.0, 8);
  expect_closed_outward(sx, 1, 2);
  EXPECT_EQ(sx.vertices[0], Vec3(0, 1, 0));
  EXPECT_EQ(sx.vertices[2], Vec3(0, 0, 1));
  // A slanted axis is still outward with the same volume.
  const SurfaceMesh slanted = cylinder(Vec3(0, 0, 0), Vec3(1, 2, 2), 0.5, 16);
  expect_closed_outward(slanted, 1, 2);
  EXPECT_NEAR(analyse(slanted).volume, 0.5 * 16 * 0.25 * std::sin(2.0 * kPi / 16) * 3.0, 1e-12);
  EXPECT_THROW(cylinder(Vec3(0, 0, 0), Vec3(0, 0, 1), 1.0, 2), OptionError);
  EXPECT_THROW(cylinder(Vec3(0, 0, 0), Vec3(0, 0, 0), 1.0, 8), OptionError);
}

TEST(Shapes, IcosphereConvergesToBallVolume) {
  const SurfaceMesh s0 = sphere(Vec3(0, 0, 0), 1.0, 0);
  EXPECT_EQ(s0.triangles.size(), 20u);
  expect_closed_outward(s0, 1, 2);
  const SurfaceMesh s = sphere(Vec3(1, 1, 1), 2.0, 4);
  EXPECT_EQ(s.triangles.size(), 20u * 256u);
  EXPECT_EQ(s.vertices.size(), 2562u);  // 10 * 4^k + 2
  expect_closed_outward(s, 1, 2);
  const double ball = 4.0 / 3.0 * kPi * 8.0;
  EXPECT_LT(analyse(s).volume, ball);  // inscribed
  EXPECT_NEAR(analyse(s).volume, ball, 0.01 * ball);
  for (const auto& v : s.vertices) EXPECT_NEAR((v - Vec3(1, 1, 1)).norm(), 2.0, 1e-12);
}

TEST(Shapes, TorusIsGenusOne) {
  const double R = 3.0, r = 1.0;
  const SurfaceMesh s = torus(Vec3(0, 0, 1), R, r, 64, 32);
  expect_closed_outward(s, 1, 0);  // Euler characteristic 0: genus 1
  const double analytic = 2.0 * kPi * kPi * R * r * r;
  EXPECT_NEAR(analyse(s).volume, analytic, 0.01 * analytic);
  EXPECT_THROW(torus(Vec3(0, 0, 0), 1.0, 1.0, 8, 8), OptionError);
}

TEST(Shapes, ExtrusionOfLShape) {
  // L shape given clockwise: orientation is fixed internally.
  const std::vector<Point2> l = {{0, 0}, {0, 2}, {1, 2}, {1, 1}, {3, 1}, {3, 0}};
  const SurfaceMesh s = extrusion(l, {}, -1.0, 1.0);
  expect_closed_outward(s, 1, 2);
  EXPECT_NEAR(analyse(s).volume, 4.0 * 2.0, 1e-12);
}

TEST(Shapes, ExtrusionWithTwoHolesIsGenusTwo) {
  const std::vector<Point2> outer = {{0, 0}, {10, 0}, {10, 4}, {0, 4}};
  const std::vector<Point2> square = {{1, 1}, {3, 1}, {3, 3}, {1, 3}};  // counter-clockwise
  std::vector<Point2> octagon;
  for (int i = 0; i < 8; ++i) octagon.push_back({7 + std::cos(-i * kPi / 4), 2 + std::sin(-i * kPi / 4)});
  const SurfaceMesh s = extrusion(outer, {square, octagon}, 0.0, 0.5);
  expect_closed_outward(s, 1, -2);  // 2 - 2g with g = 2
  const double octagon_area = 0.5 * 8 * std::sin(kPi / 4);
  EXPECT_NEAR(analyse(s).volume, (40.0 - 4.0 - octagon_area) * 0.5, 1e-12);
}

TEST(Shapes, ExtrusionRejectsBadPolygons) {
  const std::vector<Point2> bowtie = {{0, 0}, {1, 1}, {1, 0}, {0, 1}};
  EXPECT_THROW(extrusion(bowtie, {}, 0, 1), InputError);
  const std::vector<Point2> outer = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const std::vector<Point2> outside = {{2, 0}, {3, 0}, {3, 1}};
  EXPECT_THROW(extrusion(outer, {outside}, 0, 1), InputError);
  EXPECT_THROW(extrusion(outer, {}, 1, 1), OptionError);
}

TEST(Shapes, TransformMergeInvert) {
  const SurfaceMesh b = box(Vec3(0, 0, 0), Vec3(1, 2, 3));
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(0.3, Vec3(1, 1, 0).normalized()).toRotationMatrix();
  const SurfaceMesh r = transformed(b, rot, Vec3(5, 0, 0));
  expect_closed_outward(r, 1, 2);
  EXPECT_NEAR(analyse(r).volume, 6.0, 1e-12);
  // A mirror keeps the surface outward.
  const SurfaceMesh m = transformed(b, Eigen::Vector3d(-1, 1, 1).asDiagonal().toDenseMatrix(), Vec3::Zero());
  EXPECT_NEAR(analyse(m).volume, 6.0, 1e-12);
  EXPECT_TRUE(analyse(m).closed_oriented);

  const SurfaceMesh two = merged(b, r);
  expect_closed_outward(two, 2, 4);
  EXPECT_NEAR(analyse(two).volume, 12.0, 1e-12);

  // Cavity: outer box with an inverted inner sphere.
  const SurfaceMesh hole = inverted(sphere(Vec3(0.5, 1, 1.5), 0.4, 2));
  EXPECT_LT(analyse(hole).volume, 0.0);
  const SurfaceMesh cavity = merged(b, hole);
  const SurfaceFacts f = analyse(cavity);
  EXPECT_TRUE(f.closed_oriented);
  EXPECT_EQ(f.shells, 2);
  EXPECT_NEAR(f.volume, 6.0 + analyse(hole).volume, 1e-12);
  EXPECT_LT(f.volume, 6.0);
}

TEST(Shapes, RevolvedSteppedProfile) {
  // Given clockwise in (r, z): orientation is fixed internally.
  const std::vector<Point2> profile = {{0, 3}, {1, 3}, {1, 1}, {2, 1}, {2, 0}, {0, 0}};
  const int n = 40;
  const SurfaceMesh s = revolved(profile, n);
  expect_closed_outward(s, 1, 2);
  const double k = 0.5 * n * std::sin(2.0 * kPi / n);  // polygon area / r^2
  EXPECT_NEAR(analyse(s).volume, k * (4.0 * 1.0 + 1.0 * 2.0), 1e-12);
  EXPECT_THROW(revolved({{1, 0}, {1, 1}, {0, 1}}, 8), OptionError);
}

TEST(Shapes, UnionOfOverlappingBoxes) {
  const SurfaceMesh u = boolean_union(box(Vec3(0, 0, 0), Vec3(2, 2, 2)), box(Vec3(1, 1, 1), Vec3(3, 3, 3)));
  expect_closed_outward(u, 1, 2);
  EXPECT_NEAR(analyse(u).volume, 8.0 + 8.0 - 1.0, 1e-12);
  const SurfaceMesh i = boolean_intersection(box(Vec3(0, 0, 0), Vec3(2, 2, 2)), box(Vec3(1, 1, 1), Vec3(3, 3, 3)));
  expect_closed_outward(i, 1, 2);
  EXPECT_NEAR(analyse(i).volume, 1.0, 1e-12);
  // Boxes sharing a face merge into one: after the flat-region clean-up exactly a box again.
  const SurfaceMesh touching = boolean_union(box(Vec3(0, 0, 0), Vec3(1, 1, 1)), box(Vec3(1, 0, 0), Vec3(2, 1, 1)));
  expect_closed_outward(touching, 1, 2);
  EXPECT_NEAR(analyse(touching).volume, 2.0, 1e-12);
  EXPECT_EQ(touching.vertices.size(), 8u);
  EXPECT_EQ(touching.triangles.size(), 12u);
}

TEST(Shapes, PlateWithHoleByDifferenceIsGenusOne) {
  const int n = 32;
  const SurfaceMesh plate = boolean_difference(box(Vec3(0, 0, 0), Vec3(4, 4, 1)),
                                               cylinder(Vec3(2, 2, -1), Vec3(0, 0, 3), 1.0, n));
  expect_closed_outward(plate, 1, 0);
  EXPECT_FALSE(self_intersects(plate));
  // Box corners and the two hole rings only; each annulus is V + 2 - 2 = n + 4 triangles, the
  // box sides 2 each, the hole 2 per facet.
  EXPECT_EQ(plate.vertices.size(), 8u + 2u * n);
  EXPECT_EQ(plate.triangles.size(), 2u * (n + 4) + 8u + 2u * n);
  EXPECT_NEAR(analyse(plate).volume, 16.0 - 0.5 * n * std::sin(2.0 * kPi / n), 1e-12);
}

TEST(Shapes, FlatRegionsAreRetriangulatedWithoutMovingVertices) {
  // Cylinder caps: the fan centres lie inside flat regions and go; each cap becomes n - 2
  // triangles on its ring; the side quads (not coplanar with each other) stay 2 triangles.
  const int n = 12;
  const SurfaceMesh c = cylinder(Vec3(0, 0, 0), Vec3(0, 0, 2), 1.0, n);
  const SurfaceMesh r = retriangulated_flat_regions(c);
  EXPECT_EQ(r.vertices.size(), 2u * n);
  EXPECT_EQ(r.triangles.size(), 2u * n + 2u * (n - 2));
  expect_closed_outward(r, 1, 2);
  EXPECT_NEAR(analyse(r).volume, analyse(c).volume, 1e-12);
  std::set<std::array<double, 3>> before, after;
  for (const auto& v : c.vertices) before.insert({v.x(), v.y(), v.z()});
  for (const auto& v : r.vertices) after.insert({v.x(), v.y(), v.z()});
  for (const auto& p : after) EXPECT_EQ(before.count(p), 1u);  // no vertex moved or was added
  // Idempotent, and a mesh with nothing to improve is unchanged in size.
  EXPECT_EQ(retriangulated_flat_regions(r).triangles.size(), r.triangles.size());
  EXPECT_EQ(retriangulated_flat_regions(box(Vec3(0, 0, 0), Vec3(1, 1, 1))).triangles.size(), 12u);
  // A face split into a fan of slivers at collinear edge points.
  SurfaceMesh strip;
  const int k = 10;
  for (int i = 0; i <= k; ++i) strip.vertices.emplace_back(static_cast<double>(i) / k, 0.0, 0.0);
  strip.vertices.emplace_back(0.0, 1.0, 0.0);
  strip.vertices.emplace_back(1.0, 1.0, 0.0);
  strip.vertices.emplace_back(0.5, 0.5, -1.0);  // apex below: a closed pyramid-like solid
  const int top_left = k + 1, top_right = k + 2, apex = k + 3;
  for (int i = 0; i < k; ++i) strip.triangles.push_back({i, i + 1, top_right});  // z = 0, facing +z
  strip.triangles.push_back({0, top_right, top_left});
  for (int i = 0; i < k; ++i) strip.triangles.push_back({i + 1, i, apex});
  strip.triangles.push_back({top_right, k, apex});
  strip.triangles.push_back({top_left, top_right, apex});
  strip.triangles.push_back({0, top_left, apex});
  ASSERT_TRUE(analyse(strip).closed_oriented);
  const SurfaceMesh cleaned = retriangulated_flat_regions(strip);
  expect_closed_outward(cleaned, 1, 2);
  EXPECT_NEAR(analyse(cleaned).volume, analyse(strip).volume, 1e-12);
  // The edge points lie on the straight border of just the top and the front face, so they go:
  // a square on top (2 triangles), the front triangle and the three single-triangle sides.
  EXPECT_EQ(cleaned.vertices.size(), 5u);
  EXPECT_EQ(cleaned.triangles.size(), 6u);
}

TEST(Shapes, BooleanRejectsOpenOrInvertedOperands) {
  SurfaceMesh open = box(Vec3(0, 0, 0), Vec3(1, 1, 1));
  open.triangles.pop_back();
  EXPECT_THROW(boolean_union(open, box(Vec3(0.5, 0, 0), Vec3(2, 1, 1))), InputError);
  EXPECT_THROW(boolean_union(inverted(box(Vec3(0, 0, 0), Vec3(1, 1, 1))), box(Vec3(0.5, 0, 0), Vec3(2, 1, 1))),
               InputError);
}

TEST(Shapes, BooleanSequenceStaysExact) {
  // (box u box) minus a box through both: an exact staircase.
  const SurfaceMesh s = boolean_sequence(
      box(Vec3(0, 0, 0), Vec3(2, 1, 1)),
      {{BooleanOp::unite, box(Vec3(1, 0, 0), Vec3(3, 1, 2))}, {BooleanOp::subtract, box(Vec3(0.5, 0.25, -1), Vec3(2.5, 0.75, 3))}});
  expect_closed_outward(s, 1, 0);  // a through-slot: genus 1
  // Union 2 + 4 - 1; the slot removes 0.5 x 0.5 x 1 over the low part and 1.5 x 0.5 x 2 over the high.
  EXPECT_NEAR(analyse(s).volume, 5.0 - (0.25 + 1.5), 1e-12);
}

// The same solid numbered another way: vertex ids reversed, triangles reversed and rotated.
SurfaceMesh renumbered(const SurfaceMesh& s) {
  const int nv = static_cast<int>(s.vertices.size());
  SurfaceMesh r;
  r.vertices.assign(s.vertices.rbegin(), s.vertices.rend());
  for (auto t = s.triangles.rbegin(); t != s.triangles.rend(); ++t)
    r.triangles.push_back({nv - 1 - (*t)[1], nv - 1 - (*t)[2], nv - 1 - (*t)[0]});
  return r;
}

// Corefinement numbers its output in the order its box filter reports intersecting pairs, which
// breaks ties by heap address: the result must be numbered by geometry alone, or the same input
// meshes differently depending on what the process allocated before. Renumbered operands and a
// different heap state must give bit-identical vertices and triangles.
TEST(Shapes, BooleanResultIsNumberedByGeometryOnly) {
  const SurfaceMesh a = box(Vec3(0, 0, 0), Vec3(2, 1, 1));
  const SurfaceMesh b = cylinder(Vec3(1, 0.5, -0.5), Vec3(0, 0, 2), 0.3, 12);
  const SurfaceMesh first = boolean_difference(a, b);
  expect_closed_outward(first, 1, 0);
  std::vector<std::unique_ptr<char[]>> junk;  // moves the next allocations elsewhere
  for (int i = 0; i < 50; ++i) junk.emplace_back(new char[37 * i + 1]);
  for (const SurfaceMesh& again :
       {boolean_difference(renumbered(a), b), boolean_difference(a, renumbered(b)),
        boolean_difference(renumbered(a), renumbered(b)), boolean_difference(a, b)}) {
    EXPECT_EQ(again.vertices, first.vertices);
    EXPECT_EQ(again.triangles, first.triangles);
  }
}

double crank_analytic_volume(const CrankshaftParams& p) {
  const double full_y = kPi * p.pin_radius * p.pin_radius * p.pin_half_length +
                        p.web_thickness * 2.0 * p.web_half_width * (p.web_half_width + p.pin_offset) +
                        0.5 * kPi * p.web_half_width * p.web_half_width * p.web_thickness +
                        kPi * p.collar_radius * p.collar_radius * p.collar_length +
                        kPi * p.main_journal_radius * p.main_journal_radius * p.main_journal_length;
  return 0.5 * full_y;  // y >= 0 half
}

TEST(Shapes, CrankshaftQuarter) {
  const CrankshaftParams p;
  const SurfaceMesh s = crankshaft_quarter(p);
  maybe_write_stl(s, "crankshaft_quarter");
  expect_closed_outward(s, 1, 2);
  EXPECT_FALSE(self_intersects(s));
  // Flat regions are already clean: a second pass changes nothing.
  EXPECT_EQ(retriangulated_flat_regions(s).triangles.size(), s.triangles.size());
  const double analytic = crank_analytic_volume(p);
  EXPECT_NEAR(analyse(s).volume, analytic, 0.01 * analytic);
  EXPECT_LT(analyse(s).volume, analytic);  // inscribed polygons

  // Bounds: x in [0, pin + web + collar + journal], y in [0, web], z from -web to pin + web.
  const Box3 b = bounding_box(s);
  EXPECT_EQ(b.lo.x(), 0.0);
  EXPECT_EQ(b.lo.y(), 0.0);
  EXPECT_EQ(b.lo.z(), -p.web_half_width);
  EXPECT_NEAR(b.hi.x(), p.pin_half_length + p.web_thickness + p.collar_length + p.main_journal_length, 1e-12);
  EXPECT_NEAR(b.hi.y(), p.web_half_width, 1e-12);
  EXPECT_NEAR(b.hi.z(), p.pin_offset + p.web_half_width, 1e-12);

  // Symmetry faces: every triangle facing -x (-y) lies exactly on x = 0 (y = 0), and their areas
  // are the exact sections: the half pin polygon, and the rectangles of the profile at y = 0.
  double area_x0 = 0.0, area_y0 = 0.0;
  for (const auto& t : s.triangles) {
    const Vec3& a = s.vertices[t[0]];
    const Vec3 n = 0.5 * (s.vertices[t[1]] - a).cross(s.vertices[t[2]] - a);
    const Vec3 u = n.normalized();
    for (int axis : {0, 1}) {
      const bool on_plane = s.vertices[t[0]][axis] == 0.0 && s.vertices[t[1]][axis] == 0.0 &&
                            s.vertices[t[2]][axis] == 0.0;
      if (!on_plane) continue;
      EXPECT_EQ(u[axis], -1.0) << "triangle on the symmetry plane " << "xy"[axis] << " = 0 not facing out of it";
      (axis == 0 ? area_x0 : area_y0) += n.norm();
    }
  }
  for (const auto& v : s.vertices) {
    EXPECT_GE(v.x(), 0.0);
    EXPECT_GE(v.y(), 0.0);
  }
  const int n = p.segments;
  EXPECT_NEAR(area_x0, 0.25 * n * p.pin_radius * p.pin_radius * std::sin(2.0 * kPi / n), 1e-9);
  const double section_y0 = p.pin_half_length * 2 * p.pin_radius +
                            p.web_thickness * (2 * p.web_half_width + p.pin_offset) +
                            p.collar_length * 2 * p.collar_radius + p.main_journal_length * 2 * p.main_journal_radius;
  EXPECT_NEAR(area_y0, section_y0, 1e-9);

  CrankshaftParams bad;
  bad.segments = 30;
  EXPECT_THROW(crankshaft_quarter(bad), OptionError);
  bad = {};
  bad.collar_radius = 18.0;  // below the journal
  EXPECT_THROW(crankshaft_quarter(bad), OptionError);
}

struct Expected {
  const char* name;
  int shells;
  int euler;  // sum over shells of 2 - 2 genus
  double volume;  // 0: only positive
};

TEST(Shapes, RegistryShapesHaveExpectedTopology) {
  const Expected cases[] = {
      {"box", 1, 2, 1.0},
      {"l_block", 1, 2, 3.0},
      {"cylinder", 1, 2, 0.5 * 32 * std::sin(2 * kPi / 32) * 2.0},
      {"stepped_shaft", 1, 2, 0.5 * 32 * std::sin(2 * kPi / 32) * (2.0 + 0.36 * 2.0)},
      {"plate_with_holes", 1, -2, 40.0 - 2 * 0.5 * 32 * std::sin(2 * kPi / 32)},
      {"t_slot_block", 1, 2, (24.0 - 1.5 * 1.0 - 3.5 * 1.2) * 6.0},
      {"sphere", 1, 2, 0.0},
      {"torus", 1, 0, 0.0},
      {"two_bodies", 2, 4, 2.0},
      {"cavity_box", 2, 4, 0.0},
      {"crankshaft_quarter", 1, 2, 0.0},
      {"rotated_box", 1, 2, 2.0},
  };
  ASSERT_EQ(shape_generators().size(), std::size(cases));
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const SurfaceMesh s = generate_shape(c.name, {});
    maybe_write_stl(s, c.name);
    const SurfaceFacts f = analyse(s);
    EXPECT_TRUE(f.closed_oriented);
    EXPECT_TRUE(f.degenerate_free);
    EXPECT_EQ(f.shells, c.shells);
    EXPECT_EQ(f.euler, c.euler);
    EXPECT_GT(f.volume, 0.0);
    if (c.volume > 0.0) EXPECT_NEAR(f.volume, c.volume, 1e-9 * c.volume);
  }
  // The cubic void: the volume is the outer cube minus the inner one.
  const double cavity = analyse(generate_shape("cavity_box", {{"cavity_box", 1}})).volume;
  EXPECT_NEAR(cavity, 64.0 - 8.0, 1e-9);
  // Three-section shaft and parameters override defaults.
  const SurfaceMesh three = generate_shape("stepped_shaft", {{"radius3", 0.3}, {"segments", 8}});
  EXPECT_EQ(analyse(three).euler, 2);
  EXPECT_EQ(three.vertices.size(), 6u * 8u + 2u);
  // rotated_box turns the x edge by angle_z about z, then about x.
  const SurfaceMesh rb = generate_shape("rotated_box", {{"angle_z_degrees", 90}, {"angle_x_degrees", 0}});
  EXPECT_NEAR(bounding_box(rb).size().y(), 2.0, 1e-12);
}

TEST(Shapes, RegistryRejectsUnknownNamesAndParameters) {
  try {
    generate_shape("cube", {});
    FAIL() << "no error for an unknown shape";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("valid: box, cavity_box, crankshaft_quarter"), std::string::npos) << e.what();
  }
  try {
    generate_shape("box", {{"size_w", 1.0}});
    FAIL() << "no error for an unknown parameter";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.option(), "box.size_w");
    EXPECT_NE(std::string(e.what()).find("valid: size_x, size_y, size_z"), std::string::npos) << e.what();
  }
  EXPECT_THROW(generate_shape("cylinder", {{"segments", 7.5}}), OptionError);
  EXPECT_THROW(generate_shape("box", {{"size_x", -1}}), OptionError);
  EXPECT_THROW(generate_shape("crankshaft_quarter", {{"segments", 70}}), OptionError);
  EXPECT_THROW(generate_shape("plate_with_holes", {{"hole_radius", 3}}), OptionError);
  for (const auto& g : shape_generators()) {
    EXPECT_FALSE(g.doc.empty()) << g.name;
    for (const auto& p : g.parameters) EXPECT_FALSE(p.doc.empty()) << g.name << "." << p.name;
  }
}

}  // namespace
}  // namespace hf::shapes
