#include "src/characteristic_paths.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iomanip>
#include <limits>
#include <numeric>
#include <queue>
#include <sstream>
#include <unordered_map>

#include "src/common/errors.hpp"
#include "src/common/text.hpp"
#include "src/mesh_topology.hpp"

namespace hf {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kFree = -1;
constexpr int kJunctionOwner = -2;

void validate(const PathOptions& o) {
  if (!(o.tube_radius_cells > 0.0) || o.tube_radius_cells > 100.0)
    throw OptionError("tube_radius_cells", "must be in (0, 100] cells, got " + fmt(o.tube_radius_cells));
  if (!(o.length_weight >= 0.0) || !std::isfinite(o.length_weight))
    throw OptionError("length_weight", "must be a finite value >= 0, got " + fmt(o.length_weight));
  if (o.samples_per_edge < 2 || o.samples_per_edge > 64)
    throw OptionError("samples_per_edge", "must be in [2, 64], got " + std::to_string(o.samples_per_edge));
  if (!(o.hausdorff_spacing_cells > 0.0) || o.hausdorff_spacing_cells > 10.0)
    throw OptionError("hausdorff_spacing_cells", "must be in (0, 10] cells, got " + fmt(o.hausdorff_spacing_cells));
  if (!(o.max_path_distance_cells >= 0.0) || !std::isfinite(o.max_path_distance_cells))
    throw OptionError("max_path_distance_cells", "must be a finite value >= 0, got " + fmt(o.max_path_distance_cells));
  if (!(o.min_curve_length_cells >= 0.0) || !std::isfinite(o.min_curve_length_cells))
    throw OptionError("min_curve_length_cells", "must be a finite value >= 0, got " + fmt(o.min_curve_length_cells));
  if (o.reroute_passes < 1 || o.reroute_passes > 100)
    throw OptionError("reroute_passes", "must be in [1, 100], got " + std::to_string(o.reroute_passes));
}

// ---- the primitive boundary as a graph ----------------------------------------------------------
struct Boundary {
  std::vector<BoundaryQuad> quads;
  std::vector<int> node_of;   // local id -> mesh node
  std::vector<int> local_of;  // mesh node -> local id, -1 off the boundary
  struct Edge {
    int a, b;    // local ids, a < b
    int q0, q1;  // the two boundary quads
  };
  std::vector<Edge> edges;
  std::vector<std::array<int, 4>> quad_edges;  // edge k joins corners k and k+1
  std::vector<int> adj_begin;                  // CSR: neighbours of local node u
  std::vector<std::pair<int, int>> adj;        // (neighbour, edge)
  std::vector<Vec3> pos;                       // by local id
  double h = 0.0;                              // mean edge length
  // Local cell size, for adaptive (graded) primitive meshes: each node's longest boundary edge, and
  // a bucket grid to find the nearest node of a point.
  std::vector<double> node_h;
  double bucket = 0.0;
  std::vector<std::pair<std::uint64_t, int>> buckets;  // (bucket key, node), sorted

  static std::uint64_t key_of(long i, long j, long k) {
    constexpr long kOff = 1L << 20;
    return static_cast<std::uint64_t>(i + kOff) | static_cast<std::uint64_t>(j + kOff) << 21 |
           static_cast<std::uint64_t>(k + kOff) << 42;
  }
  // The local cell size at p: node_h of the nearest boundary node within a bucket or two; h if none.
  double h_near(const Vec3& p) const {
    if (buckets.empty() || !(bucket > 0.0)) return h;
    const long i = static_cast<long>(std::floor(p.x() / bucket)), j = static_cast<long>(std::floor(p.y() / bucket)),
               k = static_cast<long>(std::floor(p.z() / bucket));
    double best = kInf, size = h;
    for (long dk = -1; dk <= 1; ++dk)
      for (long dj = -1; dj <= 1; ++dj)
        for (long di = -1; di <= 1; ++di) {
          const std::uint64_t key = key_of(i + di, j + dj, k + dk);
          auto it = std::lower_bound(buckets.begin(), buckets.end(), std::make_pair(key, -1));
          for (; it != buckets.end() && it->first == key; ++it) {
            const double d = (pos[it->second] - p).squaredNorm();
            if (d < best) {
              best = d;
              size = node_h[it->second];
            }
          }
        }
    return size;
  }

  int find_edge(int u, int v) const {
    for (int i = adj_begin[u]; i < adj_begin[u + 1]; ++i)
      if (adj[i].first == v) return adj[i].second;
    return -1;
  }
};

// The faces that belong to one hex only, outward, ordered by hex then face: the same list as
// boundary_quads() (src/mesh_topology.hpp), found through the hexes around each face's smallest
// node instead of sorting all 6 faces of every hex (5x faster and a quarter of the memory at 1M hexes).
std::vector<BoundaryQuad> boundary_faces(const HexMesh& mesh) {
  const int n = mesh.node_count();
  std::vector<int> begin(static_cast<size_t>(n) + 1, 0);
  for (const Hex& h : mesh.hexes)
    for (int v : h) {
      if (v < 0 || v >= n) throw InvariantError("characteristic nodes: a hex names node " + std::to_string(v));
      ++begin[v + 1];
    }
  std::partial_sum(begin.begin(), begin.end(), begin.begin());
  std::vector<int> around(begin[n]);
  {
    std::vector<int> fill(begin.begin(), begin.end() - 1);
    for (int h = 0; h < mesh.hex_count(); ++h)
      for (int v : mesh.hexes[h]) around[fill[v]++] = h;
  }
  auto has = [&](const Hex& h, int v) { return std::find(h.begin(), h.end(), v) != h.end(); };
  std::vector<BoundaryQuad> out;
  for (int h = 0; h < mesh.hex_count(); ++h)
    for (int f = 0; f < 6; ++f) {
      Quad q;
      for (int k = 0; k < 4; ++k) q[k] = mesh.hexes[h][kHexFaces[f][k]];
      const int k0 = static_cast<int>(std::min_element(q.begin(), q.end()) - q.begin());
      const int m = q[k0], opp = q[(k0 + 2) % 4], s1 = q[(k0 + 1) % 4], s2 = q[(k0 + 3) % 4];
      bool shared = false;
      for (int i = begin[m]; i < begin[m + 1] && !shared; ++i) {
        const int o = around[i];
        if (o == h) continue;
        const Hex& oh = mesh.hexes[o];
        shared = has(oh, opp) && has(oh, s1) && has(oh, s2);
      }
      if (!shared) out.push_back({q, h, f});
    }
  return out;
}

Boundary make_boundary(const HexMesh& mesh) {
  Boundary B;
  B.quads = boundary_faces(mesh);
  if (B.quads.empty()) throw InvariantError("characteristic nodes: the primitive mesh has no boundary quads");
  B.local_of.assign(mesh.positions.size(), -1);
  for (const auto& q : B.quads)
    for (int v : q.nodes) B.local_of[v] = 0;
  for (int v = 0; v < mesh.node_count(); ++v)
    if (B.local_of[v] == 0) {
      B.local_of[v] = static_cast<int>(B.node_of.size());
      B.node_of.push_back(v);
    }
  for (int v : B.node_of) B.pos.push_back(mesh.positions[v]);
  struct Rec {
    int a, b, q, k;
  };
  std::vector<Rec> recs;
  recs.reserve(B.quads.size() * 4);
  for (int q = 0; q < static_cast<int>(B.quads.size()); ++q)
    for (int k = 0; k < 4; ++k) {
      const int a = B.local_of[B.quads[q].nodes[k]], b = B.local_of[B.quads[q].nodes[(k + 1) % 4]];
      recs.push_back({std::min(a, b), std::max(a, b), q, k});
    }
  std::sort(recs.begin(), recs.end(), [](const Rec& x, const Rec& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.q < y.q;
  });
  B.quad_edges.assign(B.quads.size(), {-1, -1, -1, -1});
  for (size_t i = 0; i < recs.size();) {
    size_t j = i + 1;
    while (j < recs.size() && recs[j].a == recs[i].a && recs[j].b == recs[i].b) ++j;
    if (j - i != 2)
      throw InvariantError("characteristic nodes: the primitive boundary is not a closed 2-manifold (edge at " +
                           fmt(B.pos[recs[i].a]) + " has " + std::to_string(j - i) + " boundary quads)");
    const int e = static_cast<int>(B.edges.size());
    B.edges.push_back({recs[i].a, recs[i].b, recs[i].q, recs[i + 1].q});
    B.quad_edges[recs[i].q][recs[i].k] = e;
    B.quad_edges[recs[i + 1].q][recs[i + 1].k] = e;
    i = j;
  }
  const int n = static_cast<int>(B.node_of.size());
  B.adj_begin.assign(n + 1, 0);
  for (const auto& e : B.edges) {
    ++B.adj_begin[e.a + 1];
    ++B.adj_begin[e.b + 1];
  }
  std::partial_sum(B.adj_begin.begin(), B.adj_begin.end(), B.adj_begin.begin());
  B.adj.resize(B.adj_begin[n]);
  std::vector<int> fill(B.adj_begin.begin(), B.adj_begin.end() - 1);
  double total = 0.0;
  for (int e = 0; e < static_cast<int>(B.edges.size()); ++e) {
    B.adj[fill[B.edges[e].a]++] = {B.edges[e].b, e};
    B.adj[fill[B.edges[e].b]++] = {B.edges[e].a, e};
    total += (B.pos[B.edges[e].a] - B.pos[B.edges[e].b]).norm();
  }
  B.h = total / static_cast<double>(B.edges.size());
  B.node_h.assign(n, 0.0);
  double longest = 0.0;
  for (const auto& e : B.edges) {
    const double l = (B.pos[e.a] - B.pos[e.b]).norm();
    B.node_h[e.a] = std::max(B.node_h[e.a], l);
    B.node_h[e.b] = std::max(B.node_h[e.b], l);
    longest = std::max(longest, l);
  }
  B.bucket = 2.0 * longest;
  if (B.bucket > 0.0) {
    B.buckets.reserve(n);
    for (int u = 0; u < n; ++u)
      B.buckets.emplace_back(Boundary::key_of(static_cast<long>(std::floor(B.pos[u].x() / B.bucket)),
                                              static_cast<long>(std::floor(B.pos[u].y() / B.bucket)),
                                              static_cast<long>(std::floor(B.pos[u].z() / B.bucket))),
                             u);
    std::sort(B.buckets.begin(), B.buckets.end());
  }
  return B;
}

// ---- curves as polylines ------------------------------------------------------------------------
struct Polyline {
  std::vector<Vec3> p;
  bool closed = false;
  std::vector<double> s;  // arc length at p[i]
  double length = 0.0;

