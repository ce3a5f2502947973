// Procedural shapes: closed, consistently oriented, outward, with the analytic volume and topology.
#include "geometry/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numeric>
#include <set>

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

}  // namespace
}  // namespace hf::shapes
