// Surface checks and topology. Edges are found by bucketing half-edges under their lower vertex id
// (a counting sort, O(n)), so the whole check is linear apart from the self-intersection test.
#include "geometry/surface_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "geometry/surface_check_detail.hpp"
#include "src/common/errors.hpp"

namespace hf {

namespace {

constexpr DefectKind kAllKinds[] = {
    DefectKind::empty_mesh,           DefectKind::invalid_vertex_ids,      DefectKind::non_finite_coordinates,
    DefectKind::degenerate_triangles, DefectKind::duplicate_triangles,     DefectKind::open_boundary_edges,
    DefectKind::non_manifold_edges,   DefectKind::non_manifold_vertices,   DefectKind::inconsistent_orientation,
    DefectKind::self_intersections,   DefectKind::inverted_orientation,    DefectKind::unused_vertices};

const char* describe(DefectKind kind) {
  switch (kind) {
    case DefectKind::empty_mesh: return "the surface has no triangles";
    case DefectKind::invalid_vertex_ids: return "triangles referencing missing vertices";
    case DefectKind::non_finite_coordinates:
      return "vertices with NaN or infinite coordinates, or beyond +-1e100 (volumes and areas would overflow)";
    case DefectKind::degenerate_triangles: return "zero-area (degenerate) triangles";
    case DefectKind::duplicate_triangles: return "duplicate triangles";
    case DefectKind::open_boundary_edges: return "open boundary edges (edges of one triangle: holes)";
    case DefectKind::non_manifold_edges: return "non-manifold edges (edges of three or more triangles)";
    case DefectKind::non_manifold_vertices: return "non-manifold vertices (separate fans touching)";
    case DefectKind::inconsistent_orientation: return "inconsistently oriented edges (repeated half-edges)";
    case DefectKind::self_intersections: return "self-intersecting triangle pairs";
    case DefectKind::inverted_orientation: return "closed shells facing the wrong way";
    case DefectKind::unused_vertices: return "vertices used by no triangle";
  }
  return "?";
}

const char* hint_for(DefectKind kind) {
  switch (kind) {
    case DefectKind::empty_mesh: return "check that the file holds a triangle surface";
    case DefectKind::invalid_vertex_ids: return "the surface data is corrupt";
    case DefectKind::non_finite_coordinates: return "the file is corrupt or was exported with invalid values";
    case DefectKind::degenerate_triangles: return "remove zero-area triangles (e.g. collapse short edges) before meshing";
    case DefectKind::duplicate_triangles: return "remove the duplicate triangles (is this a volume mesh's faces?)";
    case DefectKind::open_boundary_edges:
      return "close the holes; if corners differ only by float noise, weld them with --weld-tolerance WORLD";
    case DefectKind::non_manifold_edges: return "separate the bodies that share the edge, or merge them into one";
    case DefectKind::non_manifold_vertices:
      return "separate the bodies touching at the vertex; if corners differ by float noise, weld with a tolerance";
    case DefectKind::inconsistent_orientation: return "re-orient the triangles consistently (all normals outward)";
    case DefectKind::self_intersections: return "repair the intersections (boolean union of overlapping bodies)";
    case DefectKind::inverted_orientation: return "";
    case DefectKind::unused_vertices: return "";
  }
  return "";
}

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int find(int x) {
    while (parent_[static_cast<std::size_t>(x)] != x) {
      int& p = parent_[static_cast<std::size_t>(x)];
      p = parent_[static_cast<std::size_t>(p)];
      x = p;
    }
    return x;
  }
  // The smaller id becomes the root, so roots do not depend on the order of unions.
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent_[static_cast<std::size_t>(b)] = a; else parent_[static_cast<std::size_t>(a)] = b;
  }

 private:
  std::vector<int> parent_;
};

struct HalfEdge {
  int other;    // the higher vertex id of the edge
  int tri;      // triangle using it
  bool upward;  // traversed from the lower id to the higher
  bool operator<(const HalfEdge& o) const {
    if (other != o.other) return other < o.other;
    if (tri != o.tri) return tri < o.tri;
    return upward < o.upward;
  }
};

