// SurfaceDomain, DistanceField and TriangleIndex against brute force and CGAL's exact references.
#include <gtest/gtest.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include "geometry/distance_field.hpp"
#include "geometry/features.hpp"
#include "geometry/surface_domain.hpp"
#include "geometry/triangle_index.hpp"
#include "src/common/errors.hpp"
#include "support/feature_shapes.hpp"

namespace {

using namespace hf;
namespace fs = hf::test::feature_shapes;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using CMesh = CGAL::Surface_mesh<K::Point_3>;

K::Point_3 P(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

// Exact references: brute force over all triangles and CGAL's Side_of_triangle_mesh.
struct Reference {
  std::vector<K::Triangle_3> tris;
  std::vector<int> patch;
  CMesh mesh;
  std::unique_ptr<CGAL::Side_of_triangle_mesh<CMesh, K>> side;

  Reference(const SurfaceMesh& s, const FeatureGraph& g) : patch(g.patch_of_triangle) {
    std::vector<CMesh::Vertex_index> vi;
    for (const auto& v : s.vertices) vi.push_back(mesh.add_vertex(P(v)));
    for (const auto& t : s.triangles) {
      tris.emplace_back(P(s.vertices[t[0]]), P(s.vertices[t[1]]), P(s.vertices[t[2]]));
      mesh.add_face(vi[t[0]], vi[t[1]], vi[t[2]]);
    }
    side = std::make_unique<CGAL::Side_of_triangle_mesh<CMesh, K>>(mesh);
  }
  double distance(const Vec3& p, int only_patch = -1) const {
    double best = std::numeric_limits<double>::infinity();
    for (size_t t = 0; t < tris.size(); ++t)
      if (only_patch < 0 || patch[t] == only_patch) best = std::min(best, CGAL::squared_distance(P(p), tris[t]));
    return std::sqrt(best);
  }
  CGAL::Bounded_side side_of(const Vec3& p) const { return (*side)(P(p)); }
  double signed_distance(const Vec3& p) const {
    double d = distance(p);
    return side_of(p) == CGAL::ON_BOUNDED_SIDE ? -d : d;
  }
};

double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  Vec3 ab = b - a;
  double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

double curve_distance(const SurfaceMesh& s, const CharacteristicCurve& c, const Vec3& p) {
  double best = std::numeric_limits<double>::infinity();
  const size_t n = c.vertices.size();
  for (size_t i = 0; i + 1 < n + (c.closed ? 1 : 0); ++i)
    best = std::min(best, segment_distance(p, s.vertices[c.vertices[i]], s.vertices[c.vertices[(i + 1) % n]]));
  return best;
}

std::vector<Vec3> random_points(const SurfaceMesh& s, double margin, int count, unsigned seed) {
  Box3 b = bounding_box(s);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < count; ++i) {
    Vec3 t(u(rng), u(rng), u(rng));
    pts.push_back(b.lo - Vec3::Constant(margin) + t.cwiseProduct(b.size() + Vec3::Constant(2 * margin)));
  }
  return pts;
}

// SDF sign and accuracy on one shape; returns the largest in-band error seen.
double check_sdf(const SurfaceMesh& s, double voxel, double band, unsigned seed) {
  FeatureGraph g = find_features(s);
  auto dom = make_surface_domain(s, g, {voxel, band});
  Reference ref(s, g);
  EXPECT_NEAR(dom->distance_error_world(), 0.5 * std::sqrt(3.0) * voxel, 1e-15);
  EXPECT_EQ(dom->band_width_world(), band);
  double worst = 0.0;
  int in_band = 0, far = 0;
  for (const Vec3& p : random_points(s, 2 * band, 1000, seed)) {
    const double exact = ref.signed_distance(p);
    const double f = dom->signed_distance(p);
    if (std::abs(exact) > 2 * voxel) {
      EXPECT_EQ(f < 0, exact < 0) << "sign at " << p.transpose() << " exact " << exact << " sdf " << f;
      EXPECT_EQ(dom->inside(p), exact < 0) << p.transpose();
    }
    if (std::abs(exact) <= band) {
      ++in_band;
      worst = std::max(worst, std::abs(f - exact));
      EXPECT_LE(std::abs(f - exact), dom->distance_error_world() + 1e-5) << p.transpose();
    } else {
      ++far;
      EXPECT_GE(std::abs(f), band - dom->distance_error_world() - 1e-5) << p.transpose();
    }
  }
  EXPECT_GT(in_band, 100);
  EXPECT_GT(far, 50);
  return worst;
}

TEST(DistanceFieldTest, SphereSignAndAccuracy) {
  double worst = check_sdf(fs::sphere({0.1, -0.2, 0.3}, 1.0, 3), 0.04, 0.2, 1);
  RecordProperty("max_error", std::to_string(worst));
}

TEST(DistanceFieldTest, LBlockSignAndAccuracy) { check_sdf(fs::extrusion(fs::l_polygon(), 0.0, 1.0), 0.05, 0.25, 2); }

TEST(DistanceFieldTest, TorusHoleIsOutside) {
  SurfaceMesh s = fs::torus(1.0, 0.35, 48, 24);
  check_sdf(s, 0.03, 0.15, 3);
  FeatureGraph g = find_features(s);
  auto dom = make_surface_domain(s, g, {0.03, 0.15});
  EXPECT_GT(dom->signed_distance({0, 0, 0}), 0.15 - dom->distance_error_world());  // centre of the hole
  EXPECT_LT(dom->signed_distance({1, 0, 0}), -0.15 + dom->distance_error_world());  // in the tube... r 0.35
  EXPECT_FALSE(dom->inside({0, 0, 0}));
  EXPECT_TRUE(dom->inside({1, 0, 0}));
}

TEST(DistanceFieldTest, SignBeyondTheBand) {
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {10, 10, 10}, 1);
  DistanceField f(s, {0.1, 0.3});
  EXPECT_LT(f.signed_distance({5, 5, 5}), -(0.3 - f.error_world()));
  EXPECT_LT(f.signed_distance({1, 2, 8}), -(0.3 - f.error_world()));
  EXPECT_GT(f.signed_distance({20, 5, 5}), 0.3 - f.error_world());
  EXPECT_GT(f.signed_distance({-3, -3, -3}), 0.3 - f.error_world());
  EXPECT_NEAR(f.signed_distance({5, 5, 0.1}), -0.1, 1e-5);  // on the voxel lattice: exact
  EXPECT_NEAR(f.signed_distance({5.05, 5.05, 10.15}), 0.15, f.error_world());
  EXPECT_GT(f.active_voxel_count(), 0u);
}

