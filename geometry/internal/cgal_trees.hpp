#pragma once
// Private to geometry/*.cpp: CGAL AABB trees over triangles and segments. Never include this from a
// public header (CGAL is linked privately into hexforge_geometry).
//
// A tree keeps iterators into its own vectors, so it is built in place and never copied or moved:
// hold it by std::unique_ptr. After construction every query is const and thread-safe (the tree and
// its distance-query KD-tree are built eagerly, so no query triggers a lazy build).
#include <CGAL/AABB_segment_primitive.h>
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

  std::vector<K::Triangle_3> triangles;
  std::vector<int> ids;  // surface triangle id of each entry
  Tree tree;

  // Triangles `which` of the surface (all if empty). Zero-area triangles are kept: CGAL handles them.
  TriangleTree(const SurfaceMesh& s, const std::vector<int>& which) {
    if (which.empty()) {
      ids.resize(s.triangles.size());
      for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
    } else {
      ids = which;
    }
    triangles.reserve(ids.size());
    for (int t : ids) {
      const Triangle& tr = s.triangles[t];
      triangles.emplace_back(to_cgal(s.vertices[tr[0]]), to_cgal(s.vertices[tr[1]]), to_cgal(s.vertices[tr[2]]));
    }
    tree.insert(triangles.cbegin(), triangles.cend());
    tree.build();
    tree.accelerate_distance_queries();
  }
  TriangleTree(const TriangleTree&) = delete;
  TriangleTree& operator=(const TriangleTree&) = delete;

  // Closest point and the surface triangle id holding it.
  std::pair<Point3, int> closest(const Point3& p) const {
    auto pp = tree.closest_point_and_primitive(p);
    return {pp.first, ids[static_cast<size_t>(pp.second - triangles.cbegin())]};
  }
};

struct SegmentTree {
  using Iterator = std::vector<K::Segment_3>::const_iterator;
  using Primitive = CGAL::AABB_segment_primitive<K, Iterator>;
  using Traits = CGAL::AABB_traits<K, Primitive>;
  using Tree = CGAL::AABB_tree<Traits>;

  std::vector<K::Segment_3> segments;
  Tree tree;

  explicit SegmentTree(std::vector<K::Segment_3> segs) : segments(std::move(segs)) {
    tree.insert(segments.cbegin(), segments.cend());
    tree.build();
    tree.accelerate_distance_queries();
  }
  SegmentTree(const SegmentTree&) = delete;
  SegmentTree& operator=(const SegmentTree&) = delete;
};

}  // namespace hf::internal
