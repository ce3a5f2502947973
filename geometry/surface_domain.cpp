#include "geometry/surface_domain.hpp"

#include <CGAL/Polygon_mesh_processing/internal/Side_of_triangle_mesh/Point_inside_vertical_ray_cast.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "geometry/distance_field.hpp"
#include "geometry/internal/cgal_trees.hpp"
#include "src/common/errors.hpp"

namespace hf {
namespace {

using internal::K;
using internal::Point3;
using internal::to_cgal;
using internal::to_vec;

// Curves with at most this many segments are searched by brute force (cheaper than a tree walk).
constexpr size_t kBruteForceSegments = 16;

Vec3 closest_on_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 == 0.0) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

struct CurveQuery {
  std::vector<Vec3> points;  // polyline; closed curves repeat the first point at the end
  std::unique_ptr<internal::SegmentTree> tree;  // only for long curves
};

void check_features(const SurfaceMesh& s, const FeatureGraph& g) {
  const int nv = static_cast<int>(s.vertices.size());
  if (g.patch_of_triangle.size() != s.triangles.size())
    throw InvariantError("feature graph has " + std::to_string(g.patch_of_triangle.size()) +
                         " triangle patches for a surface of " + std::to_string(s.triangles.size()) + " triangles");
  std::vector<int> size(std::max(g.patch_count, 0), 0);
  for (int p : g.patch_of_triangle) {
    if (p < 0 || p >= g.patch_count)
      throw InvariantError("patch id " + std::to_string(p) + " outside [0, " + std::to_string(g.patch_count) + ")");
    ++size[p];
  }
  for (int p = 0; p < g.patch_count; ++p)
    if (size[p] == 0) throw InvariantError("patch " + std::to_string(p) + " has no triangles");
  for (size_t c = 0; c < g.curves.size(); ++c) {
    const auto& cv = g.curves[c];
    if (cv.vertices.size() < (cv.closed ? 3u : 2u))
      throw InvariantError("curve " + std::to_string(c) + " has too few vertices");
    for (int v : cv.vertices)
      if (v < 0 || v >= nv) throw InvariantError("curve " + std::to_string(c) + " refers to a vertex out of range");
  }
  for (size_t j = 0; j < g.junctions.size(); ++j)
    if (g.junctions[j].vertex < 0 || g.junctions[j].vertex >= nv)
      throw InvariantError("junction " + std::to_string(j) + " refers to a vertex out of range");
}

class SurfaceDomain final : public Domain {
 public:
  SurfaceDomain(const SurfaceMesh& s, const FeatureGraph& g, const DomainOptions& o)
      : sdf_(s, DistanceFieldOptions{o.voxel_size_world, o.band_width_world}),
        triangles_(s.triangles),
        patch_of_triangle_(g.patch_of_triangle),
        patch_count_(g.patch_count),
        bounds_(bounding_box(s)) {
    for (const Junction& j : g.junctions) junctions_.push_back(s.vertices[j.vertex]);
    tie_tolerance_ = 1e-10 * bounds_.diagonal();

    const int nv = static_cast<int>(s.vertices.size());
    vert_start_.assign(nv + 1, 0);
    for (const Triangle& t : s.triangles)
      for (int v : t) ++vert_start_[v + 1];
    for (int v = 0; v < nv; ++v) vert_start_[v + 1] += vert_start_[v];
    vert_tris_.resize(vert_start_[nv]);
    std::vector<int> fill(vert_start_.begin(), vert_start_.end() - 1);
    for (int t = 0; t < static_cast<int>(s.triangles.size()); ++t)
      for (int v : s.triangles[t]) vert_tris_[fill[v]++] = t;

    all_ = std::make_unique<internal::TriangleTree>(s, std::vector<int>{});
    std::vector<std::vector<int>> members(patch_count_);
    for (int t = 0; t < static_cast<int>(s.triangles.size()); ++t) members[patch_of_triangle_[t]].push_back(t);
    if (patch_count_ == 1) {
      // The one patch is the whole surface: share the tree.
      patches_.emplace_back();
    } else {
      for (auto& m : members) patches_.push_back(std::make_unique<internal::TriangleTree>(s, m));
    }

    for (const auto& c : g.curves) {
      CurveQuery q;
      for (int v : c.vertices) q.points.push_back(s.vertices[v]);
      if (c.closed) q.points.push_back(s.vertices[c.vertices.front()]);
      if (q.points.size() - 1 > kBruteForceSegments) {
        std::vector<K::Segment_3> segs;
        for (size_t i = 0; i + 1 < q.points.size(); ++i) segs.emplace_back(to_cgal(q.points[i]), to_cgal(q.points[i + 1]));
        q.tree = std::make_unique<internal::SegmentTree>(std::move(segs));
      }
      curves_.push_back(std::move(q));
    }
  }

