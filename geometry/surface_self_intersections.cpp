// Self-intersections of a triangle soup: CGAL's box-intersection filter, then exact predicates.
// CGAL's own Polygon_mesh_processing::self_intersections needs a halfedge mesh, which a broken
// (non-manifold) input cannot be turned into; this is the same test on vertex ids instead, with
// the same handling of neighbours that share a vertex or an edge.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/intersections.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "geometry/surface_check.hpp"
#include "geometry/surface_check_detail.hpp"

namespace hf {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, int, CGAL::Box_intersection_d::ID_FROM_BOX_ADDRESS>;

struct PairTest {
  const std::vector<Point>& pts;
  const std::vector<Triangle>& tris;
  std::vector<std::array<int, 2>>& out;

  void operator()(const Box* a, const Box* b) const {
    const int i = a->info(), j = b->info();
    if (intersect(tris[static_cast<std::size_t>(i)], tris[static_cast<std::size_t>(j)]))
      out.push_back({std::min(i, j), std::max(i, j)});
  }

  const Point& p(int id) const { return pts[static_cast<std::size_t>(id)]; }

  // Projection dropping the dominant axis of t's normal. A point of t projects to a point of t' only
  // from itself (t' is not degenerate, checked exactly), so projections meeting only in shared
  // vertices or edges prove the triangles do too. This 2-D filter decides most neighbour pairs
  // on flat faces, where the 3-D predicates would hit exact zeros and fall back to slow arithmetic.
  static int dominant_axis(const Point& a, const Point& b, const Point& c) {
    const double ux = b.x() - a.x(), uy = b.y() - a.y(), uz = b.z() - a.z();
    const double vx = c.x() - a.x(), vy = c.y() - a.y(), vz = c.z() - a.z();
    const double nx = std::abs(uy * vz - uz * vy), ny = std::abs(uz * vx - ux * vz), nz = std::abs(ux * vy - uy * vx);
    return nx >= ny && nx >= nz ? 0 : ny >= nz ? 1 : 2;
  }
  static K::Point_2 flat(const Point& p, int axis) {
    switch (axis) {
      case 0: return {p.y(), p.z()};
      case 1: return {p.z(), p.x()};
      default: return {p.x(), p.y()};
    }
  }

  // True if the 2-D projections prove the pair does not intersect beyond what it shares.
  bool separated_in_projection(const Triangle& t, const Triangle& u, int shared, int ti, int uj) const {
    const int axis = dominant_axis(p(t[0]), p(t[1]), p(t[2]));
    auto q = [&](int id) { return flat(p(id), axis); };
    using CGAL::orientation;
    if (shared == 2) {
      int c = -1, d = -1, e0 = -1, e1 = -1;
      for (int a = 0; a < 3; ++a) {
        if (t[a] != u[0] && t[a] != u[1] && t[a] != u[2]) c = t[a]; else (e0 < 0 ? e0 : e1) = t[a];
        if (u[a] != t[0] && u[a] != t[1] && u[a] != t[2]) d = u[a];
      }
      const K::Point_2 E0 = q(e0), E1 = q(e1);
      const CGAL::Orientation oc = orientation(E0, E1, q(c));
      if (oc == CGAL::COLLINEAR) return false;
      const CGAL::Orientation od = orientation(E0, E1, q(d));
      return od != CGAL::COLLINEAR && od != oc;
    }
    if (shared == 1) {
      const K::Point_2 V = q(t[ti]);
      K::Point_2 A = q(t[(ti + 1) % 3]), B = q(t[(ti + 2) % 3]);
      K::Point_2 C = q(u[(uj + 1) % 3]), D = q(u[(uj + 2) % 3]);
      const CGAL::Orientation ot = orientation(V, A, B);
      if (ot == CGAL::COLLINEAR) return false;
      if (ot == CGAL::CLOCKWISE) std::swap(A, B);
      // A line through V with one triangle on its closed side and the other strictly beyond.
      if (orientation(V, A, C) == CGAL::RIGHT_TURN && orientation(V, A, D) == CGAL::RIGHT_TURN) return true;
      if (orientation(V, B, C) == CGAL::LEFT_TURN && orientation(V, B, D) == CGAL::LEFT_TURN) return true;
      const CGAL::Orientation ou = orientation(V, C, D);
      if (ou == CGAL::COLLINEAR) return false;
      if (ou == CGAL::CLOCKWISE) std::swap(C, D);
      if (orientation(V, C, A) == CGAL::RIGHT_TURN && orientation(V, C, B) == CGAL::RIGHT_TURN) return true;
      return orientation(V, D, A) == CGAL::LEFT_TURN && orientation(V, D, B) == CGAL::LEFT_TURN;
    }
    // Disjoint vertex sets: separating-axis test on the edges of both projections.
    const K::Point_2 T[3] = {q(t[0]), q(t[1]), q(t[2])};
    const K::Point_2 U[3] = {q(u[0]), q(u[1]), q(u[2])};
    const CGAL::Orientation ot = orientation(T[0], T[1], T[2]);
    if (ot == CGAL::COLLINEAR) return false;
    auto beyond = [](const K::Point_2* X, CGAL::Orientation inside, const K::Point_2* Y) {
      for (int e = 0; e < 3; ++e) {
        bool all = true;
        for (int k = 0; k < 3 && all; ++k) all = orientation(X[e], X[(e + 1) % 3], Y[k]) == -inside;
        if (all) return true;
      }
      return false;
    };
    if (beyond(T, ot, U)) return true;
    const CGAL::Orientation ou = orientation(U[0], U[1], U[2]);
    return ou != CGAL::COLLINEAR && beyond(U, ou, T);
  }

