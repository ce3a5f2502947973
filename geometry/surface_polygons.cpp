// Polygon faces: fanned while reading, then the non-convex ones re-triangulated by ear clipping
// (a fan across a concave corner folds triangles over each other, a self-intersection the file
// does not have). Both give n - 2 triangles, so triangle ids stay where the fan put them.
#include <cmath>

#include "geometry/surface_io_detail.hpp"

namespace hf::detail {

namespace {

struct P2 {
  double u, v;
};

double cross(const P2& a, const P2& b, const P2& c) { return (b.u - a.u) * (c.v - a.v) - (b.v - a.v) * (c.u - a.u); }

// p inside or on triangle (a, b, c), which is counter-clockwise.
bool in_triangle(const P2& p, const P2& a, const P2& b, const P2& c) {
  return cross(a, b, p) >= 0 && cross(b, c, p) >= 0 && cross(c, a, p) >= 0;
}

// Triangulates one polygon into `out` (n - 2 triangles); false leaves the fan in place.
bool ear_clip(const SurfaceMesh& s, const int* ids, std::size_t n, std::vector<Triangle>& out) {
  Vec3 normal = Vec3::Zero();  // Newell's normal: robust for any simple polygon
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& a = s.vertices[static_cast<std::size_t>(ids[i])];
    const Vec3& b = s.vertices[static_cast<std::size_t>(ids[(i + 1) % n])];
    normal += Vec3((a.y() - b.y()) * (a.z() + b.z()), (a.z() - b.z()) * (a.x() + b.x()), (a.x() - b.x()) * (a.y() + b.y()));
  }
  if (!normal.allFinite() || normal.squaredNorm() == 0) return false;
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(normal[k]) > std::abs(normal[axis])) axis = k;
  // Drop `axis`; mirror when the normal points down it, so the polygon runs counter-clockwise.
  const int iu = (axis + 1) % 3, iv = (axis + 2) % 3;
  const bool mirror = normal[axis] < 0;
  std::vector<P2> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& q = s.vertices[static_cast<std::size_t>(ids[i])];
    p[i] = mirror ? P2{q[iv], q[iu]} : P2{q[iu], q[iv]};
  }
  bool convex = true;
  for (std::size_t i = 0; i < n && convex; ++i) convex = cross(p[i], p[(i + 1) % n], p[(i + 2) % n]) >= 0;
  if (convex) return false;  // the fan is right

  std::vector<std::size_t> ring(n);
  for (std::size_t i = 0; i < n; ++i) ring[i] = i;
  out.clear();
  std::size_t i = 0, since_last_ear = 0;
  while (ring.size() > 3) {
    const std::size_t m = ring.size();
    const std::size_t a = ring[(i + m - 1) % m], b = ring[i % m], c = ring[(i + 1) % m];
    bool ear = cross(p[a], p[b], p[c]) > 0;
    for (std::size_t k = 0; k < m && ear; ++k) {
      const std::size_t x = ring[k];
      if (x == a || x == b || x == c) continue;
      // Duplicate positions (a polygon touching itself) do not block an ear.
      const bool same = (p[x].u == p[a].u && p[x].v == p[a].v) || (p[x].u == p[b].u && p[x].v == p[b].v) ||
                        (p[x].u == p[c].u && p[x].v == p[c].v);
      ear = same || !in_triangle(p[x], p[a], p[b], p[c]);
    }
    if (ear) {
      out.push_back({ids[a], ids[b], ids[c]});
      ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(i % m));
      since_last_ear = 0;
      if (i >= ring.size()) i = 0;
    } else {
      i = (i + 1) % m;
      if (++since_last_ear > m) return false;  // self-intersecting outline: keep the fan
    }
  }
  out.push_back({ids[ring[0]], ids[ring[1]], ids[ring[2]]});
  return true;
}

}  // namespace

void add_polygon(const int* ids, std::size_t n, std::vector<Triangle>& tris, PolygonLog& log) {
  if (n > 3) {
    log.first_triangle.push_back(static_cast<int>(tris.size()));
    log.start.push_back(static_cast<int>(log.corners.size()));
    log.corners.insert(log.corners.end(), ids, ids + n);
  }
  fan_triangulate(ids, n, tris);
}

void retriangulate_concave(SurfaceMesh& s, const PolygonLog& log) {
  std::vector<Triangle> tris;
  const std::size_t polys = log.first_triangle.size();
  for (std::size_t k = 0; k < polys; ++k) {
    const std::size_t b = static_cast<std::size_t>(log.start[k]);
    const std::size_t e = k + 1 < polys ? static_cast<std::size_t>(log.start[k + 1]) : log.corners.size();
    if (!ear_clip(s, log.corners.data() + b, e - b, tris)) continue;
    std::copy(tris.begin(), tris.end(), s.triangles.begin() + log.first_triangle[k]);
  }
}

}  // namespace hf::detail
