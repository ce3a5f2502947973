#include "src/adaptive_primitive_mesh.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <string>
#include <thread>

#include "src/common/errors.hpp"
#include "src/common/parallel.hpp"
#include "src/common/text.hpp"
#include "src/quality.hpp"

namespace hf {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr std::uint8_t kKept = 1;
constexpr std::uint8_t kAdded = 2;
constexpr std::uint8_t kRemoved = 4;
constexpr std::uint8_t kInsideKnown = 8;
constexpr std::uint8_t kEntirelyInside = 16;

// The three faces (ids into kHexFaces) that hold each corner.
const std::array<std::array<int, 3>, 8>& corner_faces() {
  static const std::array<std::array<int, 3>, 8> t = [] {
    std::array<std::array<int, 3>, 8> out{};
    for (int c = 0; c < 8; ++c) {
      int n = 0;
      for (int f = 0; f < 6; ++f)
        for (int k = 0; k < 4; ++k)
          if (kHexFaces[f][k] == c) out[c][n++] = f;
    }
    return out;
  }();
  return t;
}

struct Incidence {
  std::vector<int> start;  // node v's hexes are hexes[start[v] .. start[v + 1])
  std::vector<int> hexes;
};

Incidence node_hexes(const HexMesh& m) {
  Incidence inc;
  inc.start.assign(m.node_count() + 1, 0);
  for (const Hex& h : m.hexes)
    for (int v : h) ++inc.start[v + 1];
  for (int v = 0; v < m.node_count(); ++v) inc.start[v + 1] += inc.start[v];
  inc.hexes.resize(inc.start.back());
  std::vector<int> fill(inc.start.begin(), inc.start.end() - 1);
  for (int h = 0; h < m.hex_count(); ++h)
    for (int v : m.hexes[h]) inc.hexes[fill[v]++] = h;
  return inc;
}

bool has_node(const Hex& h, int v) { return std::find(h.begin(), h.end(), v) != h.end(); }

// Face f of hex h and the hex across it (-1 on the box): the grid is conforming, so the hex that
// holds all four nodes is the one.
std::vector<std::array<int, 6>> face_neighbours(const HexMesh& m, const Incidence& inc) {
  std::vector<std::array<int, 6>> nb(m.hexes.size());
  for (int h = 0; h < m.hex_count(); ++h)
    for (int f = 0; f < 6; ++f) {
      const Hex& hx = m.hexes[h];
      const int a = hx[kHexFaces[f][0]], b = hx[kHexFaces[f][1]], c = hx[kHexFaces[f][2]], d = hx[kHexFaces[f][3]];
      int other = -1;
      for (int i = inc.start[a]; i < inc.start[a + 1] && other < 0; ++i) {
        const int o = inc.hexes[i];
        if (o != h && has_node(m.hexes[o], b) && has_node(m.hexes[o], c) && has_node(m.hexes[o], d)) other = o;
      }
      nb[h][f] = other;
    }
  return nb;
}

struct Cells {
  const Domain& domain;
  const RefinedGrid& g;
  const Incidence& inc;
  const std::vector<std::array<int, 6>>& nb;
  double gap_cells;
  std::vector<Vec3> lo, hi, centre;  // per hex: bounding box and mean of the corners

