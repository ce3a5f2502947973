#pragma once
// Exact closest-point queries on an arbitrary triangle set (e.g. the triangulated boundary of a
// hex mesh, for two-sided Hausdorff distances). CGAL AABB tree behind a pimpl.
#include <memory>

#include "geometry/surface_mesh.hpp"

namespace hf {

class TriangleIndex {
 public:
  explicit TriangleIndex(const SurfaceMesh& triangles);
  ~TriangleIndex();
  TriangleIndex(TriangleIndex&&) noexcept;
  TriangleIndex& operator=(TriangleIndex&&) noexcept;

  Vec3 closest_point(const Vec3& p) const;
  double distance(const Vec3& p) const;
  // Index of the triangle holding closest_point(p).
  int closest_triangle(const Vec3& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hf
