#pragma once
// Test stand-ins for stage 1 of the grid stage: exact polyhedral shapes whose curves, junctions and
// patches are known by construction (not found by find_features), and an hf::Domain that answers
// every query exactly by brute force over the triangles (no distance field: distance_error 0,
// infinite band). Slow (O(triangles) a query) but exact: meant for tiny test grids.
//
//   AnalyticShape s = test::prism_shape({{0, 0}, {2, 0}, {2, 1}, {0, 1}}, {}, 0.0, 1.0);
//   test::PolyhedronDomain domain(s);
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "geometry/domain.hpp"
#include "geometry/feature_graph.hpp"
#include "geometry/surface_mesh.hpp"

namespace hf::test {

using Point2 = std::array<double, 2>;

struct AnalyticShape {
  SurfaceMesh surface;
  FeatureGraph features;
};

namespace analytic_detail {

inline Vec3 closest_on_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return a + t * ab;
}

// Ericson, Real-Time Collision Detection, 5.1.5.
inline Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// Separating-axis test of a closed axis-aligned box and a triangle (touching counts as overlap).
inline bool triangle_touches_box(const Vec3& lo, const Vec3& hi, const Vec3& a0, const Vec3& b0, const Vec3& c0) {
  const Vec3 centre = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  const Vec3 v[3] = {a0 - centre, b0 - centre, c0 - centre};
  auto separated = [&](const Vec3& axis) {
    if (axis.squaredNorm() == 0.0) return false;
    double mn = v[0].dot(axis), mx = mn;
    for (int i = 1; i < 3; ++i) {
      const double d = v[i].dot(axis);
      mn = std::min(mn, d);
      mx = std::max(mx, d);
    }
    const double r = half.x() * std::abs(axis.x()) + half.y() * std::abs(axis.y()) + half.z() * std::abs(axis.z());
    return mn > r || mx < -r;
  };
  const Vec3 e[3] = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  for (int a = 0; a < 3; ++a)
    if (separated(Vec3::Unit(a))) return false;
  if (separated(e[0].cross(e[1]))) return false;
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < 3; ++k)
      if (separated(Vec3::Unit(a).cross(e[k]))) return false;
  return true;
}

// Signed solid angle of triangle abc seen from p (van Oosterom & Strackee).
inline double solid_angle(const Vec3& p, const Vec3& a0, const Vec3& b0, const Vec3& c0) {
  const Vec3 a = a0 - p, b = b0 - p, c = c0 - p;
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double num = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2.0 * std::atan2(num, den);
}

inline double cross2(const Point2& o, const Point2& a, const Point2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

inline double signed_area(const std::vector<Point2>& poly) {
  double s = 0.0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Point2& p = poly[i];
    const Point2& q = poly[(i + 1) % poly.size()];
    s += p[0] * q[1] - q[0] * p[1];
  }
  return 0.5 * s;
}