  double size(int h) const { return g.cell_size_world[h]; }
  double gap(int h) const { return gap_cells * size(h); }
};

// Kept iff entirely inside and at least the gap away from the surface; the same two-tier test as
// the uniform grid's (the distance field decides most cells, the exact box test the rest), on each
// hex's bounding box (transition hexes are frusta inside it).
void classify(const Cells& c, int threads, std::vector<std::uint8_t>& state, long& by_sdf, long& exact) {
  const double err = std::max(0.0, c.domain.distance_error_world());
  const double band = c.domain.band_width_world();
  std::vector<std::uint8_t> decided_by_sdf(state.size(), 0);
  parallel_for(static_cast<long>(state.size()), threads, [&](long h) {
    const int hx = static_cast<int>(h);
    const Vec3 lo = c.lo[hx] - Vec3::Constant(c.gap(hx)), hi = c.hi[hx] + Vec3::Constant(c.gap(hx));
    const double radius = 0.5 * (hi - lo).norm() + 0.5 * (c.hi[hx] + c.lo[hx] - 2.0 * c.centre[hx]).norm();
    const double s = c.domain.signed_distance(c.centre[hx]);
    const double lb = std::min(std::abs(s), band) - err;
    std::uint8_t st = 0;
    if (s > 0.0 && lb > 0.0) {
      decided_by_sdf[h] = 1;  // surely outside
    } else if (s < 0.0 && lb > radius) {
      decided_by_sdf[h] = 1;  // a ball around the grown box misses the surface: inside iff the centre is
      if (c.domain.inside(c.centre[hx])) st = kKept;
    } else if (!c.domain.box_intersects_surface(lo, hi) && c.domain.inside(c.centre[hx])) {
      st = kKept;
    }
    state[h] = st;
  });
  by_sdf = std::count(decided_by_sdf.begin(), decided_by_sdf.end(), 1);
  exact = static_cast<long>(state.size()) - by_sdf;
}

// ---- manifold repair on any conforming hex mesh -----------------------------------------------------
// The boundary of the kept cells is a 2-manifold at node v iff, among the hexes around v, the kept
// ones are connected through faces holding v, and so are the others (with the outside of the box as
// one more "other"): the link of v is then a disk. This also rules out edge contacts. Badness =
// extra components; a flip must lower it.
struct Repairer {
  const Cells& c;
  std::vector<std::uint8_t>& state;
  long added = 0, removed = 0;

  bool kept(int h, int flipped) const { return ((state[h] & kKept) != 0) != (h == flipped); }

  int badness(int v, int flipped = -1) const {
    const int b = c.inc.start[v], e = c.inc.start[v + 1];
    const int n = e - b;
    int parent[64];
    if (n + 1 > 64) return 0;  // never on a graded grid (at most 32 hexes share a node)
    for (int i = 0; i <= n; ++i) parent[i] = i;
    auto find = [&](int i) {
      while (parent[i] != i) i = parent[i] = parent[parent[i]];
      return i;
    };
    auto index_of = [&](int h) {
      for (int i = 0; i < n; ++i)
        if (c.inc.hexes[b + i] == h) return i;
      return -1;
    };
    bool outside = false;
    for (int i = 0; i < n; ++i) {
      const int h = c.inc.hexes[b + i];
      const Hex& hx = c.g.mesh.hexes[h];
      const int corner = static_cast<int>(std::find(hx.begin(), hx.end(), v) - hx.begin());
      for (int f : corner_faces()[corner]) {
        const int o = c.nb[h][f];
        int j;
        bool same;
        if (o < 0) {
          j = n;
          same = !kept(h, flipped);
          outside = true;
        } else {
          j = index_of(o);
          if (j < 0) continue;
          same = kept(h, flipped) == kept(o, flipped);
        }
        if (same) parent[find(i)] = find(j);
      }
    }
    int comps_kept = 0, comps_other = 0;
    for (int i = 0; i < n; ++i)
      if (find(i) == i) (kept(c.inc.hexes[b + i], flipped) ? comps_kept : comps_other) += 1;
    if (outside && find(n) == n) comps_other += 1;
    return (comps_kept > 0 ? comps_kept - 1 : 0) + (comps_other > 0 ? comps_other - 1 : 0);
  }

  bool entirely_inside(int h) {
    std::uint8_t& st = state[h];
    if (!(st & kInsideKnown)) {
      const bool in = !c.domain.box_intersects_surface(c.lo[h], c.hi[h]) && c.domain.inside(c.centre[h]);
      st |= kInsideKnown;
      if (in) st |= kEntirelyInside;
    }
    return st & kEntirelyInside;
  }