// Half-edges bucketed by lower vertex id, each bucket sorted: one edge = one run of equal `other`.
struct EdgeTable {
  std::vector<int> start;  // nv + 1
  std::vector<HalfEdge> entries;

  template <class Fn>
  void for_each_edge(Fn&& fn) const {
    const int nv = static_cast<int>(start.size()) - 1;
    for (int lo = 0; lo < nv; ++lo) {
      const HalfEdge* b = entries.data() + start[static_cast<std::size_t>(lo)];
      const HalfEdge* e = entries.data() + start[static_cast<std::size_t>(lo) + 1];
      while (b != e) {
        const HalfEdge* r = b;
        while (r != e && r->other == b->other) ++r;
        fn(lo, b->other, b, r);
        b = r;
      }
    }
  }
};

// Triangles that take part in topology: valid, pairwise distinct vertex ids.
std::vector<char> topological_mask(const SurfaceMesh& s) {
  const std::size_t nv = s.vertices.size();
  std::vector<char> ok(s.triangles.size(), 0);
  for (std::size_t i = 0; i < s.triangles.size(); ++i) {
    const Triangle& t = s.triangles[i];
    bool valid = true;
    for (int id : t) valid = valid && id >= 0 && static_cast<std::size_t>(id) < nv;
    ok[i] = valid && t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
  }
  return ok;
}

EdgeTable build_edges(const SurfaceMesh& s, const std::vector<char>& topo) {
  EdgeTable et;
  const std::size_t nv = s.vertices.size();
  et.start.assign(nv + 1, 0);
  for (std::size_t i = 0; i < s.triangles.size(); ++i) {
    if (!topo[i]) continue;
    const Triangle& t = s.triangles[i];
    for (int k = 0; k < 3; ++k) ++et.start[static_cast<std::size_t>(std::min(t[k], t[(k + 1) % 3])) + 1];
  }
  for (std::size_t v = 0; v < nv; ++v) et.start[v + 1] += et.start[v];
  et.entries.resize(static_cast<std::size_t>(et.start[nv]));
  std::vector<int> fill(et.start.begin(), et.start.end() - 1);
  for (std::size_t i = 0; i < s.triangles.size(); ++i) {
    if (!topo[i]) continue;
    const Triangle& t = s.triangles[i];
    for (int k = 0; k < 3; ++k) {
      int a = t[k], b = t[(k + 1) % 3];
      int lo = std::min(a, b);
      et.entries[static_cast<std::size_t>(fill[static_cast<std::size_t>(lo)]++)] = {std::max(a, b), static_cast<int>(i), a < b};
    }
  }
  for (std::size_t v = 0; v < nv; ++v)
    std::sort(et.entries.begin() + et.start[v], et.entries.begin() + et.start[v + 1]);
  return et;
}

Vec3 centroid(const SurfaceMesh& s, int tri) {
  const Triangle& t = s.triangles[static_cast<std::size_t>(tri)];
  Vec3 c = Vec3::Zero();
  for (int id : t)
    if (id >= 0 && static_cast<std::size_t>(id) < s.vertices.size()) c += s.vertices[static_cast<std::size_t>(id)];
  return c / 3.0;
}

int corner_of(const Triangle& t, int v) { return t[0] == v ? 0 : t[1] == v ? 1 : 2; }

// Solid angle subtended by triangle (a, b, c) at the origin (van Oosterom and Strackee).
double solid_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  double la = a.norm(), lb = b.norm(), lc = c.norm();
  double num = a.dot(b.cross(c));
  double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2.0 * std::atan2(num, den);
}

struct Analysis {
  std::vector<char> topo;
  EdgeTable edges;
  SurfaceTopology topology;
};