// Ear clipping of a simple counter-clockwise polygon; triangles as local vertex ids, CCW.
inline std::vector<std::array<int, 3>> ear_clip(const std::vector<Point2>& poly) {
  std::vector<int> idx(poly.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  std::vector<std::array<int, 3>> tris;
  while (idx.size() > 3) {
    bool clipped = false;
    for (size_t i = 0; i < idx.size() && !clipped; ++i) {
      const int a = idx[(i + idx.size() - 1) % idx.size()], b = idx[i], c = idx[(i + 1) % idx.size()];
      if (cross2(poly[a], poly[b], poly[c]) <= 0.0) continue;
      bool empty = true;
      for (int q : idx) {
        if (q == a || q == b || q == c) continue;
        if (cross2(poly[a], poly[b], poly[q]) >= 0 && cross2(poly[b], poly[c], poly[q]) >= 0 &&
            cross2(poly[c], poly[a], poly[q]) >= 0) {
          empty = false;
          break;
        }
      }
      if (!empty) continue;
      tris.push_back({a, b, c});
      idx.erase(idx.begin() + static_cast<long>(i));
      clipped = true;
    }
    if (!clipped) throw std::logic_error("ear_clip: polygon is not simple and counter-clockwise");
  }
  tris.push_back({idx[0], idx[1], idx[2]});
  return tris;
}

// Triangulates the ring between a CCW outer loop and a CW hole, both star-shaped about the hole's
// centroid: the two loops are merged by angle. Ids: outer 0..n-1, hole n..n+m-1.
inline std::vector<std::array<int, 3>> ring_triangulation(const std::vector<Point2>& outer,
                                                          const std::vector<Point2>& hole_cw) {
  Point2 c{0, 0};
  for (const auto& p : hole_cw) c = {c[0] + p[0] / hole_cw.size(), c[1] + p[1] / hole_cw.size()};
  const int n = static_cast<int>(outer.size()), m = static_cast<int>(hole_cw.size());
  auto ang = [&](const Point2& p) { return std::atan2(p[1] - c[1], p[0] - c[0]); };
  // (unwrapped angle, id) in CCW order from the smallest angle, the first repeated at the end.
  auto sequence = [&](std::vector<int> ids, const std::vector<Point2>& pts, int offset) {
    size_t s0 = 0;
    for (size_t i = 1; i < ids.size(); ++i)
      if (ang(pts[ids[i]]) < ang(pts[ids[s0]])) s0 = i;
    std::rotate(ids.begin(), ids.begin() + static_cast<long>(s0), ids.end());
    std::vector<std::pair<double, int>> seq;
    for (int id : ids) {
      double a = ang(pts[id]);
      while (!seq.empty() && a < seq.back().first) a += 2.0 * M_PI;
      seq.emplace_back(a, id + offset);
    }
    seq.emplace_back(seq.front().first + 2.0 * M_PI, seq.front().second);
    return seq;
  };
  std::vector<int> oid(n), hid(m);
  for (int i = 0; i < n; ++i) oid[i] = i;
  for (int j = 0; j < m; ++j) hid[j] = m - 1 - j;  // the hole in CCW order
  const auto O = sequence(oid, outer, 0), H = sequence(hid, hole_cw, n);
  std::vector<Point2> pts(outer);
  pts.insert(pts.end(), hole_cw.begin(), hole_cw.end());
  // A new diagonal from an outer vertex to a hole vertex must not cross the hole.
  auto crosses_hole = [&](int o, int hv) {
    for (int e = 0; e < m; ++e) {
      const int a = n + e, b = n + (e + 1) % m;
      if (a == hv || b == hv) continue;
      const double d1 = cross2(pts[o], pts[hv], pts[a]), d2 = cross2(pts[o], pts[hv], pts[b]);
      const double d3 = cross2(pts[a], pts[b], pts[o]), d4 = cross2(pts[a], pts[b], pts[hv]);
      if (((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0))) return true;
    }
    return false;
  };
  std::vector<std::array<int, 3>> tris;
  int i = 0, j = 0;
  while (i < n || j < m) {
    const int oi = O[i].second, hj = H[j].second;
    const bool a_ok = i < n && cross2(pts[oi], pts[O[i + 1].second], pts[hj]) > 0 && !crosses_hole(O[i + 1].second, hj);
    const bool b_ok = j < m && cross2(pts[oi], pts[H[j + 1].second], pts[hj]) > 0 && !crosses_hole(oi, H[j + 1].second);
    bool advance_outer = a_ok;
    if (a_ok && b_ok) {
      const double la = std::hypot(pts[O[i + 1].second][0] - pts[hj][0], pts[O[i + 1].second][1] - pts[hj][1]);
      const double lb = std::hypot(pts[oi][0] - pts[H[j + 1].second][0], pts[oi][1] - pts[H[j + 1].second][1]);
      advance_outer = la <= lb;
    }
    if (!a_ok && !b_ok) throw std::logic_error("ring_triangulation: no valid triangle");
    if (advance_outer) {
      tris.push_back({oi, O[i + 1].second, hj});
      ++i;
    } else {
      tris.push_back({oi, H[j + 1].second, hj});
      ++j;
    }
  }
  return tris;
}

}  // namespace analytic_detail