  // One flip around v that lowers its badness (phase 1: add cells entirely inside or remove, each
  // cell once; phase 2: remove only, so the loop ends). Returns the hex flipped or -1.
  int flip(int v, int phase) {
    const int current = badness(v);
    if (current == 0) return -1;
    struct Choice {
      int badness;
      double cost;
      int removal;
      int hex;
    };
    bool have = false;
    Choice best{};
    for (int i = c.inc.start[v]; i < c.inc.start[v + 1]; ++i) {
      const int h = c.inc.hexes[i];
      const std::uint8_t st = state[h];
      const bool filled = st & kKept;
      if (filled && phase == 1 && (st & kAdded)) continue;
      if (!filled && (phase == 2 || (st & kRemoved))) continue;
      if (!filled && !entirely_inside(h)) continue;
      const int nb = badness(v, h);
      if (phase == 1 && nb >= current) continue;
      const double depth = -c.domain.signed_distance(c.centre[h]);
      const double tau = 0.5 * c.size(h) + c.gap(h);
      const Choice ch{nb, filled ? std::max(0.0, depth) : std::max(0.0, tau - depth), filled ? 1 : 0, h};
      auto less = [](const Choice& a, const Choice& o) {
        if (a.badness != o.badness) return a.badness < o.badness;
        if (a.cost != o.cost) return a.cost < o.cost;
        if (a.removal != o.removal) return a.removal < o.removal;
        return a.hex < o.hex;
      };
      if (!have || less(ch, best)) {
        best = ch;
        have = true;
      }
    }
    if (!have) return -1;
    std::uint8_t& st = state[best.hex];
    if (best.removal) {
      st = static_cast<std::uint8_t>((st & ~kKept) | kRemoved);
      ++removed;
    } else {
      st = static_cast<std::uint8_t>(st | kKept | kAdded);
      ++added;
    }
    return best.hex;
  }

  // Nodes of kept hexes that are not manifold, ascending.
  std::vector<int> bad_nodes() const {
    std::vector<int> out;
    for (int v = 0; v < c.g.mesh.node_count(); ++v) {
      bool touches = false;
      for (int i = c.inc.start[v]; i < c.inc.start[v + 1] && !touches; ++i) touches = state[c.inc.hexes[i]] & kKept;
      if (touches && badness(v)) out.push_back(v);
    }
    return out;
  }

