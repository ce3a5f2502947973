#include "geometry/surface_domain.hpp"

#include <CGAL/Polygon_mesh_processing/internal/Side_of_triangle_mesh/Point_inside_vertical_ray_cast.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "geometry/distance_field.hpp"
#include "geometry/internal/cgal_trees.hpp"
#include "geometry/internal/closest_bvh.hpp"
#include "src/common/errors.hpp"

namespace hf {
namespace {

using internal::K;
using internal::to_cgal;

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
      : triangles_(s.triangles),
        vertices_(s.vertices),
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

    // The distance field, the exact tree and the closest-point trees are independent: build them
    // side by side (each result depends only on the surface, so this stays deterministic).
    patches_.resize(patch_count_ > 1 ? patch_count_ : 0);  // one patch is the whole surface: it uses all_
    curves_.resize(g.curves.size());
    tbb::task_group tasks;
    tasks.run([&] { sdf_ = std::make_unique<DistanceField>(s, DistanceFieldOptions{o.voxel_size_world, o.band_width_world}); });
    tasks.run([&] { exact_ = std::make_unique<internal::TriangleTree>(s); });
    tasks.run([&] { all_ = std::make_unique<internal::ClosestBvh<3>>(internal::triangle_bvh(s)); });
    tasks.run([&] {
      std::vector<std::vector<int>> members(patches_.size());
      for (int t = 0; t < static_cast<int>(s.triangles.size()) && !members.empty(); ++t)
        members[patch_of_triangle_[t]].push_back(t);
      tbb::parallel_for(size_t{0}, patches_.size(), [&](size_t p) {
        patches_[p] = std::make_unique<internal::ClosestBvh<3>>(internal::triangle_bvh(s, members[p]));
      });
      tbb::parallel_for(size_t{0}, g.curves.size(), [&](size_t c) {
        const auto& cv = g.curves[c];
        std::vector<internal::ClosestBvh<2>::Prim> segs;
        const size_t n = cv.vertices.size();
        for (size_t i = 0; i + 1 < n + (cv.closed ? 1 : 0); ++i)
          segs.push_back({s.vertices[cv.vertices[i]], s.vertices[cv.vertices[(i + 1) % n]]});
        std::vector<int> ids(segs.size());
        for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
        curves_[c] = std::make_unique<internal::ClosestBvh<2>>(std::move(segs), std::move(ids));
      });
    });
    tasks.wait();
  }

  double signed_distance(const Vec3& p) const override { return sdf_->signed_distance(p); }
  double distance_error_world() const override { return sdf_->error_world(); }
  double band_width_world() const override { return sdf_->band_width_world(); }

  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    const K::Iso_cuboid_3 box(lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z());
    return exact_->tree.do_intersect(box);
  }

  bool inside(const Vec3& p) const override {
    CGAL::internal::Point_inside_vertical_ray_cast<K, internal::TriangleTree::Tree> cast;
    return cast(to_cgal(p), exact_->tree) != CGAL::ON_UNBOUNDED_SIDE;
  }

  Vec3 closest_on_surface(const Vec3& p) const override { return all_->closest(p).point; }

  Vec3 closest_on_patch(const Vec3& p, int patch) const override {
    if (patch < 0 || patch >= patch_count_)
      throw InvariantError("closest_on_patch: patch " + std::to_string(patch) + " outside [0, " +
                           std::to_string(patch_count_) + ")");
    return (patches_.empty() ? *all_ : *patches_[patch]).closest(p).point;
  }

  Vec3 closest_on_curve(const Vec3& p, int curve) const override {
    if (curve < 0 || curve >= curve_count())
      throw InvariantError("closest_on_curve: curve " + std::to_string(curve) + " outside [0, " +
                           std::to_string(curve_count()) + ")");
    return curves_[curve]->closest(p).point;
  }

  Vec3 junction_position(int junction) const override {
    if (junction < 0 || junction >= junction_count())
      throw InvariantError("junction_position: junction " + std::to_string(junction) + " outside [0, " +
                           std::to_string(junction_count()) + ")");
    return junctions_[junction];
  }

  int closest_patch(const Vec3& p) const override {
    const auto hit = all_->closest(p);
    const double d = std::sqrt(hit.squared_distance);
    int best = patch_of_triangle_[hit.id];
    // Ties can only be decided among the triangles around the closest point's edge or vertex.
    for (int v : triangles_[hit.id])
      for (int k = vert_start_[v]; k < vert_start_[v + 1]; ++k) {
        const int u = vert_tris_[k];
        if (patch_of_triangle_[u] >= best) continue;
        const Triangle& t = triangles_[u];
        const Vec3 q = internal::closest_on_triangle(p, vertices_[t[0]], vertices_[t[1]], vertices_[t[2]]);
        if ((q - p).norm() <= d + tie_tolerance_) best = patch_of_triangle_[u];
      }
    return best;
  }

  int patch_count() const override { return patch_count_; }
  int curve_count() const override { return static_cast<int>(curves_.size()); }
  int junction_count() const override { return static_cast<int>(junctions_.size()); }
  Box3 bounds() const override { return bounds_; }

 private:
  std::unique_ptr<DistanceField> sdf_;
  std::vector<Triangle> triangles_;
  std::vector<Vec3> vertices_;
  std::vector<int> patch_of_triangle_;
  int patch_count_;
  Box3 bounds_;
  double tie_tolerance_ = 0.0;
  std::vector<int> vert_start_, vert_tris_;  // vertex -> triangles (CSR)
  std::unique_ptr<internal::TriangleTree> exact_;                  // CGAL: box and inside predicates
  std::unique_ptr<internal::ClosestBvh<3>> all_;                   // closest points on the surface
  std::vector<std::unique_ptr<internal::ClosestBvh<3>>> patches_;  // one per patch; empty: all_ is the patch
  std::vector<std::unique_ptr<internal::ClosestBvh<2>>> curves_;   // segments of each curve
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