// Shells, their counts, closedness, volumes and nesting.
void compute_topology(const SurfaceMesh& s, Analysis& an) {
  const std::size_t nt = s.triangles.size();
  SurfaceTopology& tp = an.topology;
  UnionFind uf(nt);
  an.edges.for_each_edge([&](int, int, const HalfEdge* b, const HalfEdge* e) {
    for (const HalfEdge* h = b + 1; h != e; ++h) uf.unite(b->tri, h->tri);
  });
  // Shells numbered by their lowest triangle id.
  tp.shell_of_triangle.assign(nt, -1);
  std::vector<int> shell_of_root(nt, -1);
  for (std::size_t i = 0; i < nt; ++i) {
    if (!an.topo[i]) continue;
    int r = uf.find(static_cast<int>(i));
    int& sh = shell_of_root[static_cast<std::size_t>(r)];
    if (sh < 0) {
      sh = static_cast<int>(tp.shells.size());
      tp.shells.emplace_back();
      tp.shells.back().first_triangle = static_cast<int>(i);
    }
    tp.shell_of_triangle[i] = sh;
  }
  const std::size_t ns = tp.shells.size();
  std::vector<char> bad_edge(ns, 0);
  an.edges.for_each_edge([&](int, int, const HalfEdge* b, const HalfEdge* e) {
    int sh = tp.shell_of_triangle[static_cast<std::size_t>(b->tri)];
    ++tp.shells[static_cast<std::size_t>(sh)].edges;
    if (e - b != 2 || b[0].upward == b[1].upward) bad_edge[static_cast<std::size_t>(sh)] = 1;
  });
  // Triangles grouped by shell, then distinct vertices per shell by stamping.
  std::vector<int> order(nt);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return tp.shell_of_triangle[static_cast<std::size_t>(a)] < tp.shell_of_triangle[static_cast<std::size_t>(b)];
  });
  std::vector<int> stamp(s.vertices.size(), -1);
  std::vector<char> finite(ns, 1);
  for (int i : order) {
    int sh = tp.shell_of_triangle[static_cast<std::size_t>(i)];
    if (sh < 0) continue;
    ShellTopology& st = tp.shells[static_cast<std::size_t>(sh)];
    ++st.triangles;
    for (int v : s.triangles[static_cast<std::size_t>(i)]) {
      const Vec3& p = s.vertices[static_cast<std::size_t>(v)];
      if (!p.allFinite() || p.cwiseAbs().maxCoeff() > 1e100) finite[static_cast<std::size_t>(sh)] = 0; else st.bounds.extend(p);
      if (stamp[static_cast<std::size_t>(v)] != sh) {
        stamp[static_cast<std::size_t>(v)] = sh;
        ++st.vertices;
      }
    }
  }
  for (std::size_t k = 0; k < ns; ++k) {
    ShellTopology& st = tp.shells[k];
    st.euler_characteristic = st.vertices - st.edges + st.triangles;
    st.closed = !bad_edge[k];
    st.genus = st.closed ? (2 - st.euler_characteristic) / 2 : -1;
  }
  // Volumes of closed, finite shells, about each shell's box centre for accuracy.
  std::vector<Vec3> centre(ns);
  for (std::size_t k = 0; k < ns; ++k) centre[k] = tp.shells[k].bounds.centre();
  std::vector<double> vol6(ns, 0.0);
  for (std::size_t i = 0; i < nt; ++i) {
    int sh = tp.shell_of_triangle[i];
    if (sh < 0 || !tp.shells[static_cast<std::size_t>(sh)].closed || !finite[static_cast<std::size_t>(sh)]) continue;
    const Triangle& t = s.triangles[i];
    const Vec3& o = centre[static_cast<std::size_t>(sh)];
    Vec3 a = s.vertices[static_cast<std::size_t>(t[0])] - o, b = s.vertices[static_cast<std::size_t>(t[1])] - o,
         c = s.vertices[static_cast<std::size_t>(t[2])] - o;
    vol6[static_cast<std::size_t>(sh)] += a.dot(b.cross(c));
  }
  std::vector<int> candidates;
  for (std::size_t k = 0; k < ns; ++k) {
    ShellTopology& st = tp.shells[k];
    if (st.closed && finite[k]) {
      st.signed_volume = vol6[k] / 6.0;
      candidates.push_back(static_cast<int>(k));
    }
  }
  // Nesting: shell A is inside closed shell B if a point of A has winding number +-1 about B.
  // The point is the centroid of A's largest triangle, off B unless the two intersect.
  std::vector<std::vector<int>> tris_of(ns);
  if (candidates.size() > 1)
    for (int i : order) {
      int sh = tp.shell_of_triangle[static_cast<std::size_t>(i)];
      if (sh >= 0) tris_of[static_cast<std::size_t>(sh)].push_back(i);
    }
  auto inside = [&](const Vec3& q, int shell) {
    double sum = 0.0;
    for (int i : tris_of[static_cast<std::size_t>(shell)]) {
      const Triangle& t = s.triangles[static_cast<std::size_t>(i)];
      sum += solid_angle(s.vertices[static_cast<std::size_t>(t[0])] - q, s.vertices[static_cast<std::size_t>(t[1])] - q,
                         s.vertices[static_cast<std::size_t>(t[2])] - q);
    }
    return std::abs(sum) > 2.0 * M_PI;  // |winding number| > 1/2
  };
  auto contains_box = [](const Box3& outer, const Box3& inner) {
    return (outer.lo.array() <= inner.lo.array()).all() && (inner.hi.array() <= outer.hi.array()).all();
  };
  for (int a : candidates) {
    ShellTopology& sa = tp.shells[static_cast<std::size_t>(a)];
    Vec3 q = Vec3::Zero();
    double best_area = -1;
    for (int i : tris_of[static_cast<std::size_t>(a)]) {
      const Triangle& t = s.triangles[static_cast<std::size_t>(i)];
      const Vec3 &p0 = s.vertices[static_cast<std::size_t>(t[0])], &p1 = s.vertices[static_cast<std::size_t>(t[1])],
                 &p2 = s.vertices[static_cast<std::size_t>(t[2])];
      double area = (p1 - p0).cross(p2 - p0).squaredNorm();
      if (area > best_area) {
        best_area = area;
        q = (p0 + p1 + p2) / 3.0;
      }
    }
    double parent_volume = 0;
    for (int b : candidates) {
      if (b == a) continue;
      const ShellTopology& sb = tp.shells[static_cast<std::size_t>(b)];
      if (!contains_box(sb.bounds, sa.bounds) || std::abs(sb.signed_volume) <= std::abs(sa.signed_volume)) continue;
      if (!inside(q, b)) continue;
      ++sa.nesting_depth;
      if (sa.parent < 0 || std::abs(sb.signed_volume) < parent_volume) {
        sa.parent = b;
        parent_volume = std::abs(sb.signed_volume);
      }
    }
  }
  tp.bodies = tp.cavities = tp.open_shells = tp.genus_sum = 0;
  for (auto& st : tp.shells) {
    if (!st.closed) {
      ++tp.open_shells;
      continue;
    }
    st.cavity = st.nesting_depth % 2 == 1;
    ++(st.cavity ? tp.cavities : tp.bodies);
    tp.genus_sum += st.genus;
  }
}