  int segments() const { return static_cast<int>(closed ? p.size() : p.size() - 1); }
  const Vec3& a(int i) const { return p[i]; }
  const Vec3& b(int i) const { return p[(i + 1) % p.size()]; }
  void finish() {
    s.assign(p.size(), 0.0);
    for (size_t i = 1; i < p.size(); ++i) s[i] = s[i - 1] + (p[i] - p[i - 1]).norm();
    length = s.back() + (closed ? (p.front() - p.back()).norm() : 0.0);
  }
  // Point at arc length t (closed: taken modulo the length; open: clamped).
  Vec3 at(double t) const {
    if (closed) {
      t = std::fmod(t, length);
      if (t < 0) t += length;
    } else {
      t = std::clamp(t, 0.0, length);
    }
    for (int i = 0; i < segments(); ++i) {
      const double s0 = s[i], s1 = i + 1 < static_cast<int>(s.size()) ? s[i + 1] : length;
      if (t <= s1 || i + 1 == segments()) {
        const double len = s1 - s0;
        return len > 0 ? a(i) + (t - s0) / len * (b(i) - a(i)) : a(i);
      }
    }
    return p.back();
  }
  // Distance to the polyline, and the arc length of the closest point.
  double distance(const Vec3& q, double* param = nullptr) const {
    double best = kInf, bt = 0.0;
    for (int i = 0; i < segments(); ++i) {
      const Vec3 ab = b(i) - a(i);
      const double l2 = ab.squaredNorm();
      const double t = l2 > 0 ? std::clamp((q - a(i)).dot(ab) / l2, 0.0, 1.0) : 0.0;
      const double d = (a(i) + t * ab - q).norm();
      if (d < best) {
        best = d;
        bt = s[i] + t * std::sqrt(l2);
      }
    }
    if (param) *param = bt;
    return best;
  }
};

// The open polyline along `pl` from arc length t0 to t1 (t1 > t0; closed curves wrap).
Polyline sub_polyline(const Polyline& pl, double t0, double t1) {
  Polyline out;
  out.p.push_back(pl.at(t0));
  const int n = static_cast<int>(pl.p.size());
  const int laps = pl.closed ? 2 : 1;
  for (int lap = 0; lap < laps; ++lap)
    for (int i = 0; i < n; ++i) {
      const double si = pl.s[i] + lap * pl.length;
      if (si > t0 && si < t1) out.p.push_back(pl.p[i]);
    }
  out.p.push_back(pl.at(t1));
  out.finish();
  return out;
}

// Segments of a polyline bucketed in cubes of edge `radius`: distance queries that only need to be
// exact below `radius` (farther: +inf).
class SegmentHash {
 public:
  SegmentHash(const Polyline& pl, double radius) : pl_(pl), cell_(radius) {
    for (int i = 0; i < pl.segments(); ++i) {
      const Vec3 lo = pl.a(i).cwiseMin(pl.b(i)) - Vec3::Constant(radius);
      const Vec3 hi = pl.a(i).cwiseMax(pl.b(i)) + Vec3::Constant(radius);
      const auto l = index(lo), u = index(hi);
      for (long x = l[0]; x <= u[0]; ++x)
        for (long y = l[1]; y <= u[1]; ++y)
          for (long z = l[2]; z <= u[2]; ++z) map_[key(x, y, z)].push_back(i);
    }
  }
  double distance(const Vec3& q) const {
    const auto c = index(q);
    const auto it = map_.find(key(c[0], c[1], c[2]));
    if (it == map_.end()) return kInf;
    double best = kInf;
    for (int i : it->second) {
      const Vec3 ab = pl_.b(i) - pl_.a(i);
      const double l2 = ab.squaredNorm();
      const double t = l2 > 0 ? std::clamp((q - pl_.a(i)).dot(ab) / l2, 0.0, 1.0) : 0.0;
      best = std::min(best, (pl_.a(i) + t * ab - q).squaredNorm());
    }
    return std::sqrt(best);
  }

 private:
  std::array<long, 3> index(const Vec3& p) const {
    return {static_cast<long>(std::floor(p.x() / cell_)), static_cast<long>(std::floor(p.y() / cell_)),
            static_cast<long>(std::floor(p.z() / cell_))};
  }
  static std::uint64_t key(long x, long y, long z) {
    constexpr long kOff = 1L << 20;
    return (static_cast<std::uint64_t>(x + kOff) << 42) ^ (static_cast<std::uint64_t>(y + kOff) << 21) ^
           static_cast<std::uint64_t>(z + kOff);
  }
  const Polyline& pl_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<int>> map_;
};

// ---- routing --------------------------------------------------------------------------------------
struct Attempt {
  std::vector<std::vector<int>> path;  // per curve, local node ids (closed: first not repeated)
  std::vector<char> closed;
  std::vector<int> junction_node;      // per junction, local id or -1
  std::vector<PathFailure> routing_failures;
};

class Router {
 public:
  Router(const Boundary& B, const PathOptions& opt)
      : B_(B), opt_(opt), owner_(B.node_of.size(), kFree), edge_used_(B.edges.size(), 0),
        dist_(B.node_of.size(), kInf), prev_(B.node_of.size(), -1), seen_(B.node_of.size(), 0),
        tube_seen_(B.node_of.size(), 0), tube_d_(B.node_of.size(), kInf) {}