  bool intersect(const Triangle& t, const Triangle& u) const {
    int shared = 0, ti = -1, uj = -1;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        if (t[a] == u[b]) {
          ++shared;
          ti = a;
          uj = b;
        }
    if (shared == 3) return false;  // same vertex set: a duplicate, reported as such
    if (separated_in_projection(t, u, shared, ti, uj)) return false;
    if (shared == 2) {
      // Shared edge: the triangles overlap only if coplanar with both apexes on the same side.
      int c = -1, d = -1;
      for (int a = 0; a < 3; ++a) {
        if (t[a] != u[0] && t[a] != u[1] && t[a] != u[2]) c = t[a];
        if (u[a] != t[0] && u[a] != t[1] && u[a] != t[2]) d = u[a];
      }
      int e0 = -1, e1 = -1;
      for (int a = 0; a < 3; ++a)
        if (t[a] != c) (e0 < 0 ? e0 : e1) = t[a];
      return CGAL::coplanar(p(e0), p(e1), p(c), p(d)) &&
             CGAL::coplanar_orientation(p(e0), p(e1), p(c), p(d)) == CGAL::POSITIVE;
    }
    if (shared == 1) {
      // Shared vertex v: they meet elsewhere only if an opposite edge crosses the other triangle.
      const int v = t[ti];
      const int a = t[(ti + 1) % 3], b = t[(ti + 2) % 3];
      const int c = u[(uj + 1) % 3], d = u[(uj + 2) % 3];
      // Cheap exact rejections first: one triangle strictly on one side of the other's plane.
      CGAL::Orientation oc = CGAL::orientation(p(v), p(a), p(b), p(c));
      CGAL::Orientation od = CGAL::orientation(p(v), p(a), p(b), p(d));
      if (oc != CGAL::COPLANAR && oc == od) return false;
      CGAL::Orientation oa = CGAL::orientation(p(v), p(c), p(d), p(a));
      CGAL::Orientation ob = CGAL::orientation(p(v), p(c), p(d), p(b));
      if (oa != CGAL::COPLANAR && oa == ob) return false;
      const K::Triangle_3 T(p(v), p(a), p(b)), U(p(v), p(c), p(d));
      return CGAL::do_intersect(T, K::Segment_3(p(c), p(d))) || CGAL::do_intersect(U, K::Segment_3(p(a), p(b)));
    }
    return CGAL::do_intersect(K::Triangle_3(p(t[0]), p(t[1]), p(t[2])), K::Triangle_3(p(u[0]), p(u[1]), p(u[2])));
  }
};

}  // namespace

