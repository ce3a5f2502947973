// The noise-curve filter of find_features: triangulation noise goes, real creases stay.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "geometry/features.hpp"
#include "geometry/shapes.hpp"
#include "support/feature_shapes.hpp"

namespace {

using namespace hf;
namespace fs = hf::test::feature_shapes;

FeatureOptions keep_all() {
  FeatureOptions o;
  o.drop_noise_curves = false;
  return o;
}

// Deterministic value in [-1, 1] from an integer (splitmix64), so the noisy shapes are the same on
// every platform (std distributions are not).
double hash_unit(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  x ^= x >> 31;
  return 2.0 * static_cast<double>(x >> 11) / static_cast<double>(1ull << 53) - 1.0;
}

// An icosphere whose vertices move radially by up to `amplitude` (relative to the radius): a smooth
// body faceted badly, as scanned and decimated organic models are.
SurfaceMesh noisy_sphere(int subdivisions, double amplitude) {
  SurfaceMesh s = fs::sphere({0, 0, 0}, 1.0, subdivisions);
  for (size_t v = 0; v < s.vertices.size(); ++v) s.vertices[v] *= 1.0 + amplitude * hash_unit(v);
  return s;
}

// Convex hull of points whose faces are known: for each outward normal, the points farthest along it
// form one convex face, fanned into triangles counter-clockwise seen from outside.
SurfaceMesh convex_polyhedron(const std::vector<Vec3>& points, const std::vector<Vec3>& normals) {
  SurfaceMesh s;
  s.vertices = points;
  for (const Vec3& n0 : normals) {
    const Vec3 n = n0.normalized();
    double best = -1e300;
    for (const Vec3& p : points) best = std::max(best, n.dot(p));
    std::vector<int> face;
    for (int i = 0; i < static_cast<int>(points.size()); ++i)
      if (n.dot(points[i]) > best - 1e-12) face.push_back(i);
    Vec3 centre = Vec3::Zero();
    for (int i : face) centre += points[i];
    centre /= static_cast<double>(face.size());
    const Vec3 u = (points[face[0]] - centre).normalized(), w = n.cross(u);
    std::sort(face.begin(), face.end(), [&](int a, int b) {
      return std::atan2((points[a] - centre).dot(w), (points[a] - centre).dot(u)) <
             std::atan2((points[b] - centre).dot(w), (points[b] - centre).dot(u));
    });
    for (size_t k = 1; k + 1 < face.size(); ++k) s.triangles.push_back({face[0], face[k], face[k + 1]});
  }
  return s;
}

// The cube [-1, 1]^3 with every edge chamfered at 45 degrees by c (measured along the faces): 6 square
// faces, 12 chamfer strips and 8 corner triangles, as a CAD chamfer of all edges makes them.
// Square-strip edges have a 45 degree dihedral; strip-triangle edges acos(2 / sqrt(6)) = 35.26 degrees,
// just over the default threshold and only c * sqrt(2) long: the hardest real crease for the filter.
SurfaceMesh chamfered_cube(double c) {
  const double a = 1.0 - c;
  std::vector<Vec3> points;
  for (int axis = 0; axis < 3; ++axis)
    for (int s0 : {-1, 1})
      for (int s1 : {-1, 1})
        for (int s2 : {-1, 1}) {
          Vec3 p;
          p[axis] = s0;
          p[(axis + 1) % 3] = s1 * a;
          p[(axis + 2) % 3] = s2 * a;
          points.push_back(p);
        }
  std::vector<Vec3> normals;  // 6 faces, 12 strips (+-1, +-1, 0) and permutations, 8 corners
  for (int axis = 0; axis < 3; ++axis)
    for (int s0 : {-1, 1}) {
      Vec3 n = Vec3::Zero();
      n[axis] = s0;
      normals.push_back(n);
      for (int s1 : {-1, 1}) {
        Vec3 m = n;
        m[(axis + 1) % 3] = s1;
        normals.push_back(m);
      }
    }
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      for (int sz : {-1, 1}) normals.emplace_back(sx, sy, sz);
  return convex_polyhedron(points, normals);
}

double curve_length(const SurfaceMesh& s, const CharacteristicCurve& c) {
  double l = 0.0;
  const size_t m = c.vertices.size();
  for (size_t i = 0; i + 1 < m + (c.closed ? 1 : 0); ++i)
    l += (s.vertices[c.vertices[i]] - s.vertices[c.vertices[(i + 1) % m]]).norm();
  return l;
}

TEST(NoiseCurves, NoisySphereHasCurvesWithoutFilterNoneWithIt) {
  // 5120 triangles, radii within +-2.5 %: the 35 degree rule finds ~640 curves meeting at ~140 junctions.
  SurfaceMesh s = noisy_sphere(4, 0.025);
  FeatureReport raw_rep;
  FeatureGraph raw = find_features(s, keep_all(), &raw_rep);
  ASSERT_GT(raw.curves.size(), 100u) << "the sphere must be noisy enough for the 35 degree rule";
  ASSERT_GT(raw.junctions.size(), 10u) << "and its noise curves must form networks";
  EXPECT_EQ(raw_rep.noise_curves_dropped, 0);

  FeatureReport rep;
  FeatureGraph g = find_features(s, {}, &rep);
  EXPECT_EQ(g.curves.size(), 0u);
  EXPECT_EQ(g.junctions.size(), 0u);
  EXPECT_EQ(g.patch_count, 1);
  EXPECT_GE(rep.noise_curves_dropped, 1);
}

TEST(NoiseCurves, ReportCountsDroppedCurvesAndLengths) {
  // One round suffices when every raw curve is noise and no junction joins them: then the dropped
  // curves are exactly the raw ones.
  SurfaceMesh s = noisy_sphere(4, 0.013);  // ~30 short curves, no junction
  FeatureGraph raw = find_features(s, keep_all());
  ASSERT_GT(raw.curves.size(), 10u);
  ASSERT_EQ(raw.junctions.size(), 0u);
  FeatureReport rep;
  FeatureGraph g = find_features(s, {}, &rep);
  ASSERT_EQ(g.curves.size(), 0u);
  double longest = 0.0, total = 0.0;
  for (const auto& c : raw.curves) {
    longest = std::max(longest, curve_length(s, c));
    total += curve_length(s, c);
  }
  EXPECT_EQ(rep.noise_curves_dropped, static_cast<int>(raw.curves.size()));
  EXPECT_NEAR(rep.noise_longest_world, longest, 1e-12);
  EXPECT_NEAR(rep.noise_total_length_world, total, 1e-12);
  EXPECT_GT(rep.median_edge_length_world, 0.0);
}

TEST(NoiseCurves, DroppedLengthIsTheSharpLengthRemoved) {
  // Over all rounds every removed sharp edge belongs to exactly one dropped curve, so the dropped
  // length is the raw curves' length minus the kept curves' length (here with networks and rounds).
  SurfaceMesh s = noisy_sphere(4, 0.02);
  auto total_length = [&](const FeatureGraph& g) {
    double l = 0.0;
    for (const auto& c : g.curves) l += curve_length(s, c);
    return l;
  };
  FeatureGraph raw = find_features(s, keep_all());
  ASSERT_GT(raw.junctions.size(), 10u);
  FeatureReport rep;
  FeatureGraph g = find_features(s, {}, &rep);
  EXPECT_NEAR(rep.noise_total_length_world, total_length(raw) - total_length(g), 1e-9);
  EXPECT_GE(rep.noise_curves_dropped, static_cast<int>(raw.curves.size()) - static_cast<int>(g.curves.size()));
  EXPECT_GT(rep.noise_longest_world, 0.0);
  EXPECT_LE(rep.noise_longest_world, rep.noise_total_length_world);
  EXPECT_GE(rep.noise_longest_world * rep.noise_curves_dropped, rep.noise_total_length_world - 1e-12);
}

TEST(NoiseCurves, FilterOffKeepsTheOldCurves) {
  // With the filter off, the graph is what the 35 degree rule alone gives: the sharp edges are exactly
  // those over the angle, chained as before.
  SurfaceMesh s = noisy_sphere(4, 0.025);
  FeatureReport rep;
  FeatureGraph g = find_features(s, keep_all(), &rep);
  // The find_features of 7249808 (before the filter existed) gives these on this sphere.
  EXPECT_EQ(g.curves.size(), 636u);
  EXPECT_EQ(g.junctions.size(), 139u);
  EXPECT_EQ(g.patch_count, 18);
  int sharp_edges = 0;
  for (const auto& c : g.curves) sharp_edges += static_cast<int>(c.vertices.size()) - (c.closed ? 0 : 1);
  EXPECT_EQ(sharp_edges, rep.sharp_by_angle);
  EXPECT_EQ(rep.noise_curves_dropped, 0);
  EXPECT_EQ(rep.noise_total_length_world, 0.0);
  // And the filter does drop some of them, so the two paths differ on this input.
  EXPECT_LT(find_features(s).curves.size(), g.curves.size());
}

TEST(NoiseCurves, ChamferedCubeKeepsEveryCurve) {
  SurfaceMesh s = chamfered_cube(0.02);
  ASSERT_EQ(s.triangles.size(), 6u * 2 + 12 * 2 + 8);
  FeatureGraph raw = find_features(s, keep_all());
  // 24 chamfer boundaries (45 degrees) and 24 strip-corner edges (35.26 degrees), 24 junctions.
  ASSERT_EQ(raw.curves.size(), 48u);
  FeatureReport rep;
  FeatureGraph g = find_features(s, {}, &rep);
  EXPECT_EQ(g.curves.size(), 48u);
  EXPECT_EQ(g.junctions.size(), 24u);
  EXPECT_EQ(g.patch_count, 26);
  EXPECT_EQ(rep.noise_curves_dropped, 0);
}

TEST(NoiseCurves, FinelyTessellatedChamferedCubeKeepsEveryCurve) {
  // The same chamfered cube with its faces split finely (as an STL export of a CAD part may be): the
  // chamfer strips' curves are then many short edges.
  SurfaceMesh coarse = chamfered_cube(0.02);
  SurfaceMesh s = coarse;
  for (int level = 0; level < 3; ++level) {
    SurfaceMesh next;
    next.vertices = s.vertices;
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      next.vertices.push_back(0.5 * (s.vertices[a] + s.vertices[b]));
      int id = static_cast<int>(next.vertices.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    for (const auto& t : s.triangles) {
      int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      next.triangles.push_back({t[0], ab, ca});
      next.triangles.push_back({t[1], bc, ab});
      next.triangles.push_back({t[2], ca, bc});
      next.triangles.push_back({ab, bc, ca});
    }
    s = std::move(next);
  }
  EXPECT_EQ(find_features(s, keep_all()).curves.size(), 48u);
  EXPECT_EQ(find_features(s).curves.size(), 48u);
}

TEST(NoiseCurves, RealFeaturesSurvive) {
  auto expect_same = [](const SurfaceMesh& s, size_t curves, const char* what) {
    FeatureReport rep;
    EXPECT_EQ(find_features(s, keep_all()).curves.size(), curves) << what;
    EXPECT_EQ(find_features(s, {}, &rep).curves.size(), curves) << what;
    EXPECT_EQ(rep.noise_curves_dropped, 0) << what;
  };
  expect_same(fs::grid_box({0, 0, 0}, {1, 1, 1}, 1), 12, "cube");
  expect_same(fs::grid_box({0, 0, 0}, {1, 1, 1}, 8), 12, "subdivided cube");
  expect_same(fs::grid_box({0, 0, 0}, {1, 0.01, 1}, 4), 12, "thin plate (short 90 degree edges)");
  expect_same(fs::cylinder(1.0, 2.0, 64), 2, "cylinder");
  expect_same(fs::extrusion(fs::chamfered_square(0.02), 0.0, 1.0), 15, "box with one narrow chamfer");
  expect_same(fs::extrusion(fs::l_polygon(), 0.0, 1.0), 18, "L block");
  // A 30 degree knife edge: a wedge prism whose apex edge has a 150 degree dihedral.
  const double t = std::tan(15.0 * M_PI / 180.0);
  expect_same(fs::extrusion({{0, -t}, {1, 0}, {0, t}}, 0.0, 0.3), 9, "knife edge");
  // A plate with a 72-segment hole: 12 box edges and 2 closed rims.
  std::vector<hf::shapes::Point2> hole;
  for (int i = 0; i < 72; ++i)
    hole.push_back({4 + 0.3 * std::cos(2 * M_PI * i / 72), 3 + 0.3 * std::sin(2 * M_PI * i / 72)});
  expect_same(hf::shapes::extrusion({{0, 0}, {8, 0}, {8, 6}, {0, 6}}, {hole}, 0.0, 2.0), 14, "plate with a hole");
}

TEST(NoiseCurves, ShapeGeneratorsKeepTheirCurves) {
  // Every generator the scenarios use, at its defaults: the filter changes no curve count (the
  // scenario files' own parameters are checked in tests/pipeline).
  for (const auto& gen : hf::shapes::shape_generators()) {
    SurfaceMesh s = hf::shapes::generate_shape(gen.name);
    FeatureReport rep;
    const size_t raw = find_features(s, keep_all()).curves.size();
    EXPECT_EQ(find_features(s, {}, &rep).curves.size(), raw) << gen.name;
    EXPECT_EQ(rep.noise_curves_dropped, 0) << gen.name;
  }
}

TEST(NoiseCurves, Deterministic) {
  SurfaceMesh s = noisy_sphere(3, 0.05);  // coarse and very noisy: some curves may survive
  FeatureGraph a = find_features(s), b = find_features(s);
  ASSERT_EQ(a.curves.size(), b.curves.size());
  for (size_t i = 0; i < a.curves.size(); ++i) EXPECT_EQ(a.curves[i].vertices, b.curves[i].vertices);
  EXPECT_EQ(a.patch_of_triangle, b.patch_of_triangle);
}

}  // namespace