  int& owner(int u) { return owner_[u]; }
  bool free(int u) const { return owner_[u] == kFree; }

  // Nearest free node to p (ties: lowest id); -1 if none.
  int nearest_free(const Vec3& p) const {
    int best = -1;
    double bd = kInf;
    for (int u = 0; u < static_cast<int>(B_.pos.size()); ++u) {
      if (owner_[u] != kFree) continue;
      const double d = (B_.pos[u] - p).squaredNorm();
      if (d < bd) {
        bd = d;
        best = u;
      }
    }
    return best;
  }

  // Cheapest chain s -> t of free nodes and unused edges inside the tube around `piece`
  // (widened when needed); empty if none. first_hop / last_hop (or -1): the node the chain must
  // take right after s / right before t (the edge a junction reserved for this curve).
  std::vector<int> route(const Polyline& piece, int s, int t, int first_hop, int last_hop, double h) {
    if (first_hop >= 0 && first_hop == t) {
      const int e = B_.find_edge(s, t);
      if (e >= 0 && !edge_used_[e] && (last_hop < 0 || last_hop == s)) return {s, t};
      return {};
    }
    double radius = opt_.tube_radius_cells * h;
    for (int widen = 0; widen <= 3; ++widen, radius *= 2.0) {
      auto p = dijkstra(piece, s, t, radius, first_hop, last_hop, h);
      if (!p.empty()) return p;
    }
    return {};
  }

  // Marks the nodes (but junction nodes) as the curve's and the edges as used; returns the edges.
  std::vector<int> claim(const std::vector<int>& nodes, bool closed, int curve) {
    for (int u : nodes)
      if (owner_[u] == kFree || owner_[u] == curve) owner_[u] = curve;
    std::vector<int> edges;
    const size_t n = nodes.size();
    for (size_t i = 0; i + 1 < n + (closed ? 1 : 0); ++i) {
      const int e = B_.find_edge(nodes[i], nodes[(i + 1) % n]);
      if (e >= 0 && !edge_used_[e]) {
        edge_used_[e] = 1;
        edges.push_back(e);
      }
    }
    return edges;
  }
  void release_edges(const std::vector<int>& edges) {
    for (int e : edges) edge_used_[e] = 0;
  }

 private:
  std::vector<int> dijkstra(const Polyline& piece, int s, int t, double radius, int first_hop, int last_hop, double h) {
    const SegmentHash hash(piece, radius);
    ++stamp_;
    auto node_d = [&](int u) {
      if (tube_seen_[u] != stamp_) {
        tube_seen_[u] = stamp_;
        tube_d_[u] = hash.distance(B_.pos[u]);
      }
      return tube_d_[u];
    };
    auto allowed = [&](int u) {
      return u == t || u == first_hop || u == last_hop || (owner_[u] == kFree && node_d(u) <= radius);
    };
    const int ns = opt_.samples_per_edge;
    const double w = opt_.length_weight * h * h;
    auto edge_cost = [&](int u, int v) {
      const Vec3& a = B_.pos[u];
      const Vec3& b = B_.pos[v];
      double sum = 0.0;
      for (int k = 0; k < ns; ++k) {
        const double d = std::min(radius, hash.distance(a + (b - a) * (static_cast<double>(k) / (ns - 1))));
        sum += (k == 0 || k == ns - 1 ? 0.5 : 1.0) * d * d;
      }
      return (b - a).norm() * (sum / (ns - 1) + w);
    };
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    auto touch = [&](int u) {
      if (seen_[u] != stamp_) {
        seen_[u] = stamp_;
        dist_[u] = kInf;
        prev_[u] = -1;
      }
    };
    touch(s);
    dist_[s] = 0.0;
    pq.push({0.0, s});
    while (!pq.empty()) {
      const auto [d, u] = pq.top();
      pq.pop();
      if (d > dist_[u]) continue;
      if (u == t) break;
      for (int i = B_.adj_begin[u]; i < B_.adj_begin[u + 1]; ++i) {
        const auto [v, e] = B_.adj[i];
        if (edge_used_[e] || v == s || !allowed(v)) continue;
        if (u == s && first_hop >= 0 && v != first_hop) continue;
        if (v == t && last_hop >= 0 && u != last_hop) continue;
        touch(v);
        const double nd = d + edge_cost(u, v);
        if (nd < dist_[v]) {
          dist_[v] = nd;
          prev_[v] = u;
          pq.push({nd, v});
        }
      }
    }
    touch(t);
    if (dist_[t] == kInf) return {};
    std::vector<int> path;
    for (int u = t; u != -1; u = prev_[u]) path.push_back(u);
    std::reverse(path.begin(), path.end());
    return path;
  }