namespace detail {

std::vector<char> geometric_triangle_mask(const SurfaceMesh& s, std::vector<char>* degenerate) {
  const std::size_t nv = s.vertices.size();
  std::vector<char> usable(s.triangles.size(), 0);
  if (degenerate) degenerate->assign(s.triangles.size(), 0);
  std::vector<char> finite(nv);
  for (std::size_t v = 0; v < nv; ++v) finite[v] = s.vertices[v].allFinite();
  for (std::size_t i = 0; i < s.triangles.size(); ++i) {
    const Triangle& t = s.triangles[i];
    bool valid = true;
    for (int id : t) valid = valid && id >= 0 && static_cast<std::size_t>(id) < nv;
    if (!valid) continue;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      if (degenerate) (*degenerate)[i] = 1;
      continue;
    }
    if (!finite[static_cast<std::size_t>(t[0])] || !finite[static_cast<std::size_t>(t[1])] ||
        !finite[static_cast<std::size_t>(t[2])])
      continue;
    const Vec3& a = s.vertices[static_cast<std::size_t>(t[0])];
    const Vec3& b = s.vertices[static_cast<std::size_t>(t[1])];
    const Vec3& c = s.vertices[static_cast<std::size_t>(t[2])];
    if (CGAL::collinear(Point(a.x(), a.y(), a.z()), Point(b.x(), b.y(), b.z()), Point(c.x(), c.y(), c.z()))) {
      if (degenerate) (*degenerate)[i] = 1;
      continue;
    }
    usable[i] = 1;
  }
  return usable;
}

}  // namespace detail

std::vector<std::array<int, 2>> self_intersecting_pairs(const SurfaceMesh& s) {
  std::vector<char> usable = detail::geometric_triangle_mask(s, nullptr);
  std::vector<Point> pts;
  pts.reserve(s.vertices.size());
  for (const auto& v : s.vertices) pts.emplace_back(v.x(), v.y(), v.z());

  std::vector<Box> boxes;
  boxes.reserve(s.triangles.size());
  for (std::size_t i = 0; i < s.triangles.size(); ++i) {
    if (!usable[i]) continue;
    const Triangle& t = s.triangles[i];
    CGAL::Bbox_3 bb = pts[static_cast<std::size_t>(t[0])].bbox() + pts[static_cast<std::size_t>(t[1])].bbox() +
                      pts[static_cast<std::size_t>(t[2])].bbox();
    boxes.emplace_back(bb, static_cast<int>(i));
  }
  // Slabs along the longest axis, cut at quantiles of the box centres, are searched in parallel.
  // A box goes into every slab its extent touches, so each overlapping pair shares a slab; the
  // pair set (sorted, deduplicated) does not depend on the number of slabs or threads.
  const std::size_t n = boxes.size();
  const int slabs = n < 20000 ? 1 : 8;
  std::vector<std::vector<const Box*>> slab_boxes(static_cast<std::size_t>(slabs));
  if (slabs == 1) {
    for (const Box& b : boxes) slab_boxes[0].push_back(&b);
  } else {
    CGAL::Bbox_3 all;
    for (const Box& b : boxes) all += b.bbox();
    int axis = 0;
    for (int d = 1; d < 3; ++d)
      if (all.max(d) - all.min(d) > all.max(axis) - all.min(axis)) axis = d;
    std::vector<double> centre(n);
    for (std::size_t i = 0; i < n; ++i) centre[i] = 0.5 * (boxes[i].min_coord(axis) + boxes[i].max_coord(axis));
    std::vector<double> sorted = centre;
    std::sort(sorted.begin(), sorted.end());
    std::vector<double> cut(static_cast<std::size_t>(slabs) + 1);
    cut[0] = -std::numeric_limits<double>::infinity();
    cut[static_cast<std::size_t>(slabs)] = std::numeric_limits<double>::infinity();
    for (int k = 1; k < slabs; ++k) cut[static_cast<std::size_t>(k)] = sorted[n * static_cast<std::size_t>(k) / static_cast<std::size_t>(slabs)];
    for (const Box& b : boxes) {
      const double lo = b.min_coord(axis), hi = b.max_coord(axis);
      for (int k = 0; k < slabs; ++k)
        if (lo <= cut[static_cast<std::size_t>(k) + 1] && hi >= cut[static_cast<std::size_t>(k)])
          slab_boxes[static_cast<std::size_t>(k)].push_back(&b);
    }
  }
  std::vector<std::vector<std::array<int, 2>>> found(static_cast<std::size_t>(slabs));
  tbb::parallel_for(0, slabs, [&](int k) {
    auto& ptrs = slab_boxes[static_cast<std::size_t>(k)];
    PairTest test{pts, s.triangles, found[static_cast<std::size_t>(k)]};
    CGAL::box_self_intersection_d<CGAL::Sequential_tag>(ptrs.begin(), ptrs.end(), test, std::ptrdiff_t(2000));
  });
  std::vector<std::array<int, 2>> out;
  for (const auto& f : found) out.insert(out.end(), f.begin(), f.end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace hf