  int repair(int& found) {
    std::vector<int> work = bad_nodes();
    found = static_cast<int>(work.size());
    int phase = 1, rounds = 0;
    constexpr int kPhase1Rounds = 64;
    while (!work.empty()) {
      ++rounds;
      std::vector<int> next, deferred;
      bool flipped = false;
      for (int v : work) {
        if (!badness(v)) continue;
        const int h = flip(v, phase);
        if (h < 0) {
          deferred.push_back(v);
          continue;
        }
        flipped = true;
        for (int u : c.g.mesh.hexes[h]) next.push_back(u);
      }
      if ((!flipped || rounds >= kPhase1Rounds) && phase == 1) phase = 2;
      else if (!flipped && phase == 2) break;  // nothing left to remove: reported as an invariant error
      next.insert(next.end(), deferred.begin(), deferred.end());
      std::sort(next.begin(), next.end());
      next.erase(std::unique(next.begin(), next.end()), next.end());
      work.clear();
      for (int v : next)
        if (badness(v)) work.push_back(v);
    }
    return rounds;
  }
};

// Face-connected components of the hexes where member(h) holds; label[h] = component + 1 or 0.
template <class Member>
int label_components(const std::vector<std::array<int, 6>>& nb, Member member, std::vector<int>& label) {
  label.assign(nb.size(), 0);
  int comps = 0;
  std::vector<int> queue;
  for (int s = 0; s < static_cast<int>(nb.size()); ++s) {
    if (label[s] || !member(s)) continue;
    label[s] = ++comps;
    queue.assign(1, s);
    for (size_t q = 0; q < queue.size(); ++q)
      for (int o : nb[queue[q]])
        if (o >= 0 && !label[o] && member(o)) {
          label[o] = comps;
          queue.push_back(o);
        }
  }
  return comps;
}

struct Topology {
  ExpectedTopology topo;
  int euler = 0;
};

// Components, cavities and genus of the kept hexes (genus = shells - chi / 2 per component, as on
// the uniform grid).
Topology count_topology(const HexMesh& m, const std::vector<std::array<int, 6>>& nb, const std::vector<std::uint8_t>& state) {
  std::vector<int> solid, bg;
  const int nsolid = label_components(nb, [&](int h) { return (state[h] & kKept) != 0; }, solid);
  int nbg = label_components(nb, [&](int h) { return (state[h] & kKept) == 0; }, bg);
  // Everything on the box is one exterior (connected around the outside).
  std::vector<int> bg_root(nbg + 1);
  std::iota(bg_root.begin(), bg_root.end(), 0);
  int exterior = 0;
  for (int h = 0; h < m.hex_count(); ++h)
    if (bg[h])
      for (int o : nb[h])
        if (o < 0) {
          if (!exterior) exterior = bg[h];
          bg_root[bg[h]] = exterior;
        }
  int distinct_bg = 0;
  for (int b = 1; b <= nbg; ++b) distinct_bg += bg_root[b] == b;
  std::vector<long> F(nsolid + 1, 0);
  std::vector<std::vector<std::pair<int, int>>> edges(nsolid + 1);
  std::vector<std::vector<int>> verts(nsolid + 1);
  std::vector<std::pair<int, int>> shells;
  for (int h = 0; h < m.hex_count(); ++h) {
    const int s = solid[h];
    if (!s) continue;
    for (int f = 0; f < 6; ++f) {
      const int o = nb[h][f];
      if (o >= 0 && solid[o]) continue;
      ++F[s];
      shells.emplace_back(s, o >= 0 ? bg_root[bg[o]] : exterior);
      for (int k = 0; k < 4; ++k) {
        const int a = m.hexes[h][kHexFaces[f][k]], b = m.hexes[h][kHexFaces[f][(k + 1) % 4]];
        edges[s].emplace_back(std::min(a, b), std::max(a, b));
        verts[s].push_back(a);
      }
    }
  }
  std::sort(shells.begin(), shells.end());
  shells.erase(std::unique(shells.begin(), shells.end()), shells.end());
  Topology out;
  out.topo.components = nsolid;
  out.topo.cavities = std::max(0, distinct_bg - 1);
  std::vector<int> shells_of(nsolid + 1, 0);
  for (const auto& p : shells) ++shells_of[p.first];
  for (int s = 1; s <= nsolid; ++s) {
    auto& e = edges[s];
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
    auto& v = verts[s];
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    const long chi = static_cast<long>(v.size()) - static_cast<long>(e.size()) + F[s];
    if (chi % 2 != 0)
      throw InvariantError("adaptive primitive mesh: boundary of component " + std::to_string(s - 1) +
                           " has odd Euler characteristic " + std::to_string(chi));
    out.euler += static_cast<int>(chi);
    out.topo.genus += static_cast<int>(shells_of[s] - chi / 2);
  }
  return out;
}

// Hexes holding material (the centre inside, or the surface within reach of the cell) with no kept
// hex within two node rings: where the kept cells lost a thin part.
std::vector<int> thin_hexes(const Cells& c, const std::vector<std::uint8_t>& state) {
  const HexMesh& m = c.g.mesh;
  std::vector<std::uint8_t> near(m.node_count(), 0);
  for (int ring = 0; ring < 2; ++ring) {
    std::vector<std::uint8_t> next = near;
    for (int h = 0; h < m.hex_count(); ++h) {
      bool touch = ring == 0 ? (state[h] & kKept) != 0 : false;
      if (ring > 0)
        for (int v : m.hexes[h]) touch = touch || near[v];
      if (touch)
        for (int v : m.hexes[h]) next[v] = 1;
    }
    near.swap(next);
  }
  const double err = std::max(0.0, c.domain.distance_error_world());
  std::vector<int> out;
  for (int h = 0; h < m.hex_count(); ++h) {
    if (state[h] & kKept) continue;
    bool close = false;
    for (int v : m.hexes[h]) close = close || near[v];
    if (close) continue;
    const double s = c.domain.signed_distance(c.centre[h]);
    if (s < 0.0 || s <= 0.5 * (c.hi[h] - c.lo[h]).norm() + err) out.push_back(h);
  }
  return out;
}

}  // namespace

