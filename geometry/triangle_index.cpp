#include "geometry/triangle_index.hpp"

#include <cmath>

#include "geometry/internal/cgal_trees.hpp"
#include "src/common/errors.hpp"

namespace hf {

struct TriangleIndex::Impl {
  std::unique_ptr<internal::TriangleTree> tree;
};

TriangleIndex::TriangleIndex(const SurfaceMesh& triangles) : impl_(std::make_unique<Impl>()) {
  if (triangles.triangles.empty()) throw InputError(triangles.source, "triangle index over no triangles");
  const int nv = static_cast<int>(triangles.vertices.size());
  for (size_t t = 0; t < triangles.triangles.size(); ++t)
    for (int v : triangles.triangles[t])
      if (v < 0 || v >= nv)
        throw InputError(triangles.source, "triangle refers to vertex " + std::to_string(v) + " of " + std::to_string(nv),
                         "triangle " + std::to_string(t));
  impl_->tree = std::make_unique<internal::TriangleTree>(triangles, std::vector<int>{});
}

TriangleIndex::~TriangleIndex() = default;
TriangleIndex::TriangleIndex(TriangleIndex&&) noexcept = default;
TriangleIndex& TriangleIndex::operator=(TriangleIndex&&) noexcept = default;

Vec3 TriangleIndex::closest_point(const Vec3& p) const {
  return internal::to_vec(impl_->tree->tree.closest_point(internal::to_cgal(p)));
}

double TriangleIndex::distance(const Vec3& p) const {
  return std::sqrt(impl_->tree->tree.squared_distance(internal::to_cgal(p)));
}

int TriangleIndex::closest_triangle(const Vec3& p) const { return impl_->tree->closest(internal::to_cgal(p)).second; }

}  // namespace hf