Analysis analyse(const SurfaceMesh& s) {
  Analysis an;
  an.topo = topological_mask(s);
  an.edges = build_edges(s, an.topo);
  compute_topology(s, an);
  return an;
}

class DefectBuilder {
 public:
  DefectBuilder(DefectKind kind, int max_places) : max_(max_places) {
    d_.kind = kind;
    d_.severity = severity_of(kind);
  }
  void add(std::vector<int> tris, int vertex, const Vec3& point) {
    ++d_.count;
    if (static_cast<int>(d_.places.size()) < max_) d_.places.push_back({std::move(tris), vertex, {-1, -1}, point});
  }
  void add_edge(std::vector<int> tris, int lo, int hi, const Vec3& point) {
    ++d_.count;
    if (static_cast<int>(d_.places.size()) < max_) d_.places.push_back({std::move(tris), -1, {lo, hi}, point});
  }
  void add_count(std::size_t n) { d_.count += n; }
  bool full() const { return static_cast<int>(d_.places.size()) >= max_; }
  void into(SurfaceReport& r) {
    if (d_.count > 0) r.defects.push_back(std::move(d_));
  }

 private:
  SurfaceDefect d_;
  int max_;
};

std::string fmt_point(const Vec3& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", p.x(), p.y(), p.z());
  return buf;
}