  double signed_distance(const Vec3& p) const override { return sdf_.signed_distance(p); }
  double distance_error_world() const override { return sdf_.error_world(); }
  double band_width_world() const override { return sdf_.band_width_world(); }

  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    const K::Iso_cuboid_3 box(lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z());
    return all_->tree.do_intersect(box);
  }

  bool inside(const Vec3& p) const override {
    CGAL::internal::Point_inside_vertical_ray_cast<K, internal::TriangleTree::Tree> cast;
    return cast(to_cgal(p), all_->tree) != CGAL::ON_UNBOUNDED_SIDE;
  }

  Vec3 closest_on_surface(const Vec3& p) const override { return to_vec(all_->tree.closest_point(to_cgal(p))); }

  Vec3 closest_on_patch(const Vec3& p, int patch) const override {
    if (patch < 0 || patch >= patch_count_)
      throw InvariantError("closest_on_patch: patch " + std::to_string(patch) + " outside [0, " +
                           std::to_string(patch_count_) + ")");
    const internal::TriangleTree& t = patches_[patch] ? *patches_[patch] : *all_;
    return to_vec(t.tree.closest_point(to_cgal(p)));
  }

  Vec3 closest_on_curve(const Vec3& p, int curve) const override {
    if (curve < 0 || curve >= curve_count())
      throw InvariantError("closest_on_curve: curve " + std::to_string(curve) + " outside [0, " +
                           std::to_string(curve_count()) + ")");
    const CurveQuery& q = curves_[curve];
    if (q.tree) return to_vec(q.tree->tree.closest_point(to_cgal(p)));
    Vec3 best = q.points[0];
    double best_d2 = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i + 1 < q.points.size(); ++i) {
      Vec3 c = closest_on_segment(p, q.points[i], q.points[i + 1]);
      double d2 = (c - p).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best = c;
      }
    }
    return best;
  }

  Vec3 junction_position(int junction) const override {
    if (junction < 0 || junction >= junction_count())
      throw InvariantError("junction_position: junction " + std::to_string(junction) + " outside [0, " +
                           std::to_string(junction_count()) + ")");
    return junctions_[junction];
  }

  int closest_patch(const Vec3& p) const override {
    const Point3 q = to_cgal(p);
    const auto [c, t] = all_->closest(q);
    const double d = std::sqrt(CGAL::squared_distance(q, c));
    int best = patch_of_triangle_[t];
    // Ties can only be decided among the triangles around the closest point's edge or vertex.
    for (int v : triangles_[t])
      for (int k = vert_start_[v]; k < vert_start_[v + 1]; ++k) {
        const int u = vert_tris_[k];
        if (patch_of_triangle_[u] >= best) continue;
        const double du = std::sqrt(CGAL::squared_distance(q, all_->triangles[u]));
        if (du <= d + tie_tolerance_) best = patch_of_triangle_[u];
      }
    return best;
  }

  int patch_count() const override { return patch_count_; }
  int curve_count() const override { return static_cast<int>(curves_.size()); }
  int junction_count() const override { return static_cast<int>(junctions_.size()); }
  Box3 bounds() const override { return bounds_; }

 private:
  DistanceField sdf_;
  std::vector<Triangle> triangles_;
  std::vector<int> patch_of_triangle_;
  int patch_count_;
  Box3 bounds_;
  double tie_tolerance_ = 0.0;
  std::vector<int> vert_start_, vert_tris_;  // vertex -> triangles (CSR)
  std::unique_ptr<internal::TriangleTree> all_;
  std::vector<std::unique_ptr<internal::TriangleTree>> patches_;  // null: use all_
  std::vector<CurveQuery> curves_;
  std::vector<Vec3> junctions_;
};

}  // namespace

std::unique_ptr<Domain> make_surface_domain(const SurfaceMesh& surface, const FeatureGraph& features,
                                            const DomainOptions& options) {
  if (surface.triangles.empty()) throw InputError(surface.source, "surface has no triangles");
  const int nv = static_cast<int>(surface.vertices.size());
  for (size_t t = 0; t < surface.triangles.size(); ++t)
    for (int v : surface.triangles[t])
      if (v < 0 || v >= nv)
        throw InputError(surface.source, "triangle refers to vertex " + std::to_string(v) + " of " + std::to_string(nv),
                         "triangle " + std::to_string(t));
  check_features(surface, features);
  return std::make_unique<SurfaceDomain>(surface, features, options);
}

}  // namespace hf
