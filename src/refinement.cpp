#include "src/refinement.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "src/common/errors.hpp"
#include "src/quality.hpp"

namespace hf {
namespace {

using Point = std::array<int, 3>;       // integer sixths of a cell, or lattice units
using TemplateHex = std::array<Point, 8>;
using Template = std::vector<TemplateHex>;

// The unit-cube position of each corner, in src/hex_mesh.hpp's order.
constexpr std::array<Point, 8> kCorner = {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                            {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}};
constexpr int kSix = 6;

int corner_index(int x, int y, int z) {
  for (int c = 0; c < 8; ++c)
    if (kCorner[c][0] == x && kCorner[c][1] == y && kCorner[c][2] == z) return c;
  return -1;
}

// ---- markings ---------------------------------------------------------------------------------
// Allowed: nothing, one corner, the two corners of an edge, the four of a face, all eight.
std::vector<int> allowed_masks() {
  std::vector<int> out{0, 255};
  for (int c = 0; c < 8; ++c) out.push_back(1 << c);
  for (const auto& e : kHexEdges) out.push_back(1 << e[0] | 1 << e[1]);
  for (const auto& f : kHexFaces) out.push_back(1 << f[0] | 1 << f[1] | 1 << f[2] | 1 << f[3]);
  return out;
}

const std::array<std::uint8_t, 256>& closure_table() {
  static const std::array<std::uint8_t, 256> table = [] {
    std::array<std::uint8_t, 256> t{};
    const std::vector<int> allowed = allowed_masks();
    for (int m = 0; m < 256; ++m) {
      int best = 255;
      for (int a : allowed)
        if ((a & m) == m && __builtin_popcount(a) < __builtin_popcount(best)) best = a;
      t[m] = static_cast<std::uint8_t>(best);
    }
    return t;
  }();
  return table;
}

// ---- the 48 symmetries of the cube, acting on [0, 6]^3 --------------------------------------------
struct Symmetry {
  std::array<int, 3> axis;  // q[a] = p[axis[a]], flipped when flip[a]
  std::array<bool, 3> flip;
  bool reverses = false;    // odd: hexes must be re-ordered to keep a positive volume
  Point apply(const Point& p, int side) const {
    Point q;
    for (int a = 0; a < 3; ++a) q[a] = flip[a] ? side - p[axis[a]] : p[axis[a]];
    return q;
  }
};

std::vector<Symmetry> symmetries() {
  std::vector<Symmetry> out;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  const bool odd_perm[6] = {false, true, true, false, false, true};
  for (int p = 0; p < 6; ++p)
    for (int f = 0; f < 8; ++f) {
      Symmetry s;
      s.axis = {perms[p][0], perms[p][1], perms[p][2]};
      s.flip = {(f & 1) != 0, (f & 2) != 0, (f & 4) != 0};
      s.reverses = odd_perm[p] != (__builtin_popcount(f) % 2 == 1);
      out.push_back(s);
    }
  return out;
}

int map_mask(const Symmetry& s, int mask) {
  int out = 0;
  for (int c = 0; c < 8; ++c)
    if (mask >> c & 1) {
      const Point q = s.apply(kCorner[c], 1);
      out |= 1 << corner_index(q[0], q[1], q[2]);
    }
  return out;
}

// ---- canonical templates, in sixths ------------------------------------------------------------
// A quad of a cross-section, swept along the third axis. v0 -> v1 is the edge it is refined at ("from",
// three segments along the sweep), v3 -> v2 the opposite edge ("to", one segment).
enum class Sweep { Thirds, Single, Transition };
struct SweptQuad {
  std::array<std::array<int, 2>, 4> v;
  Sweep sweep;
};

// Section coordinates (u, w) and sweep coordinate x to a point, given which axis each is.
Point assemble(int sweep_axis, int u_axis, int w_axis, int x, int u, int w) {
  Point p{};
  p[sweep_axis] = x;
  p[u_axis] = u;
  p[w_axis] = w;
  return p;
}

// Bilinear point of the quad at s in {0, 1/2, 1} (given as 0, 1, 2 halves) and t in {0, 1}: exact in
// sixths for every template below (checked).
std::array<int, 2> quad_point(const SweptQuad& q, int s_halves, int t) {
  const auto& from = t ? q.v[1] : q.v[0];
  const auto& to = t ? q.v[2] : q.v[3];
  std::array<int, 2> r{};
  for (int a = 0; a < 2; ++a) {
    const int twice = (2 - s_halves) * from[a] + s_halves * to[a];
    if (twice % 2 != 0) throw InvariantError("refinement template: a node off the sixths lattice");
    r[a] = twice / 2;
  }
  return r;
}

void sweep_quad(const SweptQuad& q, int sweep_axis, int u_axis, int w_axis, Template& out) {
  auto at = [&](int x, int s_halves, int t) {
    const auto uv = quad_point(q, s_halves, t);
    return assemble(sweep_axis, u_axis, w_axis, x, uv[0], uv[1]);
  };
  auto slab = [&](int x0, int x1) {
    TemplateHex h;
    for (int k = 0; k < 4; ++k) {
      const auto& p = q.v[k];
      h[k] = assemble(sweep_axis, u_axis, w_axis, x0, p[0], p[1]);
      h[4 + k] = assemble(sweep_axis, u_axis, w_axis, x1, p[0], p[1]);
    }
    out.push_back(h);
  };
  switch (q.sweep) {
    case Sweep::Single:
      slab(0, kSix);
      break;
    case Sweep::Thirds:
      for (int i = 0; i < 3; ++i) slab(2 * i, 2 * i + 2);
      break;
    case Sweep::Transition: {
      // Three segments at s = 0 to one at s = 1 (Schneiders' 3-to-1 quad transition), in (x, s),
      // s in halves; each quad swept across t in [0, 1].
      const int quads[4][4][2] = {{{0, 0}, {2, 0}, {2, 1}, {0, 2}},
                                  {{2, 0}, {4, 0}, {4, 1}, {2, 1}},
                                  {{4, 0}, {6, 0}, {6, 2}, {4, 1}},
                                  {{2, 1}, {4, 1}, {6, 2}, {0, 2}}};
      for (const auto& qd : quads) {
        TemplateHex h;
        for (int k = 0; k < 4; ++k) {
          h[k] = at(qd[k][0], qd[k][1], 0);
          h[4 + k] = at(qd[k][0], qd[k][1], 1);
        }
        out.push_back(h);
      }
      break;
    }
  }
}

double template_volume(const TemplateHex& h) {
  HexCorners x;
  for (int k = 0; k < 8; ++k) x[k] = Vec3(h[k][0], h[k][1], h[k][2]);
  return hex_volume(x);
}

// Puts the corners in the order of a positive volume (the sweeps above fix only the topology).
void orient(Template& t) {
  for (TemplateHex& h : t)
    if (template_volume(h) < 0.0) h = {h[0], h[3], h[2], h[1], h[4], h[7], h[6], h[5]};
}

Template cube_of(int x0, int y0, int z0, int side) {
  TemplateHex h;
  for (int c = 0; c < 8; ++c)
    h[c] = {x0 + side * kCorner[c][0], y0 + side * kCorner[c][1], z0 + side * kCorner[c][2]};
  return {h};
}

// Corner 0 marked.
Template corner_template() {
  Template t = cube_of(0, 0, 0, 2);
  t.push_back({{{2, 0, 0}, {6, 0, 0}, {6, 6, 0}, {2, 2, 0}, {2, 0, 2}, {6, 0, 6}, {6, 6, 6}, {2, 2, 2}}});
  t.push_back({{{0, 2, 0}, {2, 2, 0}, {6, 6, 0}, {0, 6, 0}, {0, 2, 2}, {2, 2, 2}, {6, 6, 6}, {0, 6, 6}}});
  t.push_back({{{0, 0, 2}, {2, 0, 2}, {2, 2, 2}, {0, 2, 2}, {0, 0, 6}, {6, 0, 6}, {6, 6, 6}, {0, 6, 6}}});
  return t;
}

// Corners 0 and 1 marked (the edge along x at y = z = 0): the corner template's section in (y, z),
// swept along x.
Template edge_template() {
  Template t;
  sweep_quad({{{{0, 0}, {2, 0}, {2, 2}, {0, 2}}}, Sweep::Thirds}, 0, 1, 2, t);
  sweep_quad({{{{2, 0}, {2, 2}, {6, 6}, {6, 0}}}, Sweep::Transition}, 0, 1, 2, t);
  sweep_quad({{{{0, 2}, {2, 2}, {6, 6}, {0, 6}}}, Sweep::Transition}, 0, 1, 2, t);
  return t;
}

// Corners 0..3 marked (the face z = 0): the edge template's face pattern in (x, z), swept along y.
Template face_template() {
  Template t;
  for (int i = 0; i < 3; ++i)
    sweep_quad({{{{2 * i, 0}, {2 * i + 2, 0}, {2 * i + 2, 2}, {2 * i, 2}}}, Sweep::Thirds}, 1, 0, 2, t);
  sweep_quad({{{{0, 2}, {2, 2}, {2, 4}, {0, 6}}}, Sweep::Transition}, 1, 0, 2, t);
  sweep_quad({{{{2, 2}, {4, 2}, {4, 4}, {2, 4}}}, Sweep::Transition}, 1, 0, 2, t);
  sweep_quad({{{{4, 2}, {6, 2}, {6, 6}, {4, 4}}}, Sweep::Transition}, 1, 0, 2, t);
  sweep_quad({{{{2, 4}, {4, 4}, {6, 6}, {0, 6}}}, Sweep::Single}, 1, 0, 2, t);
  return t;
}

struct TemplateTable {
  std::array<Template, 256> hexes;          // empty where the mask needs closing
  std::array<RefinedCellKind, 256> kind{};
};

const TemplateTable& templates() {
  static const TemplateTable table = [] {
    TemplateTable tt;
    const std::vector<Symmetry> syms = symmetries();
    struct Canonical {
      int mask;
      Template t;
      RefinedCellKind kind;
    };
    std::vector<Canonical> canon = {{1, corner_template(), RefinedCellKind::Corner},
                                    {3, edge_template(), RefinedCellKind::Edge},
                                    {15, face_template(), RefinedCellKind::Face}};
    tt.hexes[0] = cube_of(0, 0, 0, kSix);
    tt.kind[0] = RefinedCellKind::Cube;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) tt.hexes[255].push_back(cube_of(2 * i, 2 * j, 2 * k, 2)[0]);
    tt.kind[255] = RefinedCellKind::Cube;
    for (const Canonical& c : canon)
      for (const Symmetry& s : syms) {
        const int m = map_mask(s, c.mask);
        if (!tt.hexes[m].empty()) continue;
        Template t;
        for (const TemplateHex& h : c.t) {
          TemplateHex q;
          for (int k = 0; k < 8; ++k) q[k] = s.apply(h[k], kSix);
          t.push_back(q);
        }
        orient(t);
        tt.hexes[m] = std::move(t);
        tt.kind[m] = c.kind;
      }
    for (auto& t : tt.hexes) orient(t);
    return tt;
  }();
  return table;
}

// ---- lattices -----------------------------------------------------------------------------------
constexpr int kBits = 21;
constexpr std::uint64_t kMask = (std::uint64_t{1} << kBits) - 1;
std::uint64_t pack(long i, long j, long k) {
  return static_cast<std::uint64_t>(i) | static_cast<std::uint64_t>(j) << kBits | static_cast<std::uint64_t>(k) << (2 * kBits);
}
Point unpack(std::uint64_t key) {
  return {static_cast<int>(key & kMask), static_cast<int>(key >> kBits & kMask), static_cast<int>(key >> (2 * kBits) & kMask)};
}

struct Level {
  std::array<long, 3> cells{};  // lattice extent in cells
  bool in(long i, long j, long k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < cells[0] && j < cells[1] && k < cells[2];
  }
};

int cell_mask(const std::unordered_set<std::uint64_t>& marks, const Point& cell) {
  int m = 0;
  for (int c = 0; c < 8; ++c)
    if (marks.count(pack(cell[0] + kCorner[c][0], cell[1] + kCorner[c][1], cell[2] + kCorner[c][2]))) m |= 1 << c;
  return m;
}

// Marks more nodes until every cell of the level has an allowed marking (the least fixed point:
// the closure is monotone, so the result does not depend on the visiting order).
long close_marks(const Level& lv, std::unordered_set<std::uint64_t>& marks) {
  const auto& closure = closure_table();
  std::vector<std::uint64_t> work(marks.begin(), marks.end());
  long added = 0;
  while (!work.empty()) {
    const Point n = unpack(work.back());
    work.pop_back();
    for (int c = 0; c < 8; ++c) {
      const Point cell{n[0] - kCorner[c][0], n[1] - kCorner[c][1], n[2] - kCorner[c][2]};
      if (!lv.in(cell[0], cell[1], cell[2])) continue;
      const int m = cell_mask(marks, cell);
      const int want = closure[m];
      if (want == m) continue;
      for (int b = 0; b < 8; ++b)
        if ((want & ~m) >> b & 1) {
          const std::uint64_t key = pack(cell[0] + kCorner[b][0], cell[1] + kCorner[b][1], cell[2] + kCorner[b][2]);
          if (marks.insert(key).second) {
            work.push_back(key);
            ++added;
          }
        }
    }
  }
  return added;
}

}  // namespace