// An exact Domain over a closed, outward-oriented polyhedral shape.
class PolyhedronDomain : public Domain {
 public:
  explicit PolyhedronDomain(AnalyticShape shape) : s_(std::move(shape)) {
    for (const auto& v : s_.surface.vertices) bounds_.extend(v);
    tie_tolerance_ = 1e-10 * bounds_.diagonal();
  }
  const AnalyticShape& shape() const { return s_; }

  double signed_distance(const Vec3& p) const override {
    const double d = (closest_on_surface(p) - p).norm();
    return inside(p) ? -d : d;
  }
  double distance_error_world() const override { return 0.0; }
  double band_width_world() const override { return std::numeric_limits<double>::infinity(); }
  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    for (const auto& t : s_.surface.triangles)
      if (analytic_detail::triangle_touches_box(lo, hi, v(t[0]), v(t[1]), v(t[2]))) return true;
    return false;
  }
  bool inside(const Vec3& p) const override {
    double w = 0.0;
    for (const auto& t : s_.surface.triangles) w += analytic_detail::solid_angle(p, v(t[0]), v(t[1]), v(t[2]));
    return w > 2.0 * M_PI;  // winding number > 1/2
  }
  Vec3 closest_on_surface(const Vec3& p) const override { return closest(p, -1, nullptr); }
  Vec3 closest_on_patch(const Vec3& p, int patch) const override { return closest(p, patch, nullptr); }
  Vec3 closest_on_curve(const Vec3& p, int curve) const override {
    const auto& c = s_.features.curves.at(curve);
    const size_t n = c.vertices.size();
    Vec3 best = v(c.vertices[0]);
    double bd = (best - p).squaredNorm();
    const size_t segs = c.closed ? n : n - 1;
    for (size_t i = 0; i < segs; ++i) {
      const Vec3 q = analytic_detail::closest_on_segment(p, v(c.vertices[i]), v(c.vertices[(i + 1) % n]));
      const double d = (q - p).squaredNorm();
      if (d < bd) {
        bd = d;
        best = q;
      }
    }
    return best;
  }
  Vec3 junction_position(int junction) const override { return v(s_.features.junctions.at(junction).vertex); }
  int closest_patch(const Vec3& p) const override {
    int patch = -1;
    closest(p, -1, &patch);
    return patch;
  }
  int patch_count() const override { return s_.features.patch_count; }
  int curve_count() const override { return static_cast<int>(s_.features.curves.size()); }
  int junction_count() const override { return static_cast<int>(s_.features.junctions.size()); }
  Box3 bounds() const override { return bounds_; }

 private:
  const Vec3& v(int i) const { return s_.surface.vertices[i]; }
  // Closest point over the triangles of `patch` (-1: all); *best_patch gets the lowest patch id
  // among the triangles within the tie tolerance of the minimum.
  Vec3 closest(const Vec3& p, int patch, int* best_patch) const {
    Vec3 best = Vec3::Zero();
    double bd = std::numeric_limits<double>::infinity();
    std::vector<double> dist(s_.surface.triangles.size(), std::numeric_limits<double>::infinity());
    for (size_t t = 0; t < s_.surface.triangles.size(); ++t) {
      if (patch >= 0 && s_.features.patch_of_triangle[t] != patch) continue;
      const auto& tri = s_.surface.triangles[t];
      const Vec3 q = analytic_detail::closest_on_triangle(p, v(tri[0]), v(tri[1]), v(tri[2]));
      dist[t] = (q - p).norm();
      if (dist[t] < bd) {
        bd = dist[t];
        best = q;
      }
    }
    if (best_patch) {
      *best_patch = -1;
      for (size_t t = 0; t < dist.size(); ++t)
        if (dist[t] <= bd + tie_tolerance_ &&
            (*best_patch < 0 || s_.features.patch_of_triangle[t] < *best_patch))
          *best_patch = s_.features.patch_of_triangle[t];
    }
    return best;
  }

  AnalyticShape s_;
  Box3 bounds_;
  double tie_tolerance_ = 0.0;
};