std::string describe_place(const DefectPlace& p) {
  std::string s;
  if (p.vertex >= 0) s += "vertex " + std::to_string(p.vertex);
  if (p.edge[0] >= 0) s += "edge " + std::to_string(p.edge[0]) + "-" + std::to_string(p.edge[1]);
  if (!p.triangles.empty()) {
    if (!s.empty()) s += ", ";
    s += p.triangles.size() == 1 ? "triangle " : "triangles ";
    for (std::size_t i = 0; i < p.triangles.size(); ++i) s += (i ? " " : "") + std::to_string(p.triangles[i]);
  }
  return s + " at " + fmt_point(p.point);
}

}  // namespace

const char* to_string(Severity severity) {
  switch (severity) {
    case Severity::info: return "info";
    case Severity::warning: return "warning";
    case Severity::error: return "error";
  }
  return "?";
}

const char* to_string(DefectKind kind) {
  switch (kind) {
    case DefectKind::empty_mesh: return "empty_mesh";
    case DefectKind::invalid_vertex_ids: return "invalid_vertex_ids";
    case DefectKind::non_finite_coordinates: return "non_finite_coordinates";
    case DefectKind::degenerate_triangles: return "degenerate_triangles";
    case DefectKind::duplicate_triangles: return "duplicate_triangles";
    case DefectKind::open_boundary_edges: return "open_boundary_edges";
    case DefectKind::non_manifold_edges: return "non_manifold_edges";
    case DefectKind::non_manifold_vertices: return "non_manifold_vertices";
    case DefectKind::inconsistent_orientation: return "inconsistent_orientation";
    case DefectKind::self_intersections: return "self_intersections";
    case DefectKind::inverted_orientation: return "inverted_orientation";
    case DefectKind::unused_vertices: return "unused_vertices";
  }
  return "?";
}

DefectKind parse_defect_kind(std::string_view name) {
  std::string valid;
  for (DefectKind k : kAllKinds) {
    if (name == to_string(k)) return k;
    valid += (valid.empty() ? "" : ", ") + std::string(to_string(k));
  }
  throw OptionError("defect kind", "unknown name '" + std::string(name) + "'; valid names: " + valid);
}

Severity severity_of(DefectKind kind) {
  switch (kind) {
    case DefectKind::unused_vertices: return Severity::warning;
    case DefectKind::inverted_orientation: return Severity::info;
    default: return Severity::error;
  }
}

bool SurfaceReport::ok() const { return first_error() == nullptr; }

const SurfaceDefect* SurfaceReport::find(DefectKind kind) const {
  for (const auto& d : defects)
    if (d.kind == kind) return &d;
  return nullptr;
}

std::size_t SurfaceReport::count(DefectKind kind) const {
  const SurfaceDefect* d = find(kind);
  return d ? d->count : 0;
}

const SurfaceDefect* SurfaceReport::first_error() const {
  for (const auto& d : defects)
    if (d.severity == Severity::error) return &d;
  return nullptr;
}