TEST(DistanceFieldTest, CavityIsOutside) {
  // A box with a box-shaped cavity (an inverted inner shell): the cavity is not part of the solid.
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {10, 10, 10}, 1);
  SurfaceMesh inner = fs::grid_box({3, 3, 3}, {7, 7, 7}, 2);
  const int offset = static_cast<int>(s.vertices.size());
  for (const auto& v : inner.vertices) s.vertices.push_back(v);
  for (const auto& t : inner.triangles) s.triangles.push_back({t[0] + offset, t[2] + offset, t[1] + offset});
  FeatureGraph g = find_features(s);
  EXPECT_EQ(g.patch_count, 12);
  auto dom = make_surface_domain(s, g, {0.2, 0.6});
  const double err = dom->distance_error_world();
  EXPECT_GT(dom->signed_distance({5, 5, 5}), 0.6 - err);    // middle of the cavity
  EXPECT_NEAR(dom->signed_distance({5, 5, 3.4}), 0.4, err);  // in the cavity, 0.4 above its floor
  EXPECT_LT(dom->signed_distance({1.5, 5, 5}), -(0.6 - err));  // in the wall
  EXPECT_FALSE(dom->inside({5, 5, 5}));
  EXPECT_TRUE(dom->inside({1.5, 5, 5}));
  check_sdf(s, 0.2, 0.6, 4);
}