  const Boundary& B_;
  const PathOptions& opt_;
  std::vector<int> owner_;
  std::vector<std::uint8_t> edge_used_;
  std::vector<double> dist_;
  std::vector<int> prev_;
  std::vector<int> seen_, tube_seen_;
  std::vector<double> tube_d_;
  int stamp_ = 0;
};

struct CurveInput {
  Polyline line;
  const CharacteristicCurve* curve = nullptr;
};

// Neighbours of boundary node J in counter-clockwise order seen from outside (quads are outward
// oriented: inside quad (.., prev, J, next, ..) the turn goes from next to prev).
std::vector<int> ccw_neighbours(const Boundary& B, int J) {
  std::vector<std::pair<int, int>> step;  // next -> prev
  for (int i = B.adj_begin[J]; i < B.adj_begin[J + 1]; ++i) {
    const auto& e = B.edges[B.adj[i].second];
    for (int q : {e.q0, e.q1}) {
      const auto& nodes = B.quads[q].nodes;
      for (int k = 0; k < 4; ++k)
        if (B.local_of[nodes[k]] == J)
          step.emplace_back(B.local_of[nodes[(k + 1) % 4]], B.local_of[nodes[(k + 3) % 4]]);
    }
  }
  std::sort(step.begin(), step.end());
  step.erase(std::unique(step.begin(), step.end()), step.end());
  std::vector<int> order;
  if (step.empty()) return order;
  int cur = step.front().first;
  for (size_t guard = 0; guard <= step.size(); ++guard) {
    order.push_back(cur);
    const auto it = std::lower_bound(step.begin(), step.end(), std::make_pair(cur, std::numeric_limits<int>::min()));
    if (it == step.end() || it->first != cur) break;
    cur = it->second;
    if (cur == order.front()) break;
  }
  if (order.size() != step.size()) {  // not a single fan: fall back to adjacency order
    order.clear();
    for (int i = B.adj_begin[J]; i < B.adj_begin[J + 1]; ++i) order.push_back(B.adj[i].first);
  }
  return order;
}

// The curve ends meeting at one junction, with what is needed to fit them to a node's edges.
struct JunctionEnds {
  std::vector<std::pair<int, int>> slots;  // (curve, end: 0 = its start, 1 = its end)
  std::vector<Vec3> tangent;               // unit, leaving the junction along the curve
  std::vector<size_t> by_angle;            // slots in counter-clockwise order about the normal
};

// Cyclic order of the ends: by the order of their first surface edges in the junction vertex's
// triangle fan (`fan`: neighbour vertices counter-clockwise seen from outside), exact even when a
// curve leaves along the normal; without a fan (non-manifold vertex), by angle about `normal`.
JunctionEnds junction_ends(const std::vector<std::pair<int, int>>& slots, const std::vector<CurveInput>& curves,
                           const Vec3& position, const Vec3& normal, const std::vector<int>& fan, double h) {
  JunctionEnds je;
  je.slots = slots;
  const size_t k = slots.size();
  std::vector<double> angle(k, 0.0);
  for (size_t a = 0; a < k; ++a) {
    const Polyline& pl = curves[slots[a].first].line;
    const double step = std::min(0.5 * pl.length, 2.0 * h);
    je.tangent.push_back((pl.at(slots[a].second == 0 ? step : pl.length - step) - position).normalized());
  }
  bool by_fan = !fan.empty();
  for (size_t a = 0; a < k && by_fan; ++a) {
    const auto& verts = curves[slots[a].first].curve->vertices;
    const int next = slots[a].second == 0 ? verts[1] : verts[verts.size() - 2];
    const auto it = std::find(fan.begin(), fan.end(), next);
    if (it == fan.end()) by_fan = false;
    angle[a] = static_cast<double>(it - fan.begin());
  }
  if (k > 0 && !by_fan) {
    Vec3 u = je.tangent[0] - je.tangent[0].dot(normal) * normal;
    if (u.norm() < 1e-12) u = normal.unitOrthogonal();
    u.normalize();
    const Vec3 w = normal.cross(u);
    for (size_t a = 0; a < k; ++a) angle[a] = std::atan2(je.tangent[a].dot(w), je.tangent[a].dot(u));
  }
  je.by_angle.resize(k);
  std::iota(je.by_angle.begin(), je.by_angle.end(), size_t{0});
  std::stable_sort(je.by_angle.begin(), je.by_angle.end(), [&](size_t x, size_t y) { return angle[x] < angle[y]; });
  return je;
}

// Assigns the curve ends to distinct edges of node J in the same cyclic order (counter-clockwise
// seen from outside; independent shortest paths may swap two curves there and mix up the patches
// between them), maximising the total cosine between edge and tangent. allowed(v): may the edge to
// neighbour v serve slot a. Returns the total (-inf if impossible); pick[a] = neighbour node.
template <class Allowed>
double fit_ends_to_node(const Boundary& B, int J, const JunctionEnds& je, Allowed allowed, std::vector<int>& pick) {
  const std::vector<int> nbr = ccw_neighbours(B, J);
  const size_t k = je.slots.size(), m = nbr.size();
  pick.assign(k, -1);
  if (k == 0) return 0.0;
  if (k > m) return -kInf;
  std::vector<std::vector<double>> score(k, std::vector<double>(m, -kInf));
  for (size_t a = 0; a < k; ++a)
    for (size_t b = 0; b < m; ++b)
      if (allowed(a, nbr[b])) score[a][b] = (B.pos[nbr[b]] - B.pos[J]).normalized().dot(je.tangent[a]);
  // The first end (by angle) takes edge b0, each next end an edge further round, within one turn.
  std::vector<size_t> cur(k), best_pick;
  double best = -kInf;
  std::function<void(size_t, size_t, size_t, double)> search = [&](size_t idx, size_t b0, size_t next_offset,
                                                                    double total) {
    if (total == -kInf) return;
    if (idx == k) {
      if (total > best) {
        best = total;
        best_pick = cur;
      }
      return;
    }
    for (size_t off = next_offset; off + (k - idx) <= m; ++off) {
      const size_t b = (b0 + off) % m;
      cur[je.by_angle[idx]] = b;
      search(idx + 1, b0, off + 1, total + score[je.by_angle[idx]][b]);
    }
  };
  for (size_t b0 = 0; b0 < m; ++b0) {
    cur[je.by_angle[0]] = b0;
    search(1, b0, 1, score[je.by_angle[0]][b0]);
  }
  if (best_pick.empty()) return -kInf;
  for (size_t a = 0; a < k; ++a) pick[a] = nbr[best_pick[a]];
  return best;
}

// Junction nodes, distinct per junction: among the nearest boundary nodes, the one minimising
// distance / h + (number of curve ends - total cosine of the best edge fit), so that a node whose
// edges point along the curves wins over a slightly nearer one whose edges do not.
std::vector<int> choose_junction_nodes(const Boundary& B, const std::vector<Vec3>& junction_pos,
                                       const std::vector<JunctionEnds>& ends, const std::vector<char>& wanted) {
  constexpr size_t kCandidates = 16;
  struct Cand {
    double cost;
    int j, u;
  };
  std::vector<Cand> all;
  std::vector<std::pair<double, int>> near;
  std::vector<int> pick;
  for (int j = 0; j < static_cast<int>(junction_pos.size()); ++j) {
    if (!wanted[j]) continue;
    const int k = static_cast<int>(ends[j].slots.size());
    near.clear();
    for (int u = 0; u < static_cast<int>(B.pos.size()); ++u)
      if (B.adj_begin[u + 1] - B.adj_begin[u] >= k) near.emplace_back((B.pos[u] - junction_pos[j]).squaredNorm(), u);
    const size_t n = std::min(kCandidates, near.size());
    std::partial_sort(near.begin(), near.begin() + static_cast<long>(n), near.end());
    for (size_t i = 0; i < n; ++i) {
      const int u = near[i].second;
      const double fit = fit_ends_to_node(B, u, ends[j], [](size_t, int) { return true; }, pick);
      if (fit == -kInf) continue;
      all.push_back({std::sqrt(near[i].first) / B.h_near(junction_pos[j]) + (k - fit), j, u});
    }
  }
  std::sort(all.begin(), all.end(), [](const Cand& a, const Cand& b) {
    return a.cost != b.cost ? a.cost < b.cost : a.j != b.j ? a.j < b.j : a.u < b.u;
  });
  std::vector<int> node(junction_pos.size(), -1);
  std::vector<char> taken(B.pos.size(), 0);
  for (const auto& c : all) {
    if (node[c.j] >= 0 || taken[c.u]) continue;
    node[c.j] = c.u;
    taken[c.u] = 1;
  }
  return node;
}

// Hausdorff distance between a curve and the chain its path becomes on the returned mesh, where
// enveloping starts every path node at its target: the junction's position at a junction end, the
// closest curve point elsewhere. A path that detours far from its curve projects onto a few spots
// of it and leaves the rest uncovered.
double projected_path_distance(const Boundary& B, const std::vector<int>& nodes, bool closed, const CurveInput& in,
                               int curve, const std::vector<Vec3>& junction_pos, const Domain& domain,
                               double spacing);

Attempt route_all(const Boundary& B, const std::vector<CurveInput>& curves, const std::vector<Vec3>& junction_pos,
                  const std::vector<Vec3>& junction_normal, const std::vector<std::vector<int>>& junction_fan,
                  const std::vector<int>& order, const PathOptions& opt, const Domain& domain) {
  Attempt at;
  at.path.assign(curves.size(), {});
  at.closed.assign(curves.size(), 0);
  Router router(B, opt);
  const int ncurves = static_cast<int>(curves.size());
  const int njunctions = static_cast<int>(junction_pos.size());
  // Curves shorter than min_curve_length_cells are not routed: a chain of whole edges cannot follow
  // them, and pinning their ends (less than a cell apart) crushes the hexes between.
  std::vector<char> too_short(ncurves, 0);
  // Each curve's cell size: the largest near it (a graded mesh has several; uniform: all equal).
  std::vector<double> curve_h(ncurves, B.h);
  for (int c = 0; c < ncurves; ++c) {
    const Polyline& pl = curves[c].line;
    double hc = 0.0;
    constexpr int kSamples = 16;
    for (int k = 0; k <= kSamples; ++k) hc = std::max(hc, B.h_near(pl.at(pl.length * k / kSamples)));
    if (hc > 0.0) curve_h[c] = hc;
  }
  for (int c = 0; c < ncurves; ++c) too_short[c] = curves[c].line.length < opt.min_curve_length_cells * curve_h[c] ? 1 : 0;
  // Curve ends at each junction: (curve, end 0 = start / 1 = end). A junction gets a node unless
  // every curve that ends there is too short.
  std::vector<std::vector<std::pair<int, int>>> slots(njunctions);
  std::vector<char> wanted(njunctions, 1), ends_routed(njunctions, 0), ends_any(njunctions, 0);
  for (int c = 0; c < ncurves; ++c) {
    const CharacteristicCurve& cv = *curves[c].curve;
    if (cv.closed) continue;
    for (int j : {cv.start_junction, cv.end_junction})
      if (j >= 0) ends_any[j] = 1, ends_routed[j] |= too_short[c] ? 0 : 1;
    if (too_short[c]) continue;
    if (cv.start_junction >= 0) slots[cv.start_junction].emplace_back(c, 0);
    if (cv.end_junction >= 0) slots[cv.end_junction].emplace_back(c, 1);
  }
  for (int j = 0; j < njunctions; ++j) wanted[j] = !ends_any[j] || ends_routed[j];
  std::vector<JunctionEnds> ends;
  for (int j = 0; j < njunctions; ++j)
    ends.push_back(junction_ends(slots[j], curves, junction_pos[j], junction_normal[j], junction_fan[j],
                                 B.h_near(junction_pos[j])));
  at.junction_node = choose_junction_nodes(B, junction_pos, ends, wanted);
  for (int j = 0; j < njunctions; ++j) {
    if (!wanted[j]) continue;
    if (at.junction_node[j] >= 0) {
      router.owner(at.junction_node[j]) = kJunctionOwner;
    } else {
      at.routing_failures.push_back({PathFailureKind::JunctionWithoutNode, -1, -1, j,
                                     "no free boundary node for junction " + std::to_string(j) + " at " +
                                         fmt(junction_pos[j])});
    }
  }
  // At every junction node, reserve one edge per curve end (fit_ends_to_node): a neighbour that is
  // free, or the junction node at the curve's other end (a one-edge path).
  std::vector<std::array<int, 2>> hop(ncurves, {-1, -1});
  std::vector<int> pick;
  for (int j = 0; j < njunctions; ++j) {
    const int J = at.junction_node[j];
    if (J < 0 || ends[j].slots.empty()) continue;
    auto allowed = [&](size_t a, int v) {
      const auto [c, end] = ends[j].slots[a];
      const CharacteristicCurve& cv = *curves[c].curve;
      const int other = end == 0 ? cv.end_junction : cv.start_junction;
      return router.owner(v) == kFree || (other >= 0 && v == at.junction_node[other]);
    };
    if (fit_ends_to_node(B, J, ends[j], allowed, pick) == -kInf) continue;  // those curves route freely
    for (size_t a = 0; a < ends[j].slots.size(); ++a) {
      const int v = pick[a];
      hop[ends[j].slots[a].first][ends[j].slots[a].second] = v;
      if (router.owner(v) == kFree) router.owner(v) = ends[j].slots[a].first;
    }
  }
  for (int c : order) {
    const CurveInput& in = curves[c];
    const CharacteristicCurve& cv = *in.curve;
    const Polyline& pl = in.line;
    const double L = pl.length;
    if (too_short[c]) {
      at.routing_failures.push_back({PathFailureKind::ShorterThanCell, c, -1, -1,
                                     "curve " + std::to_string(c) + " (middle at " + fmt(pl.at(0.5 * L)) + ") is " +
                                         fmt(L / curve_h[c]) + " cells long: not routed"});
      continue;
    }
    // Anchors (arc length, node) and whether the path closes on itself.
    std::vector<std::pair<double, int>> anchors;
    bool closed = cv.closed;
    bool ok = true;
    std::vector<int> claimed;  // anchors taken for this curve, released on failure
    std::vector<int> claimed_edges;
    auto end_node = [&](int junction, double t) {
      if (junction >= 0) return at.junction_node[junction];
      const int u = router.nearest_free(pl.at(t));
      if (u >= 0) {
        router.owner(u) = c;
        claimed.push_back(u);
      }
      return u;
    };
    auto interior_anchor = [&](double t) {
      const int u = router.nearest_free(pl.at(t));
      if (u >= 0) {
        router.owner(u) = c;
        claimed.push_back(u);
      }
      anchors.emplace_back(t, u);
      if (u < 0) ok = false;
    };
    if (cv.closed) {
      interior_anchor(0.0);
      interior_anchor(L / 3.0);
      interior_anchor(2.0 * L / 3.0);
    } else if (cv.start_junction >= 0 && cv.start_junction == cv.end_junction) {
      closed = true;
      anchors.emplace_back(0.0, end_node(cv.start_junction, 0.0));
      interior_anchor(L / 3.0);
      interior_anchor(2.0 * L / 3.0);
    } else {
      const int s = end_node(cv.start_junction, 0.0);
      const int t = end_node(cv.end_junction, L);
      anchors.emplace_back(0.0, s);
      // A curved open curve (an arc, a bend) is routed in thirds so that a tube around it cannot
      // short-cut across the bend.
      const double chord = (pl.p.back() - pl.p.front()).norm();
      if (L > 1.05 * chord + curve_h[c]) {
        interior_anchor(L / 3.0);
        interior_anchor(2.0 * L / 3.0);
      }
      anchors.emplace_back(L, t);
      if (s < 0 || t < 0 || s == t) ok = false;
    }
    for (const auto& a : anchors)
      if (a.second < 0) ok = false;
    std::vector<int> nodes;
    if (ok) {
      const size_t pieces = closed ? anchors.size() : anchors.size() - 1;
      for (size_t k = 0; k < pieces && ok; ++k) {
        const auto& a = anchors[k];
        const auto& b = anchors[(k + 1) % anchors.size()];
        const double t1 = (closed && k + 1 == anchors.size()) ? L : b.first;
        const Polyline piece = sub_polyline(pl, a.first, t1);
        const auto p = router.route(piece, a.second, b.second, k == 0 ? hop[c][0] : -1,
                                    k + 1 == pieces ? hop[c][1] : -1, curve_h[c]);
        if (p.empty()) {
          ok = false;
          break;
        }
        // Claim as we go so the next piece cannot reuse these nodes.
        const auto e = router.claim(p, false, c);
        claimed_edges.insert(claimed_edges.end(), e.begin(), e.end());
        nodes.insert(nodes.end(), p.begin(), p.end() - 1);
        if (!closed && k + 1 == pieces) nodes.push_back(p.back());
      }
    }
    double far = 0.0;
    if (ok && opt.max_path_distance_cells > 0.0) {
      far = projected_path_distance(B, nodes, closed, in, c, junction_pos, domain,
                                    opt.hausdorff_spacing_cells * curve_h[c]);
      if (far <= opt.max_path_distance_cells * curve_h[c]) far = 0.0;
      ok = far == 0.0;
    }
    if (!ok) {
      // Release what this curve took (junction nodes stay with their junctions).
      for (int u : claimed)
        if (router.owner(u) == c) router.owner(u) = kFree;
      for (int u : nodes)
        if (router.owner(u) == c) router.owner(u) = kFree;
      for (int u : hop[c])
        if (u >= 0 && router.owner(u) == c) router.owner(u) = kFree;
      router.release_edges(claimed_edges);
      const Vec3 mid = pl.at(0.5 * L);
      if (far > 0.0)
        at.routing_failures.push_back({PathFailureKind::FarFromCurve, c, -1, -1,
                                       "the path of curve " + std::to_string(c) + " (middle at " + fmt(mid) +
                                           ") would end " + fmt(far / curve_h[c]) + " cells from it: dropped"});
      else
        at.routing_failures.push_back({PathFailureKind::NoPath, c, -1, -1,
                                       "no path of free boundary edges for curve " + std::to_string(c) +
                                           " (middle at " + fmt(mid) + ")"});
      continue;
    }
    if (closed) router.claim(nodes, true, c);
    at.path[c] = nodes;
    at.closed[c] = closed ? 1 : 0;
  }
  return at;
}

// ---- regions --------------------------------------------------------------------------------------
struct Evaluation {
  std::vector<int> region_of_quad;
  std::vector<int> patch_of_region;
  std::vector<PatchRegionReport> patches;
  std::vector<PathFailure> failures;  // routing failures + region checks
  std::vector<int> edge_curve;        // per boundary edge: curve whose path uses it, -1
  int regions = 0;
};

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

Evaluation evaluate(const Boundary& B, const Attempt& at, const std::vector<CurveInput>& curves,
                    const std::vector<int>& closest_patch_of_quad, int patch_count) {
  Evaluation ev;
  ev.failures = at.routing_failures;
  ev.edge_curve.assign(B.edges.size(), -1);
  for (int c = 0; c < static_cast<int>(at.path.size()); ++c) {
    const auto& p = at.path[c];
    const size_t n = p.size();
    if (n < 2) continue;
    for (size_t i = 0; i + 1 < n + (at.closed[c] ? 1 : 0); ++i) {
      const int e = B.find_edge(p[i], p[(i + 1) % n]);
      if (e < 0) throw InvariantError("characteristic nodes: a path step is not a boundary edge");
      ev.edge_curve[e] = c;
    }
  }
  const int nq = static_cast<int>(B.quads.size());
  std::vector<int> parent(nq);
  std::iota(parent.begin(), parent.end(), 0);
  for (int e = 0; e < static_cast<int>(B.edges.size()); ++e) {
    if (ev.edge_curve[e] >= 0) continue;
    const int a = find_root(parent, B.edges[e].q0), b = find_root(parent, B.edges[e].q1);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  ev.region_of_quad.assign(nq, -1);
  std::vector<int> region_of_root(nq, -1);
  for (int q = 0; q < nq; ++q) {
    const int r = find_root(parent, q);
    if (region_of_root[r] < 0) region_of_root[r] = ev.regions++;
    ev.region_of_quad[q] = region_of_root[r];
  }
  // Majority patch per region (ties: lowest id).
  std::vector<std::vector<int>> votes(ev.regions, std::vector<int>(patch_count, 0));
  for (int q = 0; q < nq; ++q) {
    const int p = closest_patch_of_quad[q];
    if (p >= 0 && p < patch_count) ++votes[ev.region_of_quad[q]][p];
  }
  // A region's patch must lie beside every curve that bounds it: the patches next to
  // all its bounding curves are the candidates, and the votes only choose among them. The votes
  // alone fail on a wall about a cell high (the strip between two paths): its quads, one to one and
  // a half cells inside, are closer to the faces above and below the wall than to the wall itself.
  std::vector<std::vector<char>> candidate(ev.regions);  // empty: no bounding curve with known sides
  for (int e = 0; e < static_cast<int>(B.edges.size()); ++e) {
    const int c = ev.edge_curve[e];
    if (c < 0) continue;
    const CharacteristicCurve& cv = *curves[c].curve;
    if (cv.patch_left < 0 || cv.patch_right < 0 || cv.patch_left >= patch_count || cv.patch_right >= patch_count)
      continue;
    for (int q : {B.edges[e].q0, B.edges[e].q1}) {
      std::vector<char>& cand = candidate[ev.region_of_quad[q]];
      if (cand.empty()) cand.assign(patch_count, 1);
      for (int p = 0; p < patch_count; ++p)
        if (p != cv.patch_left && p != cv.patch_right) cand[p] = 0;
    }
  }
  ev.patch_of_region.assign(ev.regions, -1);
  for (int r = 0; r < ev.regions; ++r) {
    const std::vector<char>& cand = candidate[r];
    const bool constrained = std::find(cand.begin(), cand.end(), 1) != cand.end();
    int best = -1;
    for (int p = 0; p < patch_count; ++p) {
      if (constrained && !cand[p]) continue;
      if ((votes[r][p] > 0 || constrained) && (best < 0 || votes[r][p] > votes[r][best])) best = p;
    }
    ev.patch_of_region[r] = best;
  }
  ev.patches.assign(patch_count, {});
  std::vector<Vec3> region_point(ev.regions, Vec3::Zero());
  for (int q = nq - 1; q >= 0; --q) region_point[ev.region_of_quad[q]] = B.pos[B.local_of[B.quads[q].nodes[0]]];
  for (int p = 0; p < patch_count; ++p) ev.patches[p].patch = p;
  for (int r = 0; r < ev.regions; ++r) {
    const int p = ev.patch_of_region[r];
    if (p < 0) continue;
    ++ev.patches[p].regions;
    for (int k = 0; k < patch_count; ++k) {
      ev.patches[p].quads += votes[r][k];
      if (k != p) ev.patches[p].quads_closer_to_other_patch += votes[r][k];
    }
  }
  for (int p = 0; p < patch_count; ++p) {
    if (ev.patches[p].regions == 0) {
      ev.failures.push_back({PathFailureKind::PatchWithoutRegion, -1, p, -1,
                             "patch " + std::to_string(p) + " got no boundary region"});
    } else if (ev.patches[p].regions > 1) {
      std::string where;
      for (int r = 0; r < ev.regions; ++r)
        if (ev.patch_of_region[r] == p) where += " " + fmt(region_point[r]);
      ev.failures.push_back({PathFailureKind::PatchWithSeveralRegions, -1, p, -1,
                             "patch " + std::to_string(p) + " got " + std::to_string(ev.patches[p].regions) +
                                 " boundary regions (at" + where + ")"});
    }
  }
  // Regions must border only curves of their patch.
  std::vector<std::pair<int, int>> off;  // (region, curve)
  for (int e = 0; e < static_cast<int>(B.edges.size()); ++e) {
    const int c = ev.edge_curve[e];
    if (c < 0) continue;
    const CharacteristicCurve& cv = *curves[c].curve;
    if (cv.patch_left < 0 || cv.patch_right < 0) continue;
    for (int q : {B.edges[e].q0, B.edges[e].q1}) {
      const int r = ev.region_of_quad[q];
      const int p = ev.patch_of_region[r];
      if (p != cv.patch_left && p != cv.patch_right) off.emplace_back(r, c);
    }
  }
  std::sort(off.begin(), off.end());
  off.erase(std::unique(off.begin(), off.end()), off.end());
  for (const auto& [r, c] : off)
    ev.failures.push_back({PathFailureKind::RegionOffPatch, c, ev.patch_of_region[r], -1,
                           "region at " + fmt(region_point[r]) + " (patch " + std::to_string(ev.patch_of_region[r]) +
                               ") borders curve " + std::to_string(c) + " which does not touch that patch"});
  // No quad with all four edges on one curve's path.
  for (int q = 0; q < nq; ++q) {
    const int c = ev.edge_curve[B.quad_edges[q][0]];
    if (c < 0) continue;
    bool all = true;
    for (int k = 1; k < 4; ++k) all = all && ev.edge_curve[B.quad_edges[q][k]] == c;
    if (all)
      ev.failures.push_back({PathFailureKind::QuadEnclosedByCurve, c, -1, -1,
                             "boundary quad at " + fmt(B.pos[B.local_of[B.quads[q].nodes[0]]]) +
                                 " has all four edges on the path of curve " + std::to_string(c)});
  }
  return ev;
}

// ---- measures ---------------------------------------------------------------------------------------
double polyline_hausdorff_one_way(const Polyline& from, const Polyline& to, double spacing) {
  double worst = 0.0;
  for (int i = 0; i < from.segments(); ++i) {
    const double len = (from.b(i) - from.a(i)).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(len / spacing)));
    for (int k = 0; k <= n; ++k) worst = std::max(worst, to.distance(from.a(i) + (from.b(i) - from.a(i)) * (double(k) / n)));
  }
  if (from.segments() == 0 && !from.p.empty()) worst = to.distance(from.p[0]);
  return worst;
}

