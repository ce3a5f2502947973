#pragma once
// Private to geometry/shapes*.cpp: polygon-with-holes triangulation (CGAL constrained Delaunay)
// and the re-triangulation of flat regions, templated on the kernel so booleans can run it on
// exact coordinates before rounding. Never include this from a public header.
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <deque>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "geometry/surface_mesh.hpp"

namespace hf::internal {

struct CdtFaceInfo {
  int nesting_level = -1;
  bool in_domain() const { return nesting_level % 2 == 1; }
};

template <class K>
struct PolygonCdt {
  using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, K>;
  using Fbb = CGAL::Triangulation_face_base_with_info_2<CdtFaceInfo, K>;
  using Fb = CGAL::Constrained_triangulation_face_base_2<K, Fbb>;
  using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
  using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::No_constraint_intersection_tag>;
};

// Flood fill: faces reachable from the infinite face without crossing a constraint are level 0,
// each constraint crossed adds one; odd levels are inside the polygon.
template <class Cdt>
void mark_domains(Cdt& cdt) {
  using Face_handle = typename Cdt::Face_handle;
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().nesting_level = -1;
  std::deque<Face_handle> border{cdt.infinite_face()};
  int level = 0;
  while (!border.empty()) {
    std::deque<Face_handle> next;
    while (!border.empty()) {
      Face_handle start = border.front();
      border.pop_front();
      if (start->info().nesting_level != -1) continue;
      std::deque<Face_handle> queue{start};
      start->info().nesting_level = level;
      while (!queue.empty()) {
        Face_handle f = queue.front();
        queue.pop_front();
        for (int i = 0; i < 3; ++i) {
          Face_handle n = f->neighbor(i);
          if (n->info().nesting_level != -1) continue;
          if (cdt.is_constrained(typename Cdt::Edge(f, i))) {
            next.push_back(n);
          } else {
            n->info().nesting_level = level;
            queue.push_back(n);
          }
        }
      }
    }
    border = std::move(next);
    ++level;
  }
}

// Triangles (ids into the concatenated loops, counter-clockwise) covering the polygon with holes
// bounded by `loops`. Returns false, with the reason, for a repeated point or crossing edges.
template <class K>
bool triangulate_loops(const std::vector<std::vector<typename K::Point_2>>& loops, std::vector<Triangle>& out,
                       std::string& why) {
  using Cdt = typename PolygonCdt<K>::Cdt;
  Cdt cdt;
  int id = 0;
  for (size_t l = 0; l < loops.size(); ++l) {
    std::vector<typename Cdt::Vertex_handle> handles;
    for (const auto& p : loops[l]) {
      const size_t before = cdt.number_of_vertices();
      auto v = cdt.insert(p);
      if (cdt.number_of_vertices() == before) {
        why = "repeated vertex in loop " + std::to_string(l);
        return false;
      }
      v->info() = id++;
      handles.push_back(v);
    }
    try {
      for (size_t i = 0; i < handles.size(); ++i) cdt.insert_constraint(handles[i], handles[(i + 1) % handles.size()]);
    } catch (const typename Cdt::Intersection_of_constraints_exception&) {
      why = "edges intersect (loop " + std::to_string(l) + ")";
      return false;
    }
  }
  mark_domains(cdt);
  out.clear();
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f)
    if (f->info().in_domain()) out.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
  return true;
}

