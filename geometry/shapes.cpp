// Procedural primitives. Every generator returns a closed, manifold, outward-oriented surface
// (triangles counter-clockwise seen from outside).
#include "geometry/shapes.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "geometry/internal/shapes_cdt.hpp"
#include "src/common/errors.hpp"
#include "src/common/text.hpp"

namespace hf::shapes {
namespace {

constexpr double kPi = 3.14159265358979323846;

void require_positive(const char* option, double value) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw OptionError(option, "must be a positive finite number, got " + fmt(value));
}

void require_at_least(const char* option, int value, int minimum) {
  if (value < minimum)
    throw OptionError(option, "must be at least " + std::to_string(minimum) + ", got " + std::to_string(value));
}

// Exact cos/sin at multiples of 90 degrees, so the vertices a symmetry plane cuts through lie
// exactly on it (std::cos(pi/2) is 6e-17, not 0).
std::pair<double, double> cos_sin_of_step(int step, int steps) {
  if ((4 * step) % steps == 0) {
    switch (((4 * step) / steps) % 4) {
      case 0: return {1.0, 0.0};
      case 1: return {0.0, 1.0};
      case 2: return {-1.0, 0.0};
      default: return {0.0, -1.0};
    }
  }
  const double a = 2.0 * kPi * step / steps;
  return {std::cos(a), std::sin(a)};
}

double signed_area(const std::vector<Point2>& loop) {
  double a = 0.0;
  for (size_t i = 0; i < loop.size(); ++i) {
    const Point2& p = loop[i];
    const Point2& q = loop[(i + 1) % loop.size()];
    a += p[0] * q[1] - q[0] * p[1];
  }
  return 0.5 * a;
}

using K = CGAL::Exact_predicates_inexact_constructions_kernel;

// Right-handed frame (u, v) perpendicular to unit axis a: u is the next coordinate axis after a's
// dominant one, made perpendicular (x -> y, y -> z, z -> x), so an axis along z starts at +x.
std::pair<Vec3, Vec3> perpendicular_frame(const Vec3& a) {
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(a[i]) > std::abs(a[k])) k = i;
  Vec3 e = Vec3::Zero();
  e[(k + 1) % 3] = 1.0;
  Vec3 u = (e - e.dot(a) * a).normalized();
  Vec3 v = a.cross(u);
  return {u, v};
}

}  // namespace

SurfaceMesh retriangulated_flat_regions(const SurfaceMesh& s) {
  std::vector<K::Point_3> pts;
  pts.reserve(s.vertices.size());
  for (const Vec3& v : s.vertices) pts.emplace_back(v.x(), v.y(), v.z());
  std::vector<Triangle> tris = s.triangles;
  if (!internal::retriangulate_flat_regions<K>(pts, tris))
    throw InputError(s.source, "surface is not an oriented manifold (a directed edge is used twice)");
  internal::drop_unused_vertices(pts, tris);
  SurfaceMesh out;
  out.source = s.source;
  for (const auto& p : pts) out.vertices.emplace_back(p.x(), p.y(), p.z());
  out.triangles = std::move(tris);
  return out;
}

SurfaceMesh box(const Vec3& lo, const Vec3& hi) {
  if (!(hi.array() > lo.array()).all())
    throw OptionError("box", "hi must exceed lo in x, y and z");
  SurfaceMesh s;
  for (int i = 0; i < 8; ++i)
    s.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
  // Vertex i has bit 0 = x, bit 1 = y, bit 2 = z; each face as two counter-clockwise triangles.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    s.triangles.push_back({q[0], q[1], q[2]});
    s.triangles.push_back({q[0], q[2], q[3]});
  }
  return s;
}

SurfaceMesh cylinder(const Vec3& base_centre, const Vec3& axis, double radius, int segments) {
  require_positive("cylinder.radius", radius);
  require_positive("cylinder.axis length", axis.norm());
  require_at_least("cylinder.segments", segments, 3);
  const Vec3 a = axis.normalized();
  const auto [u, v] = perpendicular_frame(a);
  SurfaceMesh s;
  const int n = segments;
  for (int layer = 0; layer < 2; ++layer) {
    const Vec3 c = base_centre + (layer == 0 ? Vec3::Zero() : axis);
    for (int i = 0; i < n; ++i) {
      const auto [cs, sn] = cos_sin_of_step(i, n);
      s.vertices.push_back(c + radius * (cs * u + sn * v));
    }
  }
  const int bottom_centre = 2 * n, top_centre = 2 * n + 1;
  s.vertices.push_back(base_centre);
  s.vertices.push_back(base_centre + axis);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    s.triangles.push_back({i, j, n + j});
    s.triangles.push_back({i, n + j, n + i});
    s.triangles.push_back({bottom_centre, j, i});
    s.triangles.push_back({top_centre, n + i, n + j});
  }
  return s;
}