TEST(DistanceFieldTest, BodyInsideACavity) {
  // A ball floating in the cavity of a hollow box: depth 0 box, depth 1 cavity, depth 2 ball.
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {10, 10, 10}, 1);
  auto append = [&](const SurfaceMesh& m, bool flip) {
    const int offset = static_cast<int>(s.vertices.size());
    for (const auto& v : m.vertices) s.vertices.push_back(v);
    for (const auto& t : m.triangles)
      s.triangles.push_back(flip ? Triangle{t[0] + offset, t[2] + offset, t[1] + offset}
                                 : Triangle{t[0] + offset, t[1] + offset, t[2] + offset});
  };
  append(fs::grid_box({2, 2, 2}, {8, 8, 8}, 1), true);
  append(fs::sphere({5, 5, 5}, 1.5, 2), false);
  DistanceField f(s, {0.2, 0.6});
  EXPECT_LT(f.signed_distance({5, 5, 5}), -(0.6 - f.error_world()));  // centre of the ball: solid
  EXPECT_GT(f.signed_distance({5, 5, 7.5}), 0.6 - f.error_world());   // cavity between ball and wall
  EXPECT_LT(f.signed_distance({1, 5, 5}), -(0.6 - f.error_world()));  // outer wall
  EXPECT_GT(f.signed_distance({-1, 5, 5}), 0.6 - f.error_world());    // outside
  check_sdf(s, 0.2, 0.6, 5);
}

TEST(DistanceFieldTest, BadOptionsThrow) {
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {1, 1, 1}, 1);
  EXPECT_THROW(DistanceField(s, {0.0, 1.0}), OptionError);
  EXPECT_THROW(DistanceField(s, {0.1, -1.0}), OptionError);
  EXPECT_THROW(DistanceField(SurfaceMesh{}, {0.1, 1.0}), InputError);
}

// Closest points of every kind against brute force on ~1000 random points.
void check_closest(const SurfaceMesh& s, unsigned seed) {
  FeatureGraph g = find_features(s);
  ASSERT_GT(g.curves.size(), 0u);
  auto dom = make_surface_domain(s, g, {0.05, 0.2});
  Reference ref(s, g);
  ASSERT_EQ(dom->patch_count(), g.patch_count);
  ASSERT_EQ(dom->curve_count(), static_cast<int>(g.curves.size()));
  const double tol = 1e-9;
  std::mt19937 rng(seed);
  int n = 0;
  for (const Vec3& p : random_points(s, 0.5, 1000, seed)) {
    const double d = ref.distance(p);
    const Vec3 c = dom->closest_on_surface(p);
    EXPECT_NEAR((c - p).norm(), d, tol);
    EXPECT_NEAR(ref.distance(c), 0.0, tol);

    const int patch = static_cast<int>(rng() % g.patch_count);
    const Vec3 cp = dom->closest_on_patch(p, patch);
    EXPECT_NEAR((cp - p).norm(), ref.distance(p, patch), tol);
    EXPECT_NEAR(ref.distance(cp, patch), 0.0, tol);

    const int curve = static_cast<int>(rng() % g.curves.size());
    const Vec3 cc = dom->closest_on_curve(p, curve);
    EXPECT_NEAR((cc - p).norm(), curve_distance(s, g.curves[curve], p), tol);
    EXPECT_NEAR(curve_distance(s, g.curves[curve], cc), 0.0, tol);

    const int best = dom->closest_patch(p);
    EXPECT_NEAR(ref.distance(p, best), d, tol);
    for (int q = 0; q < best; ++q) EXPECT_GT(ref.distance(p, q), d + 1e-10 * bounding_box(s).diagonal() * 0.5);
    ++n;
  }
  EXPECT_EQ(n, 1000);
}

TEST(SurfaceDomainTest, ClosestPointsMatchBruteForceChamferedBox) {
  check_closest(fs::extrusion(fs::chamfered_square(0.25), 0.0, 1.0), 11);
}

TEST(SurfaceDomainTest, ClosestPointsMatchBruteForceCylinder) {
  // 64-segment rims use the segment tree; the chamfered box's short curves use brute force.
  check_closest(fs::cylinder(1.0, 1.5, 64), 12);
}