// The union of closed axis-aligned boxes, for primitive-mesh tests (no curves or patches: the
// closest-point queries are not answered). signed_distance is the minimum of the boxes' signed
// distances: exact outside, and inside never deeper than the truth (conservative, which is all the
// classification relies on). box_intersects_surface is exact: the query box touches the union and
// is not inside its interior, tested on the arrangement of all box planes.
class BoxUnionDomain : public Domain {
 public:
  explicit BoxUnionDomain(std::vector<Box3> boxes) : boxes_(std::move(boxes)) {
    for (const auto& b : boxes_) {
      bounds_.extend(b.lo);
      bounds_.extend(b.hi);
    }
  }
  double signed_distance(const Vec3& p) const override {
    double s = std::numeric_limits<double>::infinity();
    for (const auto& b : boxes_) {
      const Vec3 q = (p - b.centre()).cwiseAbs() - 0.5 * b.size();
      const double d = q.cwiseMax(Vec3::Zero()).norm() + std::min(q.maxCoeff(), 0.0);
      s = std::min(s, d);
    }
    return s;
  }
  double distance_error_world() const override { return 0.0; }
  double band_width_world() const override { return std::numeric_limits<double>::infinity(); }
  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    bool touches = false;
    for (const auto& b : boxes_)
      if ((b.lo.array() <= hi.array()).all() && (lo.array() <= b.hi.array()).all()) touches = true;
    if (!touches) return false;
    // Elementary intervals of each axis inside [lo, hi], plus a thin one beyond each end.
    std::array<std::vector<double>, 3> cuts;
    for (int a = 0; a < 3; ++a) {
      double below = 1.0, above = 1.0;
      for (const auto& b : boxes_)
        for (double x : {b.lo[a], b.hi[a]}) {
          if (x > lo[a] && x < hi[a]) cuts[a].push_back(x);
          if (x < lo[a]) below = std::min(below, 0.5 * (lo[a] - x));
          if (x > hi[a]) above = std::min(above, 0.5 * (x - hi[a]));
        }
      cuts[a].push_back(lo[a]);
      cuts[a].push_back(hi[a]);
      cuts[a].push_back(lo[a] - below);
      cuts[a].push_back(hi[a] + above);
      std::sort(cuts[a].begin(), cuts[a].end());
      cuts[a].erase(std::unique(cuts[a].begin(), cuts[a].end()), cuts[a].end());
    }
    for (size_t i = 0; i + 1 < cuts[0].size(); ++i)
      for (size_t j = 0; j + 1 < cuts[1].size(); ++j)
        for (size_t k = 0; k + 1 < cuts[2].size(); ++k) {
          const Vec3 c(0.5 * (cuts[0][i] + cuts[0][i + 1]), 0.5 * (cuts[1][j] + cuts[1][j + 1]),
                       0.5 * (cuts[2][k] + cuts[2][k + 1]));
          if (!inside(c)) return true;
        }
    return false;
  }
  bool inside(const Vec3& p) const override {
    for (const auto& b : boxes_)
      if ((b.lo.array() <= p.array()).all() && (p.array() <= b.hi.array()).all()) return true;
    return false;
  }
  Vec3 closest_on_surface(const Vec3&) const override { throw std::logic_error("BoxUnionDomain: no closest points"); }
  Vec3 closest_on_patch(const Vec3&, int) const override { throw std::logic_error("BoxUnionDomain: no patches"); }
  Vec3 closest_on_curve(const Vec3&, int) const override { throw std::logic_error("BoxUnionDomain: no curves"); }
  Vec3 junction_position(int) const override { throw std::logic_error("BoxUnionDomain: no junctions"); }
  int closest_patch(const Vec3&) const override { throw std::logic_error("BoxUnionDomain: no patches"); }
  int patch_count() const override { return 0; }
  int curve_count() const override { return 0; }
  int junction_count() const override { return 0; }
  Box3 bounds() const override { return bounds_; }

 private:
  std::vector<Box3> boxes_;
  Box3 bounds_;
};