double projected_path_distance(const Boundary& B, const std::vector<int>& nodes, bool closed, const CurveInput& in,
                               int curve, const std::vector<Vec3>& junction_pos, const Domain& domain,
                               double spacing) {
  Polyline chain;
  for (int u : nodes) chain.p.push_back(domain.closest_on_curve(B.pos[u], curve));
  const CharacteristicCurve& cv = *in.curve;
  if (!cv.closed && cv.start_junction >= 0) chain.p.front() = junction_pos[cv.start_junction];
  if (!cv.closed && !closed && cv.end_junction >= 0) chain.p.back() = junction_pos[cv.end_junction];
  chain.closed = closed;
  chain.finish();
  return std::max(polyline_hausdorff_one_way(chain, in.line, spacing), polyline_hausdorff_one_way(in.line, chain, spacing));
}

}  // namespace

UnresolvedPatch parse_unresolved_patch(std::string_view name) {
  if (name == "region") return UnresolvedPatch::Region;
  if (name == "closest") return UnresolvedPatch::Closest;
  if (name == "any") return UnresolvedPatch::Any;
  throw OptionError("unresolved-patch", "unknown value '" + std::string(name) + "' (valid: region, closest, any)");
}

std::string_view unresolved_patch_name(UnresolvedPatch p) {
  switch (p) {
    case UnresolvedPatch::Region: return "region";
    case UnresolvedPatch::Closest: return "closest";
    case UnresolvedPatch::Any: return "any";
  }
  return "unknown";
}