// Re-triangulates every maximal edge-connected set of exactly coplanar, equally facing triangles
// by a constrained Delaunay triangulation of its boundary. Vertices inside a region, and vertices on
// the straight boundary between exactly two regions, are dropped (no longer referenced); every
// other vertex stays where it is. A region that is not a polygon with holes, or whose triangulation
// does not cover exactly its area, keeps its triangles and pins its vertices. Throws nothing;
// returns false if the input is not an oriented manifold (then `triangles` is unchanged).
template <class K>
bool retriangulate_flat_regions(const std::vector<typename K::Point_3>& pts, std::vector<Triangle>& triangles) {
  using Vector_3 = typename K::Vector_3;
  using FT = typename K::FT;
  const long long n = static_cast<long long>(pts.size());
  std::unordered_map<long long, int> by_edge;
  for (size_t i = 0; i < triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const Triangle& t = triangles[i];
      if (!by_edge.emplace(t[k] * n + t[(k + 1) % 3], static_cast<int>(i)).second) return false;
    }
  auto normal_of = [&](const Triangle& t) {
    return CGAL::cross_product(pts[t[1]] - pts[t[0]], pts[t[2]] - pts[t[0]]);
  };

  struct Region {
    std::vector<int> triangles;
    std::map<int, int> next, prev;  // boundary, region on the left
    Vector_3 normal;
    bool fixed = false;  // keeps its input triangles
  };
  std::vector<int> region_of(triangles.size(), -1);
  std::vector<Region> regions;
  for (size_t seed = 0; seed < triangles.size(); ++seed) {
    if (region_of[seed] != -1) continue;
    const int id = static_cast<int>(regions.size());
    Region r;
    const Triangle& st = triangles[seed];
    r.normal = normal_of(st);
    region_of[seed] = id;
    r.triangles = {static_cast<int>(seed)};
    if (CGAL::collinear(pts[st[0]], pts[st[1]], pts[st[2]])) {
      r.fixed = true;  // degenerate: no plane to grow in
    } else {
      std::vector<int> stack{static_cast<int>(seed)};
      while (!stack.empty()) {
        const Triangle t = triangles[stack.back()];
        stack.pop_back();
        for (int k = 0; k < 3; ++k) {
          auto it = by_edge.find(t[(k + 1) % 3] * n + t[k]);  // the neighbour holds the reverse edge
          if (it == by_edge.end() || region_of[it->second] != -1) continue;
          const Triangle& u = triangles[it->second];
          bool coplanar = true;
          for (int v : u) coplanar = coplanar && CGAL::coplanar(pts[st[0]], pts[st[1]], pts[st[2]], pts[v]);
          if (!coplanar || CGAL::collinear(pts[u[0]], pts[u[1]], pts[u[2]]) ||
              CGAL::sign(normal_of(u) * r.normal) != CGAL::POSITIVE)
            continue;
          region_of[it->second] = id;
          r.triangles.push_back(it->second);
          stack.push_back(it->second);
        }
      }
    }
    for (int t : r.triangles)
      for (int k = 0; k < 3; ++k) {
        const int a = triangles[t][k], b = triangles[t][(k + 1) % 3];
        auto it = by_edge.find(b * n + a);
        if (it != by_edge.end() && region_of[it->second] == id) continue;
        // Two boundary successors at one vertex: the region touches itself there.
        if (!r.next.emplace(a, b).second || !r.prev.emplace(b, a).second) r.fixed = true;
      }
    if (r.triangles.size() < 2) r.fixed = true;
    regions.push_back(std::move(r));
  }

  std::vector<std::vector<int>> regions_of_vertex(pts.size());
  for (size_t t = 0; t < triangles.size(); ++t)
    for (int v : triangles[t]) {
      auto& list = regions_of_vertex[v];
      if (std::find(list.begin(), list.end(), region_of[t]) == list.end()) list.push_back(region_of[t]);
    }
  std::vector<bool> pinned(pts.size(), false);
  auto pin_region = [&](const Region& r) {
    for (int t : r.triangles)
      for (int v : triangles[t]) pinned[v] = true;
  };
  // On the boundary of exactly two free regions that share both boundary edges at v, straight.
  auto removable = [&](int v) {
    const auto& list = regions_of_vertex[v];
    if (pinned[v] || list.size() != 2) return false;
    const Region &r0 = regions[list[0]], &r1 = regions[list[1]];
    if (r0.fixed || r1.fixed) return false;
    auto n0 = r0.next.find(v), p0 = r0.prev.find(v), n1 = r1.next.find(v), p1 = r1.prev.find(v);
    if (n0 == r0.next.end() || p0 == r0.prev.end() || n1 == r1.next.end() || p1 == r1.prev.end()) return false;
    if (n0->second != p1->second || p0->second != n1->second) return false;
    return CGAL::collinear(pts[p0->second], pts[v], pts[n0->second]) &&
           CGAL::collinear_are_strictly_ordered_along_line(pts[p0->second], pts[v], pts[n0->second]);
  };

  // A failing region becomes fixed and pins its vertices, which may change its neighbours'
  // loops, so repeat until every free region triangulates.
  std::vector<std::vector<Triangle>> result_of(regions.size());
  for (const Region& r : regions)
    if (r.fixed) pin_region(r);
  for (bool again = true; again;) {
    again = false;
    for (size_t ri = 0; ri < regions.size(); ++ri) {
      Region& r = regions[ri];
      if (r.fixed) continue;
      std::vector<std::vector<int>> loops;
      std::map<int, bool> visited;
      bool ok = true;
      for (const auto& entry : r.next) {
        if (visited[entry.first]) continue;
        std::vector<int> loop;
        for (int v = entry.first; !visited[v]; v = r.next.at(v)) {
          visited[v] = true;
          if (!removable(v)) loop.push_back(v);
        }
        if (loop.size() < 3) ok = false;
        loops.push_back(std::move(loop));
      }
      // Project along the dominant normal axis, keeping counter-clockwise = outward.
      int axis = 0;
      for (int i = 1; i < 3; ++i)
        if (CGAL::abs(r.normal[i]) > CGAL::abs(r.normal[axis])) axis = i;
      int iu = (axis + 1) % 3, iv = (axis + 2) % 3;
      if (CGAL::sign(r.normal[axis]) == CGAL::NEGATIVE) std::swap(iu, iv);
      auto project = [&](int v) { return typename K::Point_2(pts[v][iu], pts[v][iv]); };
      std::vector<std::vector<typename K::Point_2>> loops2;
      std::vector<int> ids;
      for (const auto& loop : loops) {
        loops2.emplace_back();
        for (int v : loop) {
          loops2.back().push_back(project(v));
          ids.push_back(v);
        }
      }
      std::vector<Triangle> tris;
      std::string why;
      ok = ok && triangulate_loops<K>(loops2, tris, why);
      if (ok) {
        // Same projected area, every boundary vertex used, and V + 2 holes - 2 triangles (none inside).
        auto area2 = [&](int a, int b, int c) { return CGAL::area(project(a), project(b), project(c)); };
        FT old_area = 0, new_area = 0;
        for (int t : r.triangles) old_area += area2(triangles[t][0], triangles[t][1], triangles[t][2]);
        std::vector<bool> used(ids.size(), false);
        for (auto& t : tris) {
          for (int& v : t) {
            used[v] = true;
            v = ids[v];
          }
          new_area += area2(t[0], t[1], t[2]);
        }
        ok = tris.size() + 4 == ids.size() + 2 * loops.size() &&
             std::count(used.begin(), used.end(), false) == 0 &&
             CGAL::abs(new_area - old_area) <= FT(1e-9) * CGAL::abs(old_area);
      }
      if (ok) {
        result_of[ri] = std::move(tris);
      } else {
        r.fixed = true;
        pin_region(r);
        again = true;
      }
    }
  }
  std::vector<Triangle> out;
  for (size_t ri = 0; ri < regions.size(); ++ri) {
    if (regions[ri].fixed) {
      for (int t : regions[ri].triangles) out.push_back(triangles[t]);
    } else {
      out.insert(out.end(), result_of[ri].begin(), result_of[ri].end());
    }
  }
  triangles = std::move(out);
  return true;
}

// Keeps only the vertices some triangle uses, renumbered in order of first use.
template <class P>
void drop_unused_vertices(std::vector<P>& pts, std::vector<Triangle>& triangles) {
  std::vector<int> remap(pts.size(), -1);
  std::vector<P> kept;
  for (auto& t : triangles)
    for (int& v : t) {
      if (remap[v] < 0) {
        remap[v] = static_cast<int>(kept.size());
        kept.push_back(pts[v]);
      }
      v = remap[v];
    }
  pts = std::move(kept);
}

}  // namespace hf::internal