SurfaceMesh sphere(const Vec3& centre, double radius, int subdivisions) {
  require_positive("sphere.radius", radius);
  require_at_least("sphere.subdivisions", subdivisions, 0);
  if (subdivisions > 8) throw OptionError("sphere.subdivisions", "at most 8 (1.3 M triangles)");
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> p = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& q : p) q.normalize();
  std::vector<Triangle> tris = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      p.push_back((p[a] + p[b]).normalized());
      const int id = static_cast<int>(p.size()) - 1;
      midpoint.emplace(key, id);
      return id;
    };
    std::vector<Triangle> next;
    next.reserve(tris.size() * 4);
    for (const auto& tr : tris) {
      const int ab = mid(tr[0], tr[1]), bc = mid(tr[1], tr[2]), ca = mid(tr[2], tr[0]);
      next.push_back({tr[0], ab, ca});
      next.push_back({tr[1], bc, ab});
      next.push_back({tr[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    tris = std::move(next);
  }
  SurfaceMesh s;
  s.vertices.reserve(p.size());
  for (const auto& q : p) s.vertices.push_back(centre + radius * q);
  s.triangles = std::move(tris);
  return s;
}

SurfaceMesh torus(const Vec3& centre, double major_radius, double minor_radius, int major_segments,
                  int minor_segments) {
  require_positive("torus.major_radius", major_radius);
  require_positive("torus.minor_radius", minor_radius);
  if (!(minor_radius < major_radius))
    throw OptionError("torus.minor_radius", "must be smaller than major_radius (else the torus self-intersects)");
  require_at_least("torus.major_segments", major_segments, 3);
  require_at_least("torus.minor_segments", minor_segments, 3);
  SurfaceMesh s;
  const int n = major_segments, m = minor_segments;
  for (int i = 0; i < n; ++i) {
    const auto [ct, st] = cos_sin_of_step(i, n);
    for (int j = 0; j < m; ++j) {
      const auto [cp, sp] = cos_sin_of_step(j, m);
      const double r = major_radius + minor_radius * cp;
      s.vertices.push_back(centre + Vec3(r * ct, r * st, minor_radius * sp));
    }
  }
  auto id = [&](int i, int j) { return (i % n) * m + (j % m); };
  // d/dtheta x d/dphi points outward, so (i,j) -> (i+1,j) -> (i+1,j+1) is counter-clockwise.
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return s;
}

SurfaceMesh extrusion(const std::vector<Point2>& outer, const std::vector<std::vector<Point2>>& holes, double z0,
                      double z1) {
  if (!(z1 > z0)) throw OptionError("extrusion.z1", "must exceed z0");
  require_at_least("extrusion.outer (vertex count)", static_cast<int>(outer.size()), 3);
  // Outer loop counter-clockwise, holes clockwise: the solid is then left of every loop edge.
  std::vector<std::vector<Point2>> loops;
  loops.push_back(outer);
  if (signed_area(loops.back()) < 0.0) std::reverse(loops.back().begin(), loops.back().end());
  for (const auto& h : holes) {
    require_at_least("extrusion.hole (vertex count)", static_cast<int>(h.size()), 3);
    loops.push_back(h);
    if (signed_area(loops.back()) > 0.0) std::reverse(loops.back().begin(), loops.back().end());
  }
  std::vector<std::vector<K::Point_2>> loops2;
  for (const auto& l : loops) {
    loops2.emplace_back();
    for (const Point2& p : l) loops2.back().emplace_back(p[0], p[1]);
  }
  std::vector<Triangle> cap;
  std::string why;
  if (!internal::triangulate_loops<K>(loops2, cap, why))
    throw InputError("", "extrusion polygon is not simple: " + why, "", "pass a simple outer polygon with disjoint holes inside it");

  SurfaceMesh s;
  int total = 0;
  for (const auto& l : loops) total += static_cast<int>(l.size());
  for (double z : {z0, z1})
    for (const auto& l : loops)
      for (const Point2& p : l) s.vertices.emplace_back(p[0], p[1], z);
  // Every polygon vertex must be a cap corner (else a vertex lies on a foreign edge: not simple).
  std::vector<bool> used(total, false);
  for (const auto& t : cap)
    for (int v : t) used[v] = true;
  double cap_area = 0.0;
  for (const auto& t : cap) {
    const Vec3& a = s.vertices[t[0]];
    cap_area += 0.5 * (s.vertices[t[1]] - a).cross(s.vertices[t[2]] - a).z();
  }
  double area = 0.0;
  for (const auto& l : loops) area += signed_area(l);
  if (std::count(used.begin(), used.end(), false) > 0 || cap.empty() || area <= 0.0 ||
      std::abs(cap_area - area) > 1e-9 * std::abs(area))
    throw InputError("", "extrusion polygon is not simple, or a hole is not strictly inside it",
                     "outer loop with " + std::to_string(outer.size()) + " points, " +
                         std::to_string(holes.size()) + " holes");
  for (const auto& t : cap) {
    s.triangles.push_back({t[0], t[2], t[1]});                  // bottom, facing -z
    s.triangles.push_back({t[0] + total, t[1] + total, t[2] + total});  // top, facing +z
  }
  int offset = 0;
  for (const auto& l : loops) {
    const int n = static_cast<int>(l.size());
    for (int i = 0; i < n; ++i) {
      const int a = offset + i, b = offset + (i + 1) % n;
      s.triangles.push_back({a, b, b + total});
      s.triangles.push_back({a, b + total, a + total});
    }
    offset += n;
  }
  return s;
}

SurfaceMesh revolved(const std::vector<Point2>& profile_in, int segments) {
  require_at_least("revolved.segments", segments, 3);
  require_at_least("revolved.profile (point count)", static_cast<int>(profile_in.size()), 3);
  std::vector<Point2> profile = profile_in;
  const size_t last = profile.size() - 1;
  if (profile.front()[0] != 0.0 || profile.back()[0] != 0.0)
    throw OptionError("revolved.profile", "must start and end on the axis (r = 0)");
  for (size_t k = 1; k < last; ++k)
    if (!(profile[k][0] > 0.0))
      throw OptionError("revolved.profile", "inner point " + std::to_string(k) + " must have r > 0");
  // Counter-clockwise in (r, z) makes d/dtheta x d/dprofile point outward.
  if (signed_area(profile) < 0.0) std::reverse(profile.begin(), profile.end());
  if (signed_area(profile) == 0.0) throw OptionError("revolved.profile", "encloses no area");

  SurfaceMesh s;
  const int n = segments;
  const int rings = static_cast<int>(last) - 1;  // inner points, one ring each
  for (int k = 1; k <= rings; ++k)
    for (int i = 0; i < n; ++i) {
      const auto [c, sn] = cos_sin_of_step(i, n);
      s.vertices.emplace_back(profile[k][0] * c, profile[k][0] * sn, profile[k][1]);
    }
  const int first_pole = rings * n, last_pole = rings * n + 1;
  s.vertices.emplace_back(0.0, 0.0, profile.front()[1]);
  s.vertices.emplace_back(0.0, 0.0, profile.back()[1]);
  auto id = [&](int ring, int i) { return (ring - 1) * n + (i % n); };
  for (int i = 0; i < n; ++i) {
    s.triangles.push_back({first_pole, id(1, i + 1), id(1, i)});
    for (int k = 1; k < rings; ++k) {
      s.triangles.push_back({id(k, i), id(k, i + 1), id(k + 1, i + 1)});
      s.triangles.push_back({id(k, i), id(k + 1, i + 1), id(k + 1, i)});
    }
    s.triangles.push_back({id(rings, i), id(rings, i + 1), last_pole});
  }
  return s;
}

SurfaceMesh transformed(const SurfaceMesh& s, const Eigen::Matrix3d& rotation, const Vec3& translation) {
  SurfaceMesh out = s;
  for (auto& v : out.vertices) v = rotation * v + translation;
  // A reflection would turn the surface inside out; keep it outward.
  if (rotation.determinant() < 0.0)
    for (auto& t : out.triangles) std::swap(t[1], t[2]);
  return out;
}

SurfaceMesh merged(const SurfaceMesh& a, const SurfaceMesh& b) {
  SurfaceMesh out = a;
  const int offset = static_cast<int>(a.vertices.size());
  out.vertices.insert(out.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const auto& t : b.triangles) out.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  return out;
}

SurfaceMesh inverted(const SurfaceMesh& s) {
  SurfaceMesh out = s;
  for (auto& t : out.triangles) std::swap(t[1], t[2]);
  return out;
}

}  // namespace hf::shapes