inline Box3 make_box(const Vec3& lo, const Vec3& hi) {
  Box3 b;
  b.extend(lo);
  b.extend(hi);
  return b;
}

// A prism: the polygon `outer` (simple; either orientation) with at most one `hole` (star-shaped
// about its centroid, as is `outer`), extruded from z0 to z1. A polygon vertex whose edges turn by
// more than sharp_angle_degrees is sharp: its vertical edge is a curve and its top and bottom
// vertices are junctions. Patches: 0 top, 1 bottom, then the sides between consecutive sharp vertices
// of each loop (a loop with none, e.g. a cylinder, is one side patch and gives two closed curves).
// patch_left / patch_right follow find_features' convention (left of the curve seen from outside).
inline AnalyticShape prism_shape(std::vector<Point2> outer, std::vector<std::vector<Point2>> holes, double z0,
                                 double z1, double sharp_angle_degrees = 30.0) {
  using namespace analytic_detail;
  if (holes.size() > 1) throw std::logic_error("prism_shape: at most one hole");
  if (signed_area(outer) < 0) std::reverse(outer.begin(), outer.end());
  for (auto& h : holes)
    if (signed_area(h) > 0) std::reverse(h.begin(), h.end());  // material on the left: clockwise
  std::vector<std::vector<Point2>> loops{outer};
  loops.insert(loops.end(), holes.begin(), holes.end());

  AnalyticShape s;
  auto& V = s.surface.vertices;
  auto& T = s.surface.triangles;
  auto& G = s.features;
  std::vector<int> base;
  for (const auto& loop : loops) {
    base.push_back(static_cast<int>(V.size()));
    for (const auto& p : loop) V.emplace_back(p[0], p[1], z0);
    for (const auto& p : loop) V.emplace_back(p[0], p[1], z1);
  }
  auto bottom = [&](int l, int i) { return base[l] + i; };
  auto top = [&](int l, int i) { return base[l] + static_cast<int>(loops[l].size()) + i; };

  // Caps.
  std::vector<std::array<int, 3>> cap;
  std::vector<std::pair<int, int>> cap_ids;  // local cap id -> (loop, index)
  if (holes.empty()) {
    cap = ear_clip(outer);
    for (size_t i = 0; i < outer.size(); ++i) cap_ids.emplace_back(0, static_cast<int>(i));
  } else {
    cap = ring_triangulation(outer, loops[1]);
    for (size_t i = 0; i < outer.size(); ++i) cap_ids.emplace_back(0, static_cast<int>(i));
    for (size_t i = 0; i < loops[1].size(); ++i) cap_ids.emplace_back(1, static_cast<int>(i));
  }
  auto cap_point = [&](int id) { return loops[cap_ids[id].first][cap_ids[id].second]; };
  for (const auto& t : cap)
    if (cross2(cap_point(t[0]), cap_point(t[1]), cap_point(t[2])) <= 0.0)
      throw std::logic_error("prism_shape: cap triangulation produced an inverted triangle");
  for (const auto& t : cap) {
    T.push_back({top(cap_ids[t[0]].first, cap_ids[t[0]].second), top(cap_ids[t[1]].first, cap_ids[t[1]].second),
                 top(cap_ids[t[2]].first, cap_ids[t[2]].second)});
    G.patch_of_triangle.push_back(0);
  }
  for (const auto& t : cap) {
    T.push_back({bottom(cap_ids[t[0]].first, cap_ids[t[0]].second),
                 bottom(cap_ids[t[2]].first, cap_ids[t[2]].second),
                 bottom(cap_ids[t[1]].first, cap_ids[t[1]].second)});
    G.patch_of_triangle.push_back(1);
  }
  int next_patch = 2;
  const double cos_sharp = std::cos(sharp_angle_degrees * M_PI / 180.0);
  for (int l = 0; l < static_cast<int>(loops.size()); ++l) {
    const auto& loop = loops[l];
    const int n = static_cast<int>(loop.size());
    std::vector<int> sharp;
    for (int i = 0; i < n; ++i) {
      const Point2& a = loop[(i + n - 1) % n];
      const Point2& b = loop[i];
      const Point2& c = loop[(i + 1) % n];
      const double ix = b[0] - a[0], iy = b[1] - a[1], ox = c[0] - b[0], oy = c[1] - b[1];
      const double cs = (ix * ox + iy * oy) / (std::hypot(ix, iy) * std::hypot(ox, oy));
      if (cs < cos_sharp) sharp.push_back(i);
    }
    // Side patch of edge i -> i+1.
    std::vector<int> side(n);
    if (sharp.empty()) {
      std::fill(side.begin(), side.end(), next_patch++);
    } else {
      for (size_t m = 0; m < sharp.size(); ++m) {
        const int p = next_patch++;
        for (int i = sharp[m]; i != sharp[(m + 1) % sharp.size()]; i = (i + 1) % n) side[i] = p;
        if (sharp.size() == 1)  // a single sharp vertex: the whole loop is one chain
          for (int i = 0; i < n; ++i) side[i] = p;
      }
    }
    for (int i = 0; i < n; ++i) {
      const int a0 = bottom(l, i), b0 = bottom(l, (i + 1) % n), b1 = top(l, (i + 1) % n), a1 = top(l, i);
      T.push_back({a0, b0, b1});
      T.push_back({a0, b1, a1});
      G.patch_of_triangle.push_back(side[i]);
      G.patch_of_triangle.push_back(side[i]);
    }
    if (sharp.empty()) {
      CharacteristicCurve t, b;
      for (int i = 0; i < n; ++i) t.vertices.push_back(top(l, i));
      for (int i = 0; i < n; ++i) b.vertices.push_back(bottom(l, i));
      t.closed = b.closed = true;
      t.patch_left = 0;
      t.patch_right = side[0];
      b.patch_left = side[0];
      b.patch_right = 1;
      G.curves.push_back(t);
      G.curves.push_back(b);
      continue;
    }
    std::vector<int> jb(n, -1), jt(n, -1);
    for (int i : sharp) {
      jb[i] = static_cast<int>(G.junctions.size());
      G.junctions.push_back({bottom(l, i), {}});
      jt[i] = static_cast<int>(G.junctions.size());
      G.junctions.push_back({top(l, i), {}});
    }
    for (size_t m = 0; m < sharp.size(); ++m) {
      const int s0 = sharp[m], s1 = sharp[(m + 1) % sharp.size()];
      CharacteristicCurve t, b;
      int i = s0;
      do {
        t.vertices.push_back(top(l, i));
        b.vertices.push_back(bottom(l, i));
        i = (i + 1) % n;
      } while (i != s1);
      t.vertices.push_back(top(l, s1));
      b.vertices.push_back(bottom(l, s1));
      t.start_junction = jt[s0];
      t.end_junction = jt[s1];
      b.start_junction = jb[s0];
      b.end_junction = jb[s1];
      t.patch_left = 0;
      t.patch_right = side[s0];
      b.patch_left = side[s0];
      b.patch_right = 1;
      G.curves.push_back(t);
      G.curves.push_back(b);
    }
    for (int i : sharp) {
      CharacteristicCurve v;
      v.vertices = {bottom(l, i), top(l, i)};
      v.start_junction = jb[i];
      v.end_junction = jt[i];
      v.patch_left = side[(i + n - 1) % n];
      v.patch_right = side[i];
      G.curves.push_back(v);
    }
  }
  G.patch_count = next_patch;
  for (int c = 0; c < static_cast<int>(G.curves.size()); ++c) {
    if (G.curves[c].start_junction >= 0) G.junctions[G.curves[c].start_junction].curves.push_back(c);
    if (G.curves[c].end_junction >= 0) G.junctions[G.curves[c].end_junction].curves.push_back(c);
  }
  return s;
}