int close_marking(int mask) { return closure_table().at(static_cast<size_t>(mask & 255)); }

std::vector<std::array<std::array<int, 3>, 8>> refinement_template(int mask) {
  return templates().hexes.at(static_cast<size_t>(mask & 255));
}

RefinedGrid refine_grid(const GridSpec& grid, const RefinementOptions& options, const RefinementPredicate& wants) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.max_levels < 0 || options.max_levels > 6)
    throw OptionError("max_levels", "must be in [0, 6], got " + std::to_string(options.max_levels));
  if (options.max_cells < 1) throw OptionError("max_cells", "must be >= 1, got " + std::to_string(options.max_cells));
  const int L = options.max_levels;
  long span = 2;
  for (int l = 0; l < L; ++l) span *= 3;
  for (int a = 0; a < 3; ++a)
    if (grid.dims[a] < 1 || static_cast<double>(grid.dims[a]) * static_cast<double>(span) >= static_cast<double>(kMask))
      throw OptionError("max_levels", std::to_string(L) + " refinement levels on a grid of " + std::to_string(grid.dims[a]) +
                                          " cells are beyond the lattice (2^21 points an axis): use fewer levels or a larger cell");

  RefinedGrid out;
  out.grid = grid;
  RefinementReport& rep = out.report;
  std::vector<Level> lv(L + 1);
  for (int l = 0; l <= L; ++l) {
    long f = 1;
    for (int k = 0; k < l; ++k) f *= 3;
    for (int a = 0; a < 3; ++a) lv[l].cells[a] = grid.dims[a] * f;
  }
  std::vector<double> h(L + 1, grid.cell_size_world);
  for (int l = 1; l <= L; ++l) h[l] = h[l - 1] / 3.0;
  auto cell_lo = [&](int l, const Point& c) -> Vec3 { return grid.origin + h[l] * Vec3(c[0], c[1], c[2]); };

  // A. Top down: the cells the sizing asks to split, each level among the children of the last.
  std::vector<std::vector<std::uint64_t>> want(L);
  long refined_total = 0;
  if (L > 0) {
    for (long k = 0; k < lv[0].cells[2]; ++k)
      for (long j = 0; j < lv[0].cells[1]; ++j)
        for (long i = 0; i < lv[0].cells[0]; ++i) {
          const Point c{static_cast<int>(i), static_cast<int>(j), static_cast<int>(k)};
          const Vec3 lo = cell_lo(0, c);
          if (wants(0, lo, lo + Vec3::Constant(h[0]))) want[0].push_back(pack(i, j, k));
        }
    const long base = grid.cell_count();
    auto over_budget = [&](size_t more) { return base + refined_total + static_cast<long>(more) * 26 > options.max_cells; };
    if (over_budget(want[0].size())) {
      want[0].clear();
      rep.stopped_at_max_cells = true;
    }
    refined_total += static_cast<long>(want[0].size()) * 26;
    for (int l = 1; l < L && !rep.stopped_at_max_cells; ++l) {
      for (std::uint64_t parent : want[l - 1]) {
        const Point p = unpack(parent);
        for (int dk = 0; dk < 3; ++dk)
          for (int dj = 0; dj < 3; ++dj)
            for (int di = 0; di < 3; ++di) {
              const Point c{3 * p[0] + di, 3 * p[1] + dj, 3 * p[2] + dk};
              const Vec3 lo = cell_lo(l, c);
              if (wants(l, lo, lo + Vec3::Constant(h[l]))) want[l].push_back(pack(c[0], c[1], c[2]));
            }
      }
      if (over_budget(want[l].size())) {
        want[l].clear();
        rep.stopped_at_max_cells = true;
        break;
      }
      refined_total += static_cast<long>(want[l].size()) * 26;
    }
  }

  // B. Bottom up: marks of each level, closed; a node marked at level l + 1 refines every level-l
  // cell around it, so its cells are never next to a transition of level l.
  std::vector<std::unordered_set<std::uint64_t>> marks(L);
  std::vector<std::vector<std::uint64_t>> refined(L + 1);  // fully marked cells, sorted
  auto settle = [&](int levels) {
    marks.assign(L, {});
    refined.assign(L + 1, {});
    rep.closure_marks_added = 0;
    rep.marked_nodes = 0;
    for (int l = levels - 1; l >= 0; --l) {
      std::vector<std::uint64_t> split = want[l];
      if (l + 1 < levels)
        for (std::uint64_t key : marks[l + 1]) {
          const Point n = unpack(key);
          std::array<std::array<int, 2>, 3> range;
          for (int a = 0; a < 3; ++a)
            range[a] = n[a] % 3 == 0 ? std::array<int, 2>{n[a] / 3 - 1, n[a] / 3} : std::array<int, 2>{n[a] / 3, n[a] / 3};
          for (int i = range[0][0]; i <= range[0][1]; ++i)
            for (int j = range[1][0]; j <= range[1][1]; ++j)
              for (int k = range[2][0]; k <= range[2][1]; ++k)
                if (lv[l].in(i, j, k)) split.push_back(pack(i, j, k));
        }
      std::sort(split.begin(), split.end());
      split.erase(std::unique(split.begin(), split.end()), split.end());
      auto& m = marks[l];
      for (std::uint64_t key : split) {
        const Point c = unpack(key);
        for (int b = 0; b < 8; ++b) m.insert(pack(c[0] + kCorner[b][0], c[1] + kCorner[b][1], c[2] + kCorner[b][2]));
      }
      const long before = static_cast<long>(m.size());
      close_marks(lv[l], m);
      rep.closure_marks_added += static_cast<long>(m.size()) - before;
      rep.marked_nodes += static_cast<long>(m.size());
      // Fully marked cells: each has its corner 0 marked.
      std::vector<std::uint64_t> full;
      for (std::uint64_t key : m) {
        const Point c = unpack(key);
        if (lv[l].in(c[0], c[1], c[2]) && cell_mask(m, c) == 255) full.push_back(key);
      }
      std::sort(full.begin(), full.end());
      refined[l] = std::move(full);
    }
  };
  // The closure and the grading refine more than the sizing asked: when the settled grid is over the
  // budget, the deepest level goes (the coarser ones stay complete and conforming).
  int levels = L;
  for (;;) {
    settle(levels);
    long estimate = grid.cell_count();
    for (int l = 0; l < levels; ++l) estimate += 26 * static_cast<long>(refined[l].size());
    if (estimate <= options.max_cells || levels == 0) break;
    --levels;
    rep.stopped_at_max_cells = true;
  }

  // C. Emit every cell of every level: the templates of the unrefined ones, in a fixed order.
  int deepest = 0;
  for (int l = 0; l < L; ++l)
    if (!refined[l].empty()) deepest = l + 1;
  out.levels_used = deepest + 1;
  long unit_span = 2;  // lattice units per cell of the deepest level
  std::vector<long> units(deepest + 1);
  for (int l = deepest; l >= 0; --l) {
    units[l] = unit_span;
    unit_span *= 3;
  }
  const double unit = grid.cell_size_world / static_cast<double>(units[0]);
  std::unordered_map<std::uint64_t, int> node_of;
  rep.cubes_per_level.assign(deepest + 1, 0);
  rep.transitions_per_level.assign(deepest + 1, 0);
  rep.refined_per_level.assign(deepest + 1, 0);
  const TemplateTable& tt = templates();
  auto emit_cell = [&](int l, const Point& c) {
    if (l < deepest && std::binary_search(refined[l].begin(), refined[l].end(), pack(c[0], c[1], c[2]))) {
      ++rep.refined_per_level[l];
      return;
    }
    const int mask = l < L ? cell_mask(marks[l], c) : 0;
    const Template& t = tt.hexes[mask];
    if (t.empty()) throw InvariantError("refinement: a cell with an unclosed marking");
    const long sixth = units[l] / kSix;  // exact for l < deepest; cubes of the deepest level use no sixths
    for (const TemplateHex& th : t) {
      Hex hex;
      for (int k = 0; k < 8; ++k) {
        long p[3];
        for (int a = 0; a < 3; ++a)
          p[a] = c[a] * units[l] + (mask == 0 ? th[k][a] / kSix * units[l] : th[k][a] * sixth);
        const std::uint64_t key = pack(p[0], p[1], p[2]);
        auto [it, added] = node_of.emplace(key, out.mesh.node_count());
        if (added) out.mesh.positions.push_back(grid.origin + unit * Vec3(p[0], p[1], p[2]));
        hex[k] = it->second;
      }
      out.mesh.hexes.push_back(hex);
      out.level.push_back(static_cast<std::int8_t>(l));
      out.kind.push_back(tt.kind[mask]);
      out.cell_size_world.push_back(h[l]);
      (mask == 0 ? rep.cubes_per_level : rep.transitions_per_level)[l] += 1;
    }
  };
  for (long k = 0; k < lv[0].cells[2]; ++k)
    for (long j = 0; j < lv[0].cells[1]; ++j)
      for (long i = 0; i < lv[0].cells[0]; ++i) emit_cell(0, {static_cast<int>(i), static_cast<int>(j), static_cast<int>(k)});
  for (int l = 1; l <= deepest; ++l)
    for (std::uint64_t parent : refined[l - 1]) {
      const Point p = unpack(parent);
      for (int dk = 0; dk < 3; ++dk)
        for (int dj = 0; dj < 3; ++dj)
          for (int di = 0; di < 3; ++di) emit_cell(l, {3 * p[0] + di, 3 * p[1] + dj, 3 * p[2] + dk});
    }
  out.mesh.constraints.assign(out.mesh.positions.size(), NodeConstraint{});
  out.mesh.layer.assign(out.mesh.hexes.size(), HexLayer::Primitive);
  for (int hx = 0; hx < out.mesh.hex_count(); ++hx)
    if (out.kind[hx] != RefinedCellKind::Cube)
      rep.min_scaled_jacobian = std::min(rep.min_scaled_jacobian, hex_scaled_jacobian(hex_corners(out.mesh, hx)));
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace hf