std::string SurfaceReport::text() const {
  std::string out = "surface " + (source.empty() ? std::string("(generated)") : source) + ": " +
                    std::to_string(vertex_count) + " vertices, " + std::to_string(triangle_count) + " triangles\n";
  if (defects.empty()) out += "  no defects\n";
  for (const auto& d : defects) {
    char head[64];
    std::snprintf(head, sizeof head, "  %-7s ", to_string(d.severity));
    out += head + std::string(to_string(d.kind)) + ": " + std::to_string(d.count) + " " + describe(d.kind);
    if (d.kind == DefectKind::inverted_orientation)
      out += shells_flipped > 0 ? " (flipped)" : " (not flipped: the surface has errors)";
    out += "\n";
    for (const auto& p : d.places) out += "            " + describe_place(p) + "\n";
    if (d.count > d.places.size()) out += "            ... " + std::to_string(d.count - d.places.size()) + " more\n";
  }
  if (!self_intersections_checked) out += "  (self-intersections not checked)\n";
  const SurfaceTopology& t = topology;
  out += "  topology: " + std::to_string(t.shells.size()) + " shells: " + std::to_string(t.bodies) + " bodies, " +
         std::to_string(t.cavities) + " cavities, " + std::to_string(t.open_shells) + " open; genus sum " +
         std::to_string(t.genus_sum) + "\n";
  const std::size_t shown = std::min<std::size_t>(t.shells.size(), 10);
  for (std::size_t k = 0; k < shown; ++k) {
    const ShellTopology& st = t.shells[k];
    char line[256];
    std::snprintf(line, sizeof line,
                  "    shell %zu: %d triangles, %d vertices, %d edges, chi %d, %s, genus %d, volume %.6g, depth %d, "
                  "parent %d%s\n",
                  k, st.triangles, st.vertices, st.edges, st.euler_characteristic, st.closed ? "closed" : "open",
                  st.genus, st.signed_volume, st.nesting_depth, st.parent, st.cavity ? " (cavity)" : "");
    out += line;
  }
  if (t.shells.size() > shown) out += "    ... " + std::to_string(t.shells.size() - shown) + " more shells\n";
  out += ok() ? "  status: valid\n" : "  status: INVALID\n";
  return out;
}

SurfaceTopology surface_topology(const SurfaceMesh& surface) { return analyse(surface).topology; }