// Axis-aligned box: 12 curves, 8 junctions, 6 patches.
inline AnalyticShape box_shape(const Vec3& lo, const Vec3& hi) {
  return prism_shape({{lo.x(), lo.y()}, {hi.x(), lo.y()}, {hi.x(), hi.y()}, {lo.x(), hi.y()}}, {}, lo.z(), hi.z());
}

// Regular `segments`-gon around (cx, cy), one vertex at angle `phase_radians`.
inline std::vector<Point2> regular_polygon(double cx, double cy, double radius, int segments,
                                           double phase_radians = 0.0) {
  std::vector<Point2> p;
  for (int i = 0; i < segments; ++i) {
    const double a = phase_radians + 2.0 * M_PI * i / segments;
    p.push_back({cx + radius * std::cos(a), cy + radius * std::sin(a)});
  }
  return p;
}

// Faceted cylinder along z: 2 closed curves, 3 patches (top 0, bottom 1, side 2).
inline AnalyticShape cylinder_shape(double cx, double cy, double radius, double z0, double z1, int segments) {
  return prism_shape(regular_polygon(cx, cy, radius, segments), {}, z0, z1);
}

// p -> rotation * p + translation.
inline AnalyticShape transformed_shape(AnalyticShape s, const Eigen::Matrix3d& rotation, const Vec3& translation) {
  for (auto& v : s.surface.vertices) v = rotation * v + translation;
  return s;
}

