#pragma once
// Tiny procedural closed surfaces with known tessellations, for the feature and domain tests
// (exact curve/patch counts depend on the tessellation, so these tests own theirs).
// Every surface is closed, manifold and outward-oriented (counter-clockwise seen from outside).
#include <array>
#include <cmath>
#include <map>
#include <vector>

#include "geometry/surface_mesh.hpp"

namespace hf::test::feature_shapes {

using P2 = std::array<double, 2>;

// Box [lo, hi], each face an n x n grid of quads split into two triangles.
inline SurfaceMesh grid_box(const Vec3& lo, const Vec3& hi, int n = 1) {
  SurfaceMesh s;
  std::map<std::array<int, 3>, int> ids;
  auto vid = [&](std::array<int, 3> ijk) {
    auto it = ids.find(ijk);
    if (it != ids.end()) return it->second;
    Vec3 p;
    for (int a = 0; a < 3; ++a) p[a] = lo[a] + (hi[a] - lo[a]) * ijk[a] / n;
    int id = static_cast<int>(s.vertices.size());
    s.vertices.push_back(p);
    ids.emplace(ijk, id);
    return id;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;  // (u, v, axis) is right-handed
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          auto at = [&](int di, int dj) {
            std::array<int, 3> ijk{};
            ijk[axis] = side * n;
            ijk[u] = i + di;
            ijk[v] = j + dj;
            return vid(ijk);
          };
          int a = at(0, 0), b = at(1, 0), c = at(1, 1), d = at(0, 1);
          if (side == 1) {  // normal +axis: u x v = axis
            s.triangles.push_back({a, b, c});
            s.triangles.push_back({a, c, d});
          } else {
            s.triangles.push_back({a, c, b});
            s.triangles.push_back({a, d, c});
          }
        }
    }
  return s;
}

// Ear clipping of a simple counter-clockwise polygon.
inline std::vector<std::array<int, 3>> triangulate_polygon(const std::vector<P2>& poly) {
  std::vector<int> idx(poly.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  auto cross = [&](int a, int b, int c) {
    return (poly[b][0] - poly[a][0]) * (poly[c][1] - poly[a][1]) - (poly[b][1] - poly[a][1]) * (poly[c][0] - poly[a][0]);
  };
  std::vector<std::array<int, 3>> out;
  while (idx.size() > 3) {
    bool clipped = false;
    for (size_t k = 0; k < idx.size() && !clipped; ++k) {
      int a = idx[(k + idx.size() - 1) % idx.size()], b = idx[k], c = idx[(k + 1) % idx.size()];
      if (cross(a, b, c) <= 0) continue;
      bool empty = true;
      for (int q : idx) {
        if (q == a || q == b || q == c) continue;
        if (cross(a, b, q) >= 0 && cross(b, c, q) >= 0 && cross(c, a, q) >= 0) empty = false;
      }
      if (!empty) continue;
      out.push_back({a, b, c});
      idx.erase(idx.begin() + static_cast<long>(k));
      clipped = true;
    }
    if (!clipped) break;  // not simple: give up (tests only use simple polygons)
  }
  if (idx.size() == 3) out.push_back({idx[0], idx[1], idx[2]});
  return out;
}

// Prism of a simple counter-clockwise polygon, z in [z0, z1]; side quads split in two.
inline SurfaceMesh extrusion(const std::vector<P2>& poly, double z0, double z1) {
  SurfaceMesh s;
  const int n = static_cast<int>(poly.size());
  for (const auto& p : poly) s.vertices.emplace_back(p[0], p[1], z0);
  for (const auto& p : poly) s.vertices.emplace_back(p[0], p[1], z1);
  for (const auto& t : triangulate_polygon(poly)) {
    s.triangles.push_back({t[0], t[2], t[1]});              // bottom, normal -z
    s.triangles.push_back({t[0] + n, t[1] + n, t[2] + n});  // top, normal +z
  }
  for (int i = 0; i < n; ++i) {
    int j = (i + 1) % n;
    s.triangles.push_back({i, j, j + n});
    s.triangles.push_back({i, j + n, i + n});
  }
  return s;
}

// Cylinder about z, radius r, z in [0, h], `segments` around; caps are fans around a centre vertex.
inline SurfaceMesh cylinder(double r, double h, int segments) {
  SurfaceMesh s;
  const double pi = 3.14159265358979323846;
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < segments; ++i)
      s.vertices.emplace_back(r * std::cos(2 * pi * i / segments), r * std::sin(2 * pi * i / segments), k * h);
  const int cb = static_cast<int>(s.vertices.size());
  s.vertices.emplace_back(0, 0, 0);
  s.vertices.emplace_back(0, 0, h);
  for (int i = 0; i < segments; ++i) {
    int j = (i + 1) % segments;
    s.triangles.push_back({i, j, j + segments});
    s.triangles.push_back({i, j + segments, i + segments});
    s.triangles.push_back({cb, j, i});
    s.triangles.push_back({cb + 1, i + segments, j + segments});
  }
  return s;
}

// Icosphere: 20 * 4^subdivisions triangles.
inline SurfaceMesh sphere(const Vec3& c, double r, int subdivisions) {
  SurfaceMesh s;
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Triangle> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                             {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<Triangle> g;
    for (const auto& tr : f) {
      int ab = midpoint(tr[0], tr[1]), bc = midpoint(tr[1], tr[2]), ca = midpoint(tr[2], tr[0]);
      g.push_back({tr[0], ab, ca});
      g.push_back({tr[1], bc, ab});
      g.push_back({tr[2], ca, bc});
      g.push_back({ab, bc, ca});
    }
    f = std::move(g);
  }
  for (auto& p : v) s.vertices.push_back(c + r * p);
  s.triangles = f;
  return s;
}

// Torus about z: major radius R, minor radius r.
inline SurfaceMesh torus(double R, double r, int major_segments, int minor_segments) {
  SurfaceMesh s;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < major_segments; ++i)
    for (int j = 0; j < minor_segments; ++j) {
      double u = 2 * pi * i / major_segments, w = 2 * pi * j / minor_segments;
      s.vertices.emplace_back((R + r * std::cos(w)) * std::cos(u), (R + r * std::cos(w)) * std::sin(u), r * std::sin(w));
    }
  auto id = [&](int i, int j) { return (i % major_segments) * minor_segments + (j % minor_segments); };
  for (int i = 0; i < major_segments; ++i)
    for (int j = 0; j < minor_segments; ++j) {
      int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      s.triangles.push_back({a, b, c});
      s.triangles.push_back({a, c, d});
    }
  return s;
}

// L-shaped polygon: [0,2]x[0,2] minus [1,2]x[1,2]; the reflex corner is (1, 1).
inline std::vector<P2> l_polygon() { return {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}; }

// Unit box with its vertical edge at (1, 1) chamfered by c: a pentagonal prism.
inline std::vector<P2> chamfered_square(double c) { return {{0, 0}, {1, 0}, {1, 1 - c}, {1 - c, 1}, {0, 1}}; }

}  // namespace hf::test::feature_shapes