bool leaves_curve_unresolved(PathFailureKind k) {
  return k == PathFailureKind::NoPath || k == PathFailureKind::FarFromCurve || k == PathFailureKind::ShorterThanCell;
}

const char* to_string(PathFailureKind kind) {
  switch (kind) {
    case PathFailureKind::NoPath: return "no_path";
    case PathFailureKind::JunctionWithoutNode: return "junction_without_node";
    case PathFailureKind::PatchWithoutRegion: return "patch_without_region";
    case PathFailureKind::PatchWithSeveralRegions: return "patch_with_several_regions";
    case PathFailureKind::RegionOffPatch: return "region_off_patch";
    case PathFailureKind::QuadEnclosedByCurve: return "quad_enclosed_by_curve";
    case PathFailureKind::DoublesBack: return "doubles_back";
    case PathFailureKind::FarFromCurve: return "far_from_curve";
    case PathFailureKind::ShorterThanCell: return "shorter_than_cell";
  }
  return "unknown";
}

CharacteristicNodes select_characteristic_nodes(HexMesh& mesh, const Domain& domain, const SurfaceMesh& surface,
                                                const FeatureGraph& features, const PathOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(options);
  const int nv = static_cast<int>(surface.vertices.size());
  const int ncurves = static_cast<int>(features.curves.size());
  const int npatch = features.patch_count;
  std::vector<CurveInput> curves(ncurves);
  for (int c = 0; c < ncurves; ++c) {
    const auto& cv = features.curves[c];
    if (cv.vertices.size() < 2)
      throw InvariantError("characteristic nodes: curve " + std::to_string(c) + " has fewer than two vertices");
    for (int v : cv.vertices)
      if (v < 0 || v >= nv)
        throw InvariantError("characteristic nodes: curve " + std::to_string(c) + " names surface vertex " +
                             std::to_string(v) + " of " + std::to_string(nv));
    for (int j : {cv.start_junction, cv.end_junction})
      if (j >= static_cast<int>(features.junctions.size()))
        throw InvariantError("characteristic nodes: curve " + std::to_string(c) + " names junction " + std::to_string(j));
    if (cv.patch_left >= npatch || cv.patch_right >= npatch)
      throw InvariantError("characteristic nodes: curve " + std::to_string(c) + " names a patch out of range");
    curves[c].curve = &cv;
    for (int v : cv.vertices) curves[c].line.p.push_back(surface.vertices[v]);
    curves[c].line.closed = cv.closed;
    curves[c].line.finish();
  }
  std::vector<Vec3> junction_pos;
  for (const auto& j : features.junctions) {
    if (j.vertex < 0 || j.vertex >= nv)
      throw InvariantError("characteristic nodes: a junction names surface vertex " + std::to_string(j.vertex));
    junction_pos.push_back(surface.vertices[j.vertex]);
  }

  // At each junction vertex: its triangle fan (neighbour vertices counter-clockwise seen from
  // outside; empty if the fan is not one cycle) and, as a fallback, its outward normal.
  std::vector<Vec3> junction_normal(features.junctions.size(), Vec3::Zero());
  std::vector<std::vector<int>> junction_fan(features.junctions.size());
  {
    std::vector<int> junction_of_vertex(surface.vertices.size(), -1);
    for (size_t j = 0; j < features.junctions.size(); ++j) junction_of_vertex[features.junctions[j].vertex] = static_cast<int>(j);
    std::vector<std::vector<std::pair<int, int>>> steps(features.junctions.size());
    for (const auto& t : surface.triangles) {
      const Vec3 n = (surface.vertices[t[1]] - surface.vertices[t[0]]).cross(surface.vertices[t[2]] - surface.vertices[t[0]]);
      for (int k = 0; k < 3; ++k) {
        const int v = t[k];
        if (v < 0 || v >= nv || junction_of_vertex[v] < 0) continue;
        const int j = junction_of_vertex[v];
        junction_normal[j] += n.norm() > 0 ? Vec3(n.normalized()) : Vec3(Vec3::Zero());
        steps[j].emplace_back(t[(k + 1) % 3], t[(k + 2) % 3]);
      }
    }
    for (auto& n : junction_normal) n = n.norm() > 0 ? Vec3(n.normalized()) : Vec3(Vec3::UnitZ());
    for (size_t j = 0; j < steps.size(); ++j) {
      auto& st = steps[j];
      std::sort(st.begin(), st.end());
      bool ok = !st.empty();
      for (size_t i = 1; i < st.size() && ok; ++i) ok = st[i].first != st[i - 1].first;
      std::vector<int> fan;
      if (ok) {
        int cur = st.front().first;
        for (size_t guard = 0; guard < st.size(); ++guard) {
          fan.push_back(cur);
          const auto it = std::lower_bound(st.begin(), st.end(), std::make_pair(cur, std::numeric_limits<int>::min()));
          if (it == st.end() || it->first != cur) {
            ok = false;
            break;
          }
          cur = it->second;
          if (cur == fan.front()) break;
        }
        ok = ok && cur == fan.front() && fan.size() == st.size();
      }
      if (ok) junction_fan[j] = fan;
    }
  }
  const Boundary B = make_boundary(mesh);
  std::vector<int> closest_patch_of_quad(B.quads.size());
  for (size_t q = 0; q < B.quads.size(); ++q) {
    Vec3 centre = Vec3::Zero();
    for (int v : B.quads[q].nodes) centre += 0.25 * mesh.positions[v];
    closest_patch_of_quad[q] = domain.closest_patch(centre);
  }

  // Route, re-route with the failing curves first, keep the attempt with the fewest failures.
  std::vector<int> order(ncurves);
  std::iota(order.begin(), order.end(), 0);
  std::vector<std::vector<int>> tried;
  Attempt best;
  Evaluation best_ev;
  size_t best_failures = std::numeric_limits<size_t>::max();
  int passes = 0;
  for (int pass = 0; pass < options.reroute_passes; ++pass) {
    if (std::find(tried.begin(), tried.end(), order) != tried.end()) break;
    tried.push_back(order);
    ++passes;
    Attempt at = route_all(B, curves, junction_pos, junction_normal, junction_fan, order, options, domain);
    Evaluation ev = evaluate(B, at, curves, closest_patch_of_quad, npatch);
    const size_t nf = ev.failures.size();
    if (nf < best_failures) {
      best_failures = nf;
      best = std::move(at);
      best_ev = std::move(ev);
    }
    if (best_failures == 0) break;
    // Next order: curves named by a failure, or bordering a failed patch, first.
    std::vector<char> first(ncurves, 0);
    for (const auto& f : best_ev.failures) {
      if (f.curve >= 0) first[f.curve] = 1;
      if (f.patch >= 0)
        for (int c = 0; c < ncurves; ++c)
          if (features.curves[c].patch_left == f.patch || features.curves[c].patch_right == f.patch) first[c] = 1;
    }
    std::vector<int> next;
    for (int c : order)
      if (first[c]) next.push_back(c);
    for (int c : order)
      if (!first[c]) next.push_back(c);
    order = next;
  }

  CharacteristicNodes out;
  PathReport& rep = out.report;
  rep.cell_size_world = B.h;
  rep.boundary_nodes = static_cast<int>(B.node_of.size());
  rep.boundary_quads = static_cast<int>(B.quads.size());
  rep.regions = best_ev.regions;
  rep.routing_passes = passes;
  rep.patches = best_ev.patches;
  rep.failures = best_ev.failures;

  // Roles.
  mesh.constraints.assign(mesh.positions.size(), NodeConstraint{});
  for (size_t q = 0; q < B.quads.size(); ++q) {
    const int p = best_ev.patch_of_region[best_ev.region_of_quad[q]];
    for (int v : B.quads[q].nodes) mesh.constraints[v] = {NodeRole::Surface, p};
  }
  out.paths.resize(ncurves);
  rep.curves.resize(ncurves);
  const double spacing = options.hausdorff_spacing_cells * B.h;
  for (int c = 0; c < ncurves; ++c) {
    CharacteristicPath& path = out.paths[c];
    path.curve = c;
    path.closed = best.closed[c] != 0;
    for (int u : best.path[c]) path.nodes.push_back(B.node_of[u]);
    for (int v : path.nodes) mesh.constraints[v] = {NodeRole::Curve, c};
    CurvePathReport& cr = rep.curves[c];
    cr.curve = c;
    cr.node_count = static_cast<int>(path.nodes.size());
    if (path.nodes.empty()) continue;
    Polyline pp;
    for (int v : path.nodes) pp.p.push_back(mesh.positions[v]);
    pp.closed = path.closed;
    pp.finish();
    cr.hausdorff_path_to_curve_world = polyline_hausdorff_one_way(pp, curves[c].line, spacing);
    cr.hausdorff_curve_to_path_world = polyline_hausdorff_one_way(curves[c].line, pp, spacing);
    if (!path.closed && !curves[c].line.closed) {
      double run_max = -kInf;
      for (int v : path.nodes) {
        double t = 0.0;
        curves[c].line.distance(mesh.positions[v], &t);
        run_max = std::max(run_max, t);
        if (run_max - t > 1.5 * B.h_near(mesh.positions[v])) {
          rep.failures.push_back({PathFailureKind::DoublesBack, c, -1, -1,
                                  "path of curve " + std::to_string(c) + " runs backwards at " +
                                      fmt(mesh.positions[v])});
          break;
        }
      }
    }
  }
  // Unresolved curves (no path) are absent at this resolution: a junction keeps its node only if
  // a curve with a path ends there (two pinned nodes a cell apart for the ends of a curve shorter
  // than a cell cannot both be honoured by one outer face).
  std::vector<char> resolved(ncurves, 0);
  for (int c = 0; c < ncurves; ++c) resolved[c] = out.paths[c].nodes.empty() ? 0 : 1;
  std::vector<char> junction_kept(features.junctions.size(), 0);
  for (int c = 0; c < ncurves; ++c) {
    if (!resolved[c]) {
      const Polyline& pl = curves[c].line;
      const bool loop = pl.closed || (features.curves[c].start_junction >= 0 &&
                                          features.curves[c].start_junction == features.curves[c].end_junction);
      const double ends = pl.closed ? 0.0 : (pl.p.back() - pl.p.front()).norm();
      rep.unresolved.push_back({c, pl.length, ends});
      const double span = loop || ends <= 0.0 ? pl.length / 3.0 : ends;
      const double suggestion = std::min(0.5 * span, 0.5 * B.h_near(pl.at(0.5 * pl.length)));
      if (suggestion > 0.0 && (rep.suggested_cell_size_world == 0.0 || suggestion < rep.suggested_cell_size_world))
        rep.suggested_cell_size_world = suggestion;
      continue;
    }
    for (int j : {features.curves[c].start_junction, features.curves[c].end_junction})
      if (j >= 0) junction_kept[j] = 1;
  }
  out.junction_nodes.assign(features.junctions.size(), -1);
  for (size_t j = 0; j < features.junctions.size(); ++j) {
    const int u = best.junction_node[j];
    if (u < 0) continue;
    if (!junction_kept[j] && options.release_unresolved_junctions) {
      ++rep.released_junctions;  // the node keeps the Surface role of its region
      continue;
    }
    out.junction_nodes[j] = B.node_of[u];
    mesh.constraints[B.node_of[u]] = {NodeRole::Junction, static_cast<int>(j)};
  }
  // A region that an unresolved curve should have split spans the patches on both sides, but got
  // one of them: its nodes go to the closest of the patches joined by unresolved curves (not
  // across a resolved path: nodes next to a path keep the region's patch, as they are meant to).
  if (!rep.unresolved.empty() && npatch > 0 && options.unresolved_patch != UnresolvedPatch::Region) {
    std::vector<int> group(npatch);
    std::iota(group.begin(), group.end(), 0);
    bool any = false;
    for (const auto& u : rep.unresolved) {
      const CharacteristicCurve& cv = features.curves[u.curve];
      if (cv.patch_left < 0 || cv.patch_right < 0 || cv.patch_left == cv.patch_right) continue;
      const int a = find_root(group, cv.patch_left), b = find_root(group, cv.patch_right);
      if (a != b) group[std::max(a, b)] = std::min(a, b), any = true;
    }
    std::vector<int> group_size(npatch, 0);
    for (int p = 0; p < npatch; ++p) ++group_size[find_root(group, p)];
    for (int u = 0; any && u < static_cast<int>(B.node_of.size()); ++u) {
      const int v = B.node_of[u];
      const NodeConstraint c = mesh.constraints[v];
      if (c.role != NodeRole::Surface || c.id < 0 || group_size[find_root(group, c.id)] < 2) continue;
      bool beside_path = false;
      for (int i = B.adj_begin[u]; i < B.adj_begin[u + 1] && !beside_path; ++i)
        beside_path = mesh.constraints[B.node_of[B.adj[i].first]].role != NodeRole::Surface;
      if (beside_path) continue;
      if (options.unresolved_patch == UnresolvedPatch::Any) {
        mesh.constraints[v] = {NodeRole::Surface, -1};
        ++rep.repatched_nodes;
        continue;
      }
      const int q = domain.closest_patch(mesh.positions[v]);
      if (q >= 0 && q < npatch && q != c.id && find_root(group, q) == find_root(group, c.id)) {
        mesh.constraints[v] = {NodeRole::Surface, q};
        ++rep.repatched_nodes;
      }
    }
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace hf