PrimitiveMesh build_adaptive_primitive_mesh(const Domain& domain, const ExpectedTopology& expected,
                                            const RefinedGrid& grid, const GridOptions& options,
                                            const ProgressFn& progress, std::vector<RefinePlace>* places) {
  if (!std::isfinite(options.gap_cells) || options.gap_cells < 0.0 || options.gap_cells > 4.0)
    throw OptionError("gap_cells", "must be in [0, 4] cells, got " + fmt(options.gap_cells));
  if (options.min_component_cells < 1)
    throw OptionError("min_component_cells", "must be >= 1, got " + std::to_string(options.min_component_cells));
  const HexMesh& m = grid.mesh;
  if (grid.cell_size_world.size() != m.hexes.size())
    throw InvariantError("adaptive primitive mesh: the refined grid has no size for every hex");
  PrimitiveMesh out;
  out.grid = grid.grid;
  PrimitiveMeshReport& rep = out.report;
  rep.expected = expected;
  rep.cells_total = m.hex_count();
  report_progress(progress, "grid", 0.0, "classifying " + std::to_string(rep.cells_total) + " cells of the refined grid");

  auto t0 = Clock::now();
  const Incidence inc = node_hexes(m);
  const auto nb = face_neighbours(m, inc);
  Cells c{domain, grid, inc, nb, options.gap_cells, {}, {}, {}};
  c.lo.resize(m.hexes.size());
  c.hi.resize(m.hexes.size());
  c.centre.resize(m.hexes.size());
  for (int h = 0; h < m.hex_count(); ++h) {
    Vec3 lo = m.positions[m.hexes[h][0]], hi = lo, sum = Vec3::Zero();
    for (int v : m.hexes[h]) {
      lo = lo.cwiseMin(m.positions[v]);
      hi = hi.cwiseMax(m.positions[v]);
      sum += m.positions[v];
    }
    c.lo[h] = lo;
    c.hi[h] = hi;
    c.centre[h] = sum / 8.0;
  }
  std::vector<std::uint8_t> state(m.hexes.size(), 0);
  int threads = options.thread_count > 0 ? options.thread_count : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(1, std::min<int>(threads, static_cast<int>(std::max(1L, rep.cells_total / 4096))));
  classify(c, threads, state, rep.cells_by_distance_field, rep.cells_tested_exactly);
  for (auto s : state) rep.cells_kept_by_classification += s & kKept;
  rep.classify_seconds = seconds_since(t0);
  report_progress(progress, "grid", 0.7, "repairing");

  t0 = Clock::now();
  Repairer r{c, state};
  rep.repair_rounds = r.repair(rep.non_manifold_vertices_found);
  rep.repair_cells_added = r.added;
  rep.repair_cells_removed = r.removed;
  if (!r.bad_nodes().empty()) throw InvariantError("adaptive primitive mesh: manifold repair left non-manifold nodes");
  {
    std::vector<int> label;
    const int comps = label_components(nb, [&](int h) { return (state[h] & kKept) != 0; }, label);
    std::vector<long> size(comps + 1, 0);
    for (int l : label) size[l] += l > 0;
    for (int h = 0; h < m.hex_count(); ++h)
      if (label[h] && size[label[h]] < options.min_component_cells) state[h] = static_cast<std::uint8_t>(state[h] & ~kKept);
    for (int s = 1; s <= comps; ++s)
      if (size[s] < options.min_component_cells) {
        ++rep.specks_dropped;
        rep.speck_cells_dropped += size[s];
      }
  }
  rep.repair_seconds = seconds_since(t0);
  report_progress(progress, "grid", 0.8, "topology");

  t0 = Clock::now();
  const Topology topo = count_topology(m, nb, state);
  rep.found = topo.topo;
  rep.boundary_euler_characteristic = topo.euler;
  rep.topology_seconds = seconds_since(t0);
  const bool mismatch = (expected.components >= 0 && expected.components != topo.topo.components) ||
                        (expected.cavities >= 0 && expected.cavities != topo.topo.cavities) ||
                        (expected.genus >= 0 && expected.genus != topo.topo.genus);
  if (mismatch) {
    const std::vector<int> thin = thin_hexes(c, state);
    double finest = 0.0;
    Box3 where_box;
    for (int h : thin) {
      const double s = c.size(h) / 3.0;
      finest = finest > 0.0 ? std::min(finest, s) : s;
      where_box.extend(c.lo[h]);
      where_box.extend(c.hi[h]);
      if (places) places->push_back({c.centre[h], s});
    }
    std::string what = "the primitive mesh does not have the domain's topology on the adaptive grid:";
    auto diff = [&](const char* name, int got, int want) {
      if (want >= 0 && got != want)
        what += std::string(" ") + name + " " + std::to_string(got) + " (domain: " + std::to_string(want) + ")";
    };
    diff("components", topo.topo.components, expected.components);
    diff("cavities", topo.topo.cavities, expected.cavities);
    diff("genus", topo.topo.genus, expected.genus);
    const std::string where = thin.empty() ? "no thin place found" :
        std::to_string(thin.size()) + " cell(s) with material but no kept cell near, within " + fmt(where_box.lo) +
            " .. " + fmt(where_box.hi);
    if (!(finest > 0.0)) {
      double smallest = grid.grid.cell_size_world;
      for (double s : grid.cell_size_world) smallest = std::min(smallest, s);
      finest = smallest / 3.0;
    }
    finest = round_down_3(finest);
    throw TopologyError(what, where, "--finest-cell-size " + fmt(finest) + " (or a smaller --gap)", finest);
  }
  report_progress(progress, "grid", 0.9, "building hexes");

  t0 = Clock::now();
  std::vector<int> node(m.node_count(), -1);
  for (int h = 0; h < m.hex_count(); ++h)
    if (state[h] & kKept)
      for (int v : m.hexes[h]) node[v] = 0;
  for (int v = 0; v < m.node_count(); ++v)
    if (node[v] == 0) {
      node[v] = out.mesh.node_count();
      out.mesh.positions.push_back(m.positions[v]);
    }
  for (int h = 0; h < m.hex_count(); ++h) {
    if (!(state[h] & kKept)) continue;
    Hex hx;
    for (int k = 0; k < 8; ++k) hx[k] = node[m.hexes[h][k]];
    out.mesh.hexes.push_back(hx);
    out.cell_size_world.push_back(grid.cell_size_world[h]);
  }
  out.mesh.constraints.assign(out.mesh.positions.size(), NodeConstraint{});
  out.mesh.layer.assign(out.mesh.hexes.size(), HexLayer::Primitive);
  rep.cells_kept = out.mesh.hex_count();
  rep.mesh_seconds = seconds_since(t0);
  report_progress(progress, "grid", 1.0, std::to_string(rep.cells_kept) + " hexes");
  return out;
}

}  // namespace hf