TEST(SurfaceDomainTest, ClosestPatchTieTakesLowestId) {
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {1, 1, 1}, 1);
  FeatureGraph g = find_features(s);
  auto dom = make_surface_domain(s, g, {0.1, 0.3});
  auto patch_of_face = [&](int axis, double value) {
    for (size_t t = 0; t < s.triangles.size(); ++t) {
      bool all = true;
      for (int v : s.triangles[t]) all = all && s.vertices[v][axis] == value;
      if (all) return g.patch_of_triangle[t];
    }
    return -1;
  };
  const int px = patch_of_face(0, 1.0), py = patch_of_face(1, 1.0), pz = patch_of_face(2, 1.0);
  EXPECT_EQ(dom->closest_patch({1.5, 1.5, 0.5}), std::min(px, py));
  EXPECT_EQ(dom->closest_patch({1.5, 1.5, 1.5}), std::min({px, py, pz}));
  EXPECT_EQ(dom->closest_patch({0.9, 0.9, 0.5}), std::min(px, py));  // inside, on the bisector
  EXPECT_EQ(dom->closest_patch({1.5, 0.5, 0.5}), px);
  EXPECT_EQ(dom->closest_patch({0.5, 1.2, 0.5}), py);
}

TEST(SurfaceDomainTest, JunctionsAndCounts) {
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {1, 1, 1}, 2);
  FeatureGraph g = find_features(s);
  auto dom = make_surface_domain(s, g, {0.1, 0.3});
  ASSERT_EQ(dom->junction_count(), 8);
  for (int j = 0; j < 8; ++j) EXPECT_EQ(dom->junction_position(j), s.vertices[g.junctions[j].vertex]);
  EXPECT_EQ(dom->bounds().lo, Vec3(0, 0, 0));
  EXPECT_EQ(dom->bounds().hi, Vec3(1, 1, 1));
  EXPECT_THROW(dom->junction_position(8), InvariantError);
  EXPECT_THROW(dom->closest_on_curve({0, 0, 0}, -1), InvariantError);
  EXPECT_THROW(dom->closest_on_patch({0, 0, 0}, 6), InvariantError);
}

TEST(SurfaceDomainTest, BadOptionsThrowOptionError) {
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {1, 1, 1}, 1);
  FeatureGraph g = find_features(s);
  EXPECT_THROW(make_surface_domain(s, g, {-0.1, 0.3}), OptionError);
  EXPECT_THROW(make_surface_domain(s, g, {0.1, 0.0}), OptionError);
}

TEST(SurfaceDomainTest, MismatchedFeatureGraphThrows) {
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {1, 1, 1}, 2);
  FeatureGraph g = find_features(fs::grid_box({0, 0, 0}, {1, 1, 1}, 1));
  EXPECT_THROW(make_surface_domain(s, g, {0.1, 0.3}), InvariantError);
}

TEST(SurfaceDomainTest, InsideMatchesSideOfTriangleMesh) {
  // Lattice points line up with edges and vertices, so vertical rays hit them: the degenerate cases.
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {1, 1, 1}, 4);
  FeatureGraph g = find_features(s);
  auto dom = make_surface_domain(s, g, {0.1, 0.3});
  Reference ref(s, g);
  int checked = 0;
  for (int i = -1; i <= 5; ++i)
    for (int j = -1; j <= 5; ++j)
      for (int k = -1; k <= 5; ++k) {
        Vec3 p(0.25 * i + 0.125 * (k % 2), 0.25 * j, 0.25 * k + 0.1);
        CGAL::Bounded_side side = ref.side_of(p);
        if (side == CGAL::ON_BOUNDARY) continue;
        EXPECT_EQ(dom->inside(p), side == CGAL::ON_BOUNDED_SIDE) << p.transpose();
        ++checked;
      }
  EXPECT_GT(checked, 250);
  SurfaceMesh l = fs::extrusion(fs::l_polygon(), 0.0, 1.0);
  FeatureGraph gl = find_features(l);
  auto dl = make_surface_domain(l, gl, {0.1, 0.3});
  Reference rl(l, gl);
  for (const Vec3& p : random_points(l, 0.3, 1000, 5))
    EXPECT_EQ(dl->inside(p), rl.side_of(p) == CGAL::ON_BOUNDED_SIDE) << p.transpose();
  EXPECT_FALSE(dl->inside({1.5, 1.5, 0.5}));  // the notch of the L
  EXPECT_TRUE(dl->inside({0.5, 1.5, 0.5}));
}

