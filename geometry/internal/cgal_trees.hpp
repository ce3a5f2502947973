#pragma once
// Private to geometry/*.cpp: a CGAL AABB tree over triangles for the exact predicates (box overlap,
// ray parity). Closest points use internal/closest_bvh.hpp, which is much faster. Never include this
// from a public header (CGAL is linked privately into hexforge_geometry).
//
// The tree keeps iterators into its own vector, so it is built in place and never copied or moved:
// hold it by std::unique_ptr. It is built eagerly, so no const query triggers a lazy build, and
// const queries are thread-safe.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <vector>

#include "geometry/surface_mesh.hpp"

namespace hf::internal {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = K::Point_3;

inline Point3 to_cgal(const Vec3& v) { return Point3(v.x(), v.y(), v.z()); }
inline Vec3 to_vec(const Point3& p) { return Vec3(p.x(), p.y(), p.z()); }

struct TriangleTree {
  using Iterator = std::vector<K::Triangle_3>::const_iterator;
  using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
  using Traits = CGAL::AABB_traits<K, Primitive>;
  using Tree = CGAL::AABB_tree<Traits>;

  std::vector<K::Triangle_3> triangles;  // surface triangle t at index t
  Tree tree;

  explicit TriangleTree(const SurfaceMesh& s) {
    triangles.reserve(s.triangles.size());
    for (const Triangle& tr : s.triangles)
      triangles.emplace_back(to_cgal(s.vertices[tr[0]]), to_cgal(s.vertices[tr[1]]), to_cgal(s.vertices[tr[2]]));
    tree.insert(triangles.cbegin(), triangles.cend());
    tree.do_not_accelerate_distance_queries();
    tree.build();
  }
  TriangleTree(const TriangleTree&) = delete;
  TriangleTree& operator=(const TriangleTree&) = delete;
};

}  // namespace hf::internal
