#include "geometry/triangle_index.hpp"

#include <cmath>

#include "geometry/internal/closest_bvh.hpp"
#include "src/common/errors.hpp"

namespace hf {

struct TriangleIndex::Impl {
  explicit Impl(const SurfaceMesh& s) : bvh(internal::triangle_bvh(s)) {}
  internal::ClosestBvh<3> bvh;
};

TriangleIndex::TriangleIndex(const SurfaceMesh& triangles) {
  if (triangles.triangles.empty()) throw InputError(triangles.source, "triangle index over no triangles");
  const int nv = static_cast<int>(triangles.vertices.size());
  for (size_t t = 0; t < triangles.triangles.size(); ++t)
    for (int v : triangles.triangles[t])
      if (v < 0 || v >= nv)
        throw InputError(triangles.source, "triangle refers to vertex " + std::to_string(v) + " of " + std::to_string(nv),
                         "triangle " + std::to_string(t));
  impl_ = std::make_unique<Impl>(triangles);
}

TriangleIndex::~TriangleIndex() = default;
TriangleIndex::TriangleIndex(TriangleIndex&&) noexcept = default;
TriangleIndex& TriangleIndex::operator=(TriangleIndex&&) noexcept = default;

Vec3 TriangleIndex::closest_point(const Vec3& p) const { return impl_->bvh.closest(p).point; }

double TriangleIndex::distance(const Vec3& p) const { return std::sqrt(impl_->bvh.closest(p).squared_distance); }

int TriangleIndex::closest_triangle(const Vec3& p) const { return impl_->bvh.closest(p).id; }

}  // namespace hf