TEST(SurfaceDomainTest, BoxIntersectionIsExact) {
  SurfaceMesh s = fs::grid_box({0, 0, 0}, {1, 1, 1}, 1);
  FeatureGraph g = find_features(s);
  auto dom = make_surface_domain(s, g, {0.1, 0.3});
  EXPECT_FALSE(dom->box_intersects_surface({0.25, 0.25, 0.25}, {0.75, 0.75, 0.75}));  // strictly inside
  EXPECT_TRUE(dom->box_intersects_surface({0.25, 0.25, 0.25}, {0.75, 0.75, 1.0}));    // touches the top face
  EXPECT_FALSE(dom->box_intersects_surface({0.25, 0.25, 0.25}, {0.75, 0.75, std::nextafter(1.0, 0.0)}));
  EXPECT_TRUE(dom->box_intersects_surface({1.0, 1.0, 1.0}, {2, 2, 2}));  // touches a corner
  EXPECT_FALSE(dom->box_intersects_surface({std::nextafter(1.0, 2.0), 0, 0}, {2, 2, 2}));
  EXPECT_TRUE(dom->box_intersects_surface({-1, -1, -1}, {2, 2, 2}));  // the solid box holds the surface
  EXPECT_TRUE(dom->box_intersects_surface({0.5, 0.5, 0.5}, {1.5, 0.6, 0.6}));  // straddles

  // Random boxes against brute force on an L-block.
  SurfaceMesh l = fs::extrusion(fs::l_polygon(), 0.0, 1.0);
  FeatureGraph gl = find_features(l);
  auto dl = make_surface_domain(l, gl, {0.1, 0.3});
  Reference rl(l, gl);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> size(0.0, 0.3);
  int hits = 0;
  for (const Vec3& lo : random_points(l, 0.3, 1000, 9)) {
    Vec3 hi = lo + Vec3(size(rng), size(rng), size(rng));
    K::Iso_cuboid_3 box(P(lo), P(hi));
    bool expect = false;
    for (const auto& t : rl.tris) expect = expect || CGAL::do_intersect(box, t);
    EXPECT_EQ(dl->box_intersects_surface(lo, hi), expect);
    hits += expect;
  }
  EXPECT_GT(hits, 100);
}

TEST(SurfaceDomainTest, ThreadedQueriesMatchSerial) {
  SurfaceMesh s = fs::torus(1.0, 0.4, 40, 20);
  FeatureOptions fo;
  fo.angle_degrees = 5.0;  // 9 degree facets: every edge of the torus becomes a curve
  FeatureGraph g = find_features(s, fo);
  ASSERT_GT(g.curves.size(), 10u);
  auto dom = make_surface_domain(s, g, {0.05, 0.2});
  std::vector<Vec3> pts = random_points(s, 0.3, 2000, 21);
  auto run = [&](size_t begin, size_t end, std::vector<double>& out) {
    for (size_t i = begin; i < end; ++i) {
      const Vec3& p = pts[i];
      out[i] = dom->signed_distance(p) + dom->closest_on_surface(p).sum() +
               dom->closest_on_patch(p, static_cast<int>(i) % dom->patch_count()).sum() +
               dom->closest_on_curve(p, static_cast<int>(i) % dom->curve_count()).sum() +
               dom->closest_patch(p) + (dom->inside(p) ? 1000.0 : 0.0);
    }
  };
  std::vector<double> serial(pts.size()), parallel(pts.size());
  run(0, pts.size(), serial);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back(run, pts.size() * t / 4, pts.size() * (t + 1) / 4, std::ref(parallel));
  for (auto& t : threads) t.join();
  EXPECT_EQ(serial, parallel);
}

TEST(TriangleIndexTest, MatchesBruteForce) {
  SurfaceMesh s = fs::sphere({0, 0, 0}, 1.0, 2);
  TriangleIndex index(s);
  FeatureGraph g = find_features(s);
  Reference ref(s, g);
  for (const Vec3& p : random_points(s, 0.5, 1000, 31)) {
    const double d = ref.distance(p);
    EXPECT_NEAR(index.distance(p), d, 1e-9);
    EXPECT_NEAR((index.closest_point(p) - p).norm(), d, 1e-9);
    const int t = index.closest_triangle(p);
    ASSERT_GE(t, 0);
    ASSERT_LT(t, static_cast<int>(s.triangles.size()));
    EXPECT_NEAR(std::sqrt(CGAL::squared_distance(P(p), ref.tris[t])), d, 1e-9);
  }
  EXPECT_THROW(TriangleIndex(SurfaceMesh{}), InputError);
}

}  // namespace