SurfaceReport check_surface(SurfaceMesh& s, const CheckOptions& opts) {
  if (opts.max_places < 0) throw OptionError("max_places", "must be >= 0");
  if (!(opts.degenerate_area_relative >= 0.0) || !std::isfinite(opts.degenerate_area_relative))
    throw OptionError("degenerate_area_relative", "must be a finite number >= 0");
  const int mp = opts.max_places;
  SurfaceReport r;
  r.source = s.source;
  r.vertex_count = s.vertices.size();
  r.triangle_count = s.triangles.size();
  const std::size_t nv = s.vertices.size(), nt = s.triangles.size();
  if (nt == 0) {
    DefectBuilder empty(DefectKind::empty_mesh, mp);
    empty.add({}, -1, Vec3::Zero());
    empty.into(r);
    r.self_intersections_checked = opts.self_intersections;
    return r;
  }

  DefectBuilder invalid(DefectKind::invalid_vertex_ids, mp);
  for (std::size_t i = 0; i < nt; ++i)
    for (int id : s.triangles[i])
      if (id < 0 || static_cast<std::size_t>(id) >= nv) {
        invalid.add({static_cast<int>(i)}, id, Vec3::Zero());
        break;
      }
  invalid.into(r);

  std::vector<int> a_triangle_of(nv, -1);  // lowest triangle using each vertex
  for (std::size_t i = nt; i-- > 0;)
    for (int id : s.triangles[i])
      if (id >= 0 && static_cast<std::size_t>(id) < nv) a_triangle_of[static_cast<std::size_t>(id)] = static_cast<int>(i);

  DefectBuilder nonfinite(DefectKind::non_finite_coordinates, mp);
  // Beyond 1e100 the cube of a coordinate (a volume) overflows: as useless as an infinite one.
  constexpr double kMaxCoordinate = 1e100;
  for (std::size_t v = 0; v < nv; ++v)
    if (!s.vertices[v].allFinite() || s.vertices[v].cwiseAbs().maxCoeff() > kMaxCoordinate) {
      int t = a_triangle_of[v];
      nonfinite.add(t >= 0 ? std::vector<int>{t} : std::vector<int>{}, static_cast<int>(v), s.vertices[v]);
    }
  nonfinite.into(r);

  std::vector<char> degenerate;
  const std::vector<char> usable = detail::geometric_triangle_mask(s, &degenerate);
  {
    Box3 box;
    for (const auto& v : s.vertices)
      if (v.allFinite()) box.extend(v);
    const double d = box.diagonal();
    const double min_double_area = 2.0 * opts.degenerate_area_relative * d * d;
    DefectBuilder degen(DefectKind::degenerate_triangles, mp);
    for (std::size_t i = 0; i < nt; ++i) {
      bool tiny = false;
      if (usable[i] && min_double_area > 0) {
        const Triangle& t = s.triangles[i];
        const Vec3& a = s.vertices[static_cast<std::size_t>(t[0])];
        tiny = (s.vertices[static_cast<std::size_t>(t[1])] - a).cross(s.vertices[static_cast<std::size_t>(t[2])] - a).norm() <=
               min_double_area;
      }
      if (degenerate[i] || tiny) degen.add({static_cast<int>(i)}, -1, centroid(s, static_cast<int>(i)));
    }
    degen.into(r);
  }

  {
    // Same vertex set in any order or orientation: bucket triangles by their lowest vertex id
    // (counting sort), then compare within each small bucket.
    std::vector<char> topo = topological_mask(s);
    std::vector<int> start(nv + 1, 0);
    std::vector<std::array<int, 3>> sorted_ids(nt);
    for (std::size_t i = 0; i < nt; ++i) {
      if (!topo[i]) continue;
      sorted_ids[i] = s.triangles[i];
      std::sort(sorted_ids[i].begin(), sorted_ids[i].end());
      ++start[static_cast<std::size_t>(sorted_ids[i][0]) + 1];
    }
    for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
    std::vector<int> bucket(static_cast<std::size_t>(start[nv]));
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < nt; ++i)
      if (topo[i]) bucket[static_cast<std::size_t>(fill[static_cast<std::size_t>(sorted_ids[i][0])]++)] = static_cast<int>(i);
    std::vector<std::array<int, 2>> dups;  // (copy, original)
    for (std::size_t v = 0; v < nv; ++v) {
      auto b0 = bucket.begin() + start[v], b1 = bucket.begin() + start[v + 1];
      if (b1 - b0 < 2) continue;
      std::sort(b0, b1, [&](int x, int y) {
        const auto &a = sorted_ids[static_cast<std::size_t>(x)], &b = sorted_ids[static_cast<std::size_t>(y)];
        return a[1] != b[1] ? a[1] < b[1] : a[2] != b[2] ? a[2] < b[2] : x < y;
      });
      for (auto it = b0 + 1; it != b1; ++it) {
        auto first = it;
        while (first != b0 && sorted_ids[static_cast<std::size_t>(*(first - 1))] == sorted_ids[static_cast<std::size_t>(*it)]) --first;
        if (first != it) dups.push_back({*it, *first});
      }
    }
    std::sort(dups.begin(), dups.end());
    DefectBuilder dup(DefectKind::duplicate_triangles, mp);
    for (const auto& d : dups) dup.add({d[1], d[0]}, -1, centroid(s, d[0]));
    dup.into(r);
  }

  Analysis an = analyse(s);

  DefectBuilder open(DefectKind::open_boundary_edges, mp), nme(DefectKind::non_manifold_edges, mp),
      orient(DefectKind::inconsistent_orientation, mp);
  UnionFind fans(3 * nt);  // corners (3 * triangle + k), joined across edges at their vertex
  an.edges.for_each_edge([&](int lo, int hi, const HalfEdge* b, const HalfEdge* e) {
    const std::ptrdiff_t n = e - b;
    auto tris = [&]() {
      std::vector<int> t;
      for (const HalfEdge* h = b; h != e; ++h) t.push_back(h->tri);
      return t;
    };
    const Vec3 mid = 0.5 * (s.vertices[static_cast<std::size_t>(lo)] + s.vertices[static_cast<std::size_t>(hi)]);
    if (n == 1) open.add_edge(tris(), lo, hi, mid);
    if (n > 2) nme.add_edge(tris(), lo, hi, mid);
    int up = 0, down = 0;
    for (const HalfEdge* h = b; h != e; ++h) (h->upward ? up : down) += 1;
    const int repeated = (up > 1) + (down > 1);
    if (repeated > 0) {
      orient.add_edge(tris(), lo, hi, mid);  // one place per edge, counting each repeated direction
      orient.add_count(static_cast<std::size_t>(repeated - 1));
    }
    const Triangle& t0 = s.triangles[static_cast<std::size_t>(b->tri)];
    for (const HalfEdge* h = b + 1; h != e; ++h) {
      const Triangle& th = s.triangles[static_cast<std::size_t>(h->tri)];
      fans.unite(3 * b->tri + corner_of(t0, lo), 3 * h->tri + corner_of(th, lo));
      fans.unite(3 * b->tri + corner_of(t0, hi), 3 * h->tri + corner_of(th, hi));
    }
  });
  open.into(r);
  nme.into(r);

  DefectBuilder nmv(DefectKind::non_manifold_vertices, mp);
  {
    std::vector<int> fan_count(nv, 0);
    for (std::size_t i = 0; i < nt; ++i) {
      if (!an.topo[i]) continue;
      for (int k = 0; k < 3; ++k) {
        int c = static_cast<int>(3 * i) + k;
        if (fans.find(c) == c) ++fan_count[static_cast<std::size_t>(s.triangles[i][static_cast<std::size_t>(k)])];
      }
    }
    for (std::size_t v = 0; v < nv; ++v)
      if (fan_count[v] > 1) nmv.add({a_triangle_of[v]}, static_cast<int>(v), s.vertices[v]);
  }
  nmv.into(r);
  orient.into(r);

  r.self_intersections_checked = opts.self_intersections;
  if (opts.self_intersections) {
    std::vector<std::array<int, 2>> pairs = self_intersecting_pairs(s);
    DefectBuilder si(DefectKind::self_intersections, mp);
    for (const auto& p : pairs) si.add({p[0], p[1]}, -1, centroid(s, p[0]));
    si.into(r);
  }

  // Closed shells facing the wrong way for their nesting: outer ones inward, cavities outward.
  std::vector<int> inverted;
  for (std::size_t k = 0; k < an.topology.shells.size(); ++k) {
    const ShellTopology& st = an.topology.shells[k];
    if (!st.closed || st.signed_volume == 0.0) continue;
    if ((st.signed_volume < 0) != st.cavity) inverted.push_back(static_cast<int>(k));
  }
  const bool may_fix = r.ok();
  if (!inverted.empty()) {
    DefectBuilder inv(DefectKind::inverted_orientation, mp);
    for (int k : inverted) {
      ShellTopology& st = an.topology.shells[static_cast<std::size_t>(k)];
      inv.add({st.first_triangle}, -1, centroid(s, st.first_triangle));
      if (may_fix) st.signed_volume = -st.signed_volume;
    }
    if (may_fix) {
      std::vector<char> flip(an.topology.shells.size(), 0);
      for (int k : inverted) flip[static_cast<std::size_t>(k)] = 1;
      for (std::size_t i = 0; i < nt; ++i) {
        int sh = an.topology.shell_of_triangle[i];
        if (sh >= 0 && flip[static_cast<std::size_t>(sh)]) std::swap(s.triangles[i][1], s.triangles[i][2]);
      }
      r.shells_flipped = static_cast<int>(inverted.size());
    }
    inv.into(r);
  }

  DefectBuilder unused(DefectKind::unused_vertices, mp);
  for (std::size_t v = 0; v < nv; ++v)
    if (a_triangle_of[v] < 0) unused.add({}, static_cast<int>(v), s.vertices[v]);
  unused.into(r);

  std::stable_sort(r.defects.begin(), r.defects.end(),
                   [](const SurfaceDefect& a, const SurfaceDefect& b) { return a.kind < b.kind; });
  r.topology = std::move(an.topology);
  return r;
}

void require_valid_surface(const SurfaceReport& report, const std::string& file) {
  const SurfaceDefect* d = report.first_error();
  if (!d) return;
  std::string where;
  for (std::size_t i = 0; i < d->places.size() && i < 3; ++i) where += (i ? "; " : "") + describe_place(d->places[i]);
  std::string what = std::string(to_string(d->kind)) + ": " + std::to_string(d->count) + " " + describe(d->kind);
  std::size_t other = 0;
  for (const auto& x : report.defects) other += x.severity == Severity::error && &x != d;
  if (other > 0) what += " (and " + std::to_string(other) + " other kinds of error)";
  throw InputError(file, what, where, hint_for(d->kind));
}

}  // namespace hf