// Disjoint union (no intersection test); b's ids follow a's.
inline AnalyticShape merged_shape(const AnalyticShape& a, const AnalyticShape& b) {
  AnalyticShape s = a;
  const int nv = static_cast<int>(a.surface.vertices.size());
  const int nj = static_cast<int>(a.features.junctions.size());
  const int nc = static_cast<int>(a.features.curves.size());
  const int np = a.features.patch_count;
  s.surface.vertices.insert(s.surface.vertices.end(), b.surface.vertices.begin(), b.surface.vertices.end());
  for (auto t : b.surface.triangles) s.surface.triangles.push_back({t[0] + nv, t[1] + nv, t[2] + nv});
  for (int p : b.features.patch_of_triangle) s.features.patch_of_triangle.push_back(p + np);
  for (auto c : b.features.curves) {
    for (int& v : c.vertices) v += nv;
    if (c.start_junction >= 0) c.start_junction += nj;
    if (c.end_junction >= 0) c.end_junction += nj;
    c.patch_left += np;
    c.patch_right += np;
    s.features.curves.push_back(c);
  }
  for (auto j : b.features.junctions) {
    j.vertex += nv;
    for (int& c : j.curves) c += nc;
    s.features.junctions.push_back(j);
  }
  s.features.patch_count = np + b.features.patch_count;
  return s;
}

// Every triangle flipped (an inner shell of a cavity); left and right patches swap.
inline AnalyticShape inverted_shape(AnalyticShape s) {
  for (auto& t : s.surface.triangles) std::swap(t[1], t[2]);
  for (auto& c : s.features.curves) std::swap(c.patch_left, c.patch_right);
  return s;
}

}  // namespace hf::test
