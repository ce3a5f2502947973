#include "src/primitive_mesh.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <iomanip>
#include <limits>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

#include "src/common/errors.hpp"
#include "src/common/text.hpp"

namespace hf {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Per-cell state bits (one byte a cell keeps the grid under 200 bytes/cell at 1M cells).
constexpr std::uint8_t kKept = 1;
constexpr std::uint8_t kCentreInside = 2;   // distance field says the centre is inside
constexpr std::uint8_t kAdded = 4;          // added by the manifold repair
constexpr std::uint8_t kRemoved = 8;        // removed by the manifold repair
constexpr std::uint8_t kInsideKnown = 16;   // kEntirelyInside below is valid
constexpr std::uint8_t kEntirelyInside = 32;

// Largest grid: node ids must fit an int.
constexpr double kMaxGridNodes = 2147483647.0;

struct Lattice {
  int nx = 0, ny = 0, nz = 0;
  long cell(int i, int j, int k) const { return (static_cast<long>(k) * ny + j) * nx + i; }
  long vertex(int i, int j, int k) const { return (static_cast<long>(k) * (ny + 1) + j) * (nx + 1) + i; }
  bool in(int i, int j, int k) const { return i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz; }
  long cells() const { return static_cast<long>(nx) * ny * nz; }
  long vertices() const { return static_cast<long>(nx + 1) * (ny + 1) * (nz + 1); }
};

void validate(const GridOptions& o) {
  if (!std::isfinite(o.cell_size_world) || o.cell_size_world < 0.0)
    throw OptionError("cell_size_world", "must be a finite value >= 0 (0 = derive), got " + fmt(o.cell_size_world));
  if (o.cells_along_longest < 0)
    throw OptionError("cells_along_longest", "must be >= 0 (0 = not set), got " + std::to_string(o.cells_along_longest));
  if (o.target_hex_count < 0)
    throw OptionError("target_hex_count", "must be >= 0 (0 = not set), got " + std::to_string(o.target_hex_count));
  if (!std::isfinite(o.gap_cells) || o.gap_cells < 0.0 || o.gap_cells > 4.0)
    throw OptionError("gap_cells", "must be in [0, 4] cells, got " + fmt(o.gap_cells));
  if (o.min_component_cells < 1)
    throw OptionError("min_component_cells", "must be >= 1, got " + std::to_string(o.min_component_cells));
  if (o.thread_count < 0 || o.thread_count > 1024)
    throw OptionError("thread_count", "must be in [0, 1024] (0 = all hardware threads), got " +
                                          std::to_string(o.thread_count));
  if (o.has_origin && !o.origin.allFinite()) throw OptionError("origin", "must be finite");
}

// ---- 2x2x2 blocks around a grid vertex -------------------------------------------------------
// Bit dx | dy << 1 | dz << 2 is cell (i-1+dx, j-1+dy, k-1+dz) of the block around vertex (i, j, k).
// The boundary of a union of cubes is a 2-manifold at the vertex iff the filled cells of its block
// are face-connected and so are the empty ones (no edge contact, no vertex contact, nor their
// complements). "Badness" = extra components, 0 iff manifold; a repair flip must lower it.
struct BlockTables {
  std::array<std::uint8_t, 256> badness{};
};

int block_components(int mask) {
  int seen = 0, comps = 0;
  for (int s = 0; s < 8; ++s) {
    if (!(mask >> s & 1) || (seen >> s & 1)) continue;
    ++comps;
    int stack[8], top = 0;
    stack[top++] = s;
    seen |= 1 << s;
    while (top) {
      const int c = stack[--top];
      for (int b = 0; b < 3; ++b) {
        const int n = c ^ (1 << b);
        if ((mask >> n & 1) && !(seen >> n & 1)) {
          seen |= 1 << n;
          stack[top++] = n;
        }
      }
    }
  }
  return comps;
}

const BlockTables& block_tables() {
  static const BlockTables t = [] {
    BlockTables r;
    for (int m = 0; m < 256; ++m) {
      if (m == 0 || m == 255) continue;
      r.badness[m] = static_cast<std::uint8_t>(block_components(m) - 1 + block_components(255 & ~m) - 1);
    }
    return r;
  }();
  return t;
}

struct Classifier {
  const Domain& domain;
  GridSpec grid;
  Lattice lat;
  double gap_world;

  Vec3 cell_lo(int i, int j, int k) const { return grid.origin + grid.cell_size_world * Vec3(i, j, k); }
  Vec3 cell_centre(int i, int j, int k) const {
    return grid.origin + grid.cell_size_world * Vec3(i + 0.5, j + 0.5, k + 0.5);
  }
};

// Classifies every cell into state[]; rows of x cells are handed out dynamically to the threads,
// each cell's result depends on nothing but the cell, so the outcome is thread-count independent.
void classify(const Classifier& c, int threads, std::vector<std::uint8_t>& state, long& by_sdf, long& exact) {
  const double h = c.grid.cell_size_world;
  const double err = std::max(0.0, c.domain.distance_error_world());
  const double band = c.domain.band_width_world();
  const double r_cell = 0.5 * std::sqrt(3.0) * h;
  const double r_gap = std::sqrt(3.0) * (0.5 * h + c.gap_world);
  (void)r_cell;
  const long rows = static_cast<long>(c.lat.ny) * c.lat.nz;
  constexpr long kRowsPerChunk = 4;
  std::atomic<long> next_row{0};
  std::atomic<long> n_sdf{0}, n_exact{0};
  std::mutex error_mutex;
  std::exception_ptr error;

  auto work = [&] {
    try {
      long local_sdf = 0, local_exact = 0;
      for (;;) {
        const long r0 = next_row.fetch_add(kRowsPerChunk);
        if (r0 >= rows) break;
        const long r1 = std::min(rows, r0 + kRowsPerChunk);
        for (long r = r0; r < r1; ++r) {
          const int j = static_cast<int>(r % c.lat.ny), k = static_cast<int>(r / c.lat.ny);
          for (int i = 0; i < c.lat.nx; ++i) {
            const Vec3 centre = c.cell_centre(i, j, k);
            const double s = c.domain.signed_distance(centre);
            // A lower bound of the true distance of the centre to the surface.
            const double lb = std::min(std::abs(s), band) - err;
            std::uint8_t st = s < 0.0 ? kCentreInside : 0;
            if (s > 0.0 && lb > 0.0) {
              ++local_sdf;  // centre surely outside: never kept
            } else if (s < 0.0 && lb > r_gap) {
              // The enlarged cell lies in a ball that misses the surface. The field's sign alone
              // once filled closed cavities (meshToVolume calls unreachable regions interior); the
              // exact test is cheap next to the pipeline and keeps the classification exact.
              ++local_sdf;
              if (c.domain.inside(centre)) st |= kKept;
              else st = 0;
            } else {
              ++local_exact;
              const Vec3 lo = c.cell_lo(i, j, k) - Vec3::Constant(c.gap_world);
              const Vec3 hi = lo + Vec3::Constant(h + 2.0 * c.gap_world);
              if (!c.domain.box_intersects_surface(lo, hi)) {
                if (c.domain.inside(centre)) st |= kKept;
              }
            }
            state[c.lat.cell(i, j, k)] = st;
          }
        }
      }
      n_sdf += local_sdf;
      n_exact += local_exact;
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next_row = rows;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  by_sdf = n_sdf;
  exact = n_exact;
}

// ---- manifold repair ------------------------------------------------------------------------------
struct Repairer {
  const Classifier& c;
  std::vector<std::uint8_t>& state;
  double tau;  // centre depth of a face-aligned cell exactly at the gap: h/2 + gap
  long added = 0, removed = 0;

  bool kept(int i, int j, int k) const { return c.lat.in(i, j, k) && (state[c.lat.cell(i, j, k)] & kKept); }

  int mask(int i, int j, int k) const {
    int m = 0;
    for (int b = 0; b < 8; ++b)
      if (kept(i - 1 + (b & 1), j - 1 + (b >> 1 & 1), k - 1 + (b >> 2 & 1))) m |= 1 << b;
    return m;
  }

  bool entirely_inside(int i, int j, int k) {
    std::uint8_t& st = state[c.lat.cell(i, j, k)];
    if (!(st & kInsideKnown)) {
      const Vec3 lo = c.cell_lo(i, j, k);
      const Vec3 hi = lo + Vec3::Constant(c.grid.cell_size_world);
      const bool in = !c.domain.box_intersects_surface(lo, hi) && c.domain.inside(c.cell_centre(i, j, k));
      st |= kInsideKnown;
      if (in) st |= kEntirelyInside;
    }
    return st & kEntirelyInside;
  }

  // Flips one cell of the block around vertex (i, j, k) to lower its badness; returns the flipped
  // cell or -1. Phase 1 may add (only cells entirely inside) or remove, each cell at most once;
  // phase 2 only removes, so it always terminates.
  long flip(int i, int j, int k, int phase) {
    const auto& bad = block_tables().badness;
    const int m = mask(i, j, k);
    const int current = bad[m];
    if (current == 0) return -1;
    struct Choice {
      int badness;
      double cost;
      int removal;
      int bit;
    };
    bool have = false;
    Choice best{};
    for (int b = 0; b < 8; ++b) {
      const int ci = i - 1 + (b & 1), cj = j - 1 + (b >> 1 & 1), ck = k - 1 + (b >> 2 & 1);
      if (!c.lat.in(ci, cj, ck)) continue;
      const std::uint8_t st = state[c.lat.cell(ci, cj, ck)];
      const bool filled = st & kKept;
      if (filled && phase == 1 && (st & kAdded)) continue;
      if (!filled && (phase == 2 || (st & kRemoved))) continue;
      if (!filled && !entirely_inside(ci, cj, ck)) continue;
      const int nb = bad[m ^ (1 << b)];
      if (phase == 1 && nb >= current) continue;
      const double depth = -c.domain.signed_distance(c.cell_centre(ci, cj, ck));
      // Removing costs the depth lost; adding costs how far the cell falls short of the gap.
      const double cost = filled ? std::max(0.0, depth) : std::max(0.0, tau - depth);
      const Choice ch{nb, cost, filled ? 1 : 0, b};
      auto less = [](const Choice& a, const Choice& o) {
        if (a.badness != o.badness) return a.badness < o.badness;
        if (a.cost != o.cost) return a.cost < o.cost;
        if (a.removal != o.removal) return a.removal < o.removal;
        return a.bit < o.bit;
      };
      if (!have || less(ch, best)) {
        best = ch;
        have = true;
      }
    }
    if (!have) return -1;
    const int b = best.bit;
    const long cell = c.lat.cell(i - 1 + (b & 1), j - 1 + (b >> 1 & 1), k - 1 + (b >> 2 & 1));
    if (best.removal) {
      state[cell] = static_cast<std::uint8_t>((state[cell] & ~kKept) | kRemoved);
      ++removed;
    } else {
      state[cell] = static_cast<std::uint8_t>(state[cell] | kKept | kAdded);
      ++added;
    }
    return cell;
  }
};

// Vertex indices whose block is not manifold, ascending.
std::vector<long> non_manifold_vertices(const Repairer& r) {
  const auto& bad = block_tables().badness;
  const Lattice& L = r.c.lat;
  std::vector<long> out;
  for (int k = 1; k < L.nz; ++k)
    for (int j = 1; j < L.ny; ++j)
      for (int i = 1; i < L.nx; ++i)
        if (bad[r.mask(i, j, k)]) out.push_back(L.vertex(i, j, k));
  return out;
}

int repair_manifold(Repairer& r, int& vertices_found) {
  const Lattice& L = r.c.lat;
  const auto& bad = block_tables().badness;
  std::vector<long> work = non_manifold_vertices(r);
  vertices_found = static_cast<int>(work.size());
  int phase = 1, rounds = 0;
  constexpr int kPhase1Rounds = 64;
  while (!work.empty()) {
    ++rounds;
    std::vector<long> next, deferred;
    bool flipped = false;
    for (long v : work) {
      const int i = static_cast<int>(v % (L.nx + 1));
      const int j = static_cast<int>(v / (L.nx + 1) % (L.ny + 1));
      const int k = static_cast<int>(v / (static_cast<long>(L.nx + 1) * (L.ny + 1)));
      if (!bad[r.mask(i, j, k)]) continue;
      const long cell = r.flip(i, j, k, phase);
      if (cell < 0) {
        deferred.push_back(v);
        continue;
      }
      flipped = true;
      const int ci = static_cast<int>(cell % L.nx), cj = static_cast<int>(cell / L.nx % L.ny);
      const int ck = static_cast<int>(cell / (static_cast<long>(L.nx) * L.ny));
      for (int b = 0; b < 8; ++b) next.push_back(L.vertex(ci + (b & 1), cj + (b >> 1 & 1), ck + (b >> 2 & 1)));
    }
    if ((!flipped || rounds >= kPhase1Rounds) && phase == 1) phase = 2;
    next.insert(next.end(), deferred.begin(), deferred.end());
    std::sort(next.begin(), next.end());
    next.erase(std::unique(next.begin(), next.end()), next.end());
    work.clear();
    for (long v : next) {
      const int i = static_cast<int>(v % (L.nx + 1));
      const int j = static_cast<int>(v / (L.nx + 1) % (L.ny + 1));
      const int k = static_cast<int>(v / (static_cast<long>(L.nx + 1) * (L.ny + 1)));
      if (i < 1 || j < 1 || k < 1 || i >= L.nx || j >= L.ny || k >= L.nz) continue;
      if (bad[r.mask(i, j, k)]) work.push_back(v);
    }
  }
  return rounds;
}

// ---- components -------------------------------------------------------------------------------
struct CellBox {
  std::array<int, 3> lo{{std::numeric_limits<int>::max(), std::numeric_limits<int>::max(),
                         std::numeric_limits<int>::max()}};
  std::array<int, 3> hi{{-1, -1, -1}};
  long cells = 0;
  void add(int i, int j, int k) {
    lo = {{std::min(lo[0], i), std::min(lo[1], j), std::min(lo[2], k)}};
    hi = {{std::max(hi[0], i), std::max(hi[1], j), std::max(hi[2], k)}};
    ++cells;
  }
};

// Labels the 6-connected (or 26-connected) components of cells where member(cell) holds, as
// first + 0, first + 1, ... (by ascending smallest cell). Returns their boxes.
template <class Member>
std::vector<CellBox> label_components(const Lattice& L, Member member, std::vector<int>& label, int first,
                                      bool connect26 = false) {
  std::vector<CellBox> boxes;
  std::vector<long> queue;
  for (long start = 0; start < L.cells(); ++start) {
    if (label[start] != 0 || !member(start)) continue;
    const int id = first + static_cast<int>(boxes.size());
    boxes.emplace_back();
    CellBox& box = boxes.back();
    queue.clear();
    queue.push_back(start);
    label[start] = id;
    for (size_t q = 0; q < queue.size(); ++q) {
      const long cell = queue[q];
      const int i = static_cast<int>(cell % L.nx), j = static_cast<int>(cell / L.nx % L.ny);
      const int k = static_cast<int>(cell / (static_cast<long>(L.nx) * L.ny));
      box.add(i, j, k);
      for (int dk = -1; dk <= 1; ++dk)
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) {
            const int manhattan = std::abs(di) + std::abs(dj) + std::abs(dk);
            if (manhattan == 0 || (!connect26 && manhattan != 1)) continue;
            if (!L.in(i + di, j + dj, k + dk)) continue;
            const long n = L.cell(i + di, j + dj, k + dk);
            if (label[n] != 0 || !member(n)) continue;
            label[n] = id;
            queue.push_back(n);
          }
    }
  }
  return boxes;
}

struct TopologyCount {
  ExpectedTopology topo;
  int euler = 0;
  std::vector<CellBox> solid_boxes;
  std::vector<int> genus_of_component;
};

// Components, cavities and genus of the kept cells (which must be well composed: every block
// manifold). Genus from the Euler characteristic: each boundary shell separates one solid component
// from one background component, so shells = adjacent (solid, background) pairs and
// genus = shells - chi / 2.
TopologyCount count_topology(const Lattice& L, const std::vector<std::uint8_t>& state) {
  std::vector<int> label(static_cast<size_t>(L.cells()), 0);
  auto is_kept = [&](long c) { return (state[c] & kKept) != 0; };
  TopologyCount out;
  out.solid_boxes = label_components(L, is_kept, label, 1);
  const int nsolid = static_cast<int>(out.solid_boxes.size());
  // Background labels are negative; the grid's margin makes cell 0 part of the exterior.
  std::vector<int> bg(static_cast<size_t>(L.cells()), 0);
  auto is_empty = [&](long c) { return (state[c] & kKept) == 0; };
  const auto bg_boxes = label_components(L, is_empty, bg, 1);
  const int nbg = static_cast<int>(bg_boxes.size());

  std::vector<long> V(nsolid + 1, 0), E(nsolid + 1, 0), F(nsolid + 1, 0);
  std::vector<std::pair<int, int>> shells;
  auto at = [&](int i, int j, int k) -> int {  // solid label or 0
    return L.in(i, j, k) ? label[L.cell(i, j, k)] : 0;
  };
  // Faces, and the (solid, background) pairs they separate.
  for (int k = 0; k < L.nz; ++k)
    for (int j = 0; j < L.ny; ++j)
      for (int i = 0; i < L.nx; ++i) {
        const int s = label[L.cell(i, j, k)];
        if (!s) continue;
        const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
        for (const auto& n : nb) {
          if (at(n[0], n[1], n[2])) continue;
          ++F[s];
          const int b = L.in(n[0], n[1], n[2]) ? bg[L.cell(n[0], n[1], n[2])] : 1;
          shells.emplace_back(s, b);
        }
      }
  std::sort(shells.begin(), shells.end());
  shells.erase(std::unique(shells.begin(), shells.end()), shells.end());
  // Edges along each axis: boundary iff 1..3 of the 4 cells around are solid.
  for (int axis = 0; axis < 3; ++axis) {
    const int na = axis == 0 ? L.nx : axis == 1 ? L.ny : L.nz;
    const int u = (axis + 1) % 3, w = (axis + 2) % 3;
    const int nu = u == 0 ? L.nx : u == 1 ? L.ny : L.nz;
    const int nw = w == 0 ? L.nx : w == 1 ? L.ny : L.nz;
    for (int a = 0; a < na; ++a)
      for (int pu = 0; pu <= nu; ++pu)
        for (int pw = 0; pw <= nw; ++pw) {
          int count = 0, s = 0;
          for (int q = 0; q < 4; ++q) {
            int p[3];
            p[axis] = a;
            p[u] = pu - 1 + (q & 1);
            p[w] = pw - 1 + (q >> 1);
            const int l = at(p[0], p[1], p[2]);
            if (l) {
              ++count;
              s = l;
            }
          }
          if (count >= 1 && count <= 3) ++E[s];
        }
  }
  for (int k = 0; k <= L.nz; ++k)
    for (int j = 0; j <= L.ny; ++j)
      for (int i = 0; i <= L.nx; ++i) {
        int count = 0, s = 0;
        for (int b = 0; b < 8; ++b) {
          const int l = at(i - 1 + (b & 1), j - 1 + (b >> 1 & 1), k - 1 + (b >> 2 & 1));
          if (l) {
            ++count;
            s = l;
          }
        }
        if (count >= 1 && count <= 7) ++V[s];
      }
  out.topo.components = nsolid;
  out.topo.cavities = std::max(0, nbg - 1);
  out.topo.genus = 0;
  out.genus_of_component.assign(nsolid, 0);
  std::vector<int> shells_of(nsolid + 1, 0);
  for (const auto& p : shells) ++shells_of[p.first];
  for (int s = 1; s <= nsolid; ++s) {
    const long chi = V[s] - E[s] + F[s];
    out.euler += static_cast<int>(chi);
    if (chi % 2 != 0)
      throw InvariantError("primitive mesh: boundary of component " + std::to_string(s - 1) +
                           " has odd Euler characteristic " + std::to_string(chi));
    out.genus_of_component[s - 1] = static_cast<int>(shells_of[s] - chi / 2);
    out.topo.genus += out.genus_of_component[s - 1];
  }
  return out;
}

// ---- diagnostics for a topology mismatch ---------------------------------------------------------

[[noreturn]] void throw_topology_error(const Classifier& c, const std::vector<std::uint8_t>& state,
                                       const ExpectedTopology& expected, const TopologyCount& found,
                                       const std::vector<CellBox>& specks) {
  const Lattice& L = c.lat;
  const double h = c.grid.cell_size_world;
  auto world_lo = [&](const CellBox& b) -> Vec3 { return c.cell_lo(b.lo[0], b.lo[1], b.lo[2]); };
  auto world_hi = [&](const CellBox& b) -> Vec3 {
    return c.cell_lo(b.hi[0], b.hi[1], b.hi[2]) + Vec3::Constant(h);
  };
  std::string what = "the primitive mesh does not have the domain's topology at cell size " + fmt(h) + ":";
  auto diff = [&](const char* name, int got, int want) {
    if (want >= 0 && got != want)
      what += std::string(" ") + name + " " + std::to_string(got) + " (domain: " + std::to_string(want) + ")";
  };
  diff("components", found.topo.components, expected.components);
  diff("cavities", found.topo.cavities, expected.cavities);
  diff("genus", found.topo.genus, expected.genus);

  // Thin places: cells holding material (centre inside, or the cell itself touches the surface)
  // with no kept cell within two cells, so not just the skin next to kept cells.
  std::vector<std::uint8_t> material(static_cast<size_t>(L.cells()), 0);
  const double r_touch = 0.5 * std::sqrt(3.0) * h + std::max(0.0, c.domain.distance_error_world());
  for (int k = 0; k < L.nz; ++k)
    for (int j = 0; j < L.ny; ++j)
      for (int i = 0; i < L.nx; ++i) {
        const std::uint8_t st = state[L.cell(i, j, k)];
        if (st & kKept) continue;
        if (st & kCentreInside) {
          material[L.cell(i, j, k)] = 1;
        } else if (std::abs(c.domain.signed_distance(c.cell_centre(i, j, k))) <= r_touch) {
          const Vec3 lo = c.cell_lo(i, j, k);
          material[L.cell(i, j, k)] = c.domain.box_intersects_surface(lo, lo + Vec3::Constant(h));
        }
      }
  auto is_thin = [&](long cell) {
    if (!material[cell]) return false;
    const int i = static_cast<int>(cell % L.nx), j = static_cast<int>(cell / L.nx % L.ny);
    const int k = static_cast<int>(cell / (static_cast<long>(L.nx) * L.ny));
    for (int dk = -2; dk <= 2; ++dk)
      for (int dj = -2; dj <= 2; ++dj)
        for (int di = -2; di <= 2; ++di)
          if (L.in(i + di, j + dj, k + dk) && (state[L.cell(i + di, j + dj, k + dk)] & kKept)) return false;
    return true;
  };
  std::vector<int> label(static_cast<size_t>(L.cells()), 0);
  auto thin = label_components(L, is_thin, label, 1, true);
  // Depth sampled at 4 x 4 x 4 points a cell (spacing h/4): the thickness is about twice the
  // deepest sample plus half a spacing.
  std::vector<double> depth(thin.size(), 0.0);
  for (long cell = 0; cell < L.cells(); ++cell) {
    if (!label[cell]) continue;
    const int i = static_cast<int>(cell % L.nx), j = static_cast<int>(cell / L.nx % L.ny);
    const int k = static_cast<int>(cell / (static_cast<long>(L.nx) * L.ny));
    double& d = depth[label[cell] - 1];
    for (int s = 0; s < 64; ++s) {
      const Vec3 q = c.cell_lo(i, j, k) + 0.25 * h * Vec3((s & 3) + 0.5, (s >> 2 & 3) + 0.5, (s >> 4) + 0.5);
      d = std::max(d, -c.domain.signed_distance(q));
    }
  }
  std::vector<int> order(thin.size());
  for (size_t t = 0; t < thin.size(); ++t) order[t] = static_cast<int>(t);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return thin[a].cells > thin[b].cells; });

  std::string where;
  auto add_where = [&](const std::string& s) { where += (where.empty() ? "" : "; ") + s; };
  double thickness = 0.0;
  for (size_t t = 0; t < order.size() && t < 3; ++t) {
    const CellBox& b = thin[order[t]];
    const double t_est = depth[order[t]] > 0.0 ? 2.0 * depth[order[t]] + 0.125 * h : 0.0;
    add_where("thin part " + fmt(world_lo(b)) + " .. " + fmt(world_hi(b)) +
              (t_est > 0.0 ? " (about " + fmt(t_est) + " thick)" : std::string()));
    if (t_est > 0.0) thickness = thickness > 0.0 ? std::min(thickness, t_est) : t_est;
  }
  for (size_t s = 0; s < specks.size() && s < 3; ++s)
    add_where("speck of " + std::to_string(specks[s].cells) + " cell(s) dropped at " + fmt(world_lo(specks[s])) +
              " .. " + fmt(world_hi(specks[s])));
  if (expected.components >= 0 && found.topo.components > expected.components) {
    // A part split: name the smallest pieces.
    std::vector<int> by_size(found.solid_boxes.size());
    for (size_t s = 0; s < by_size.size(); ++s) by_size[s] = static_cast<int>(s);
    std::stable_sort(by_size.begin(), by_size.end(),
                     [&](int a, int b) { return found.solid_boxes[a].cells < found.solid_boxes[b].cells; });
    for (size_t s = 0; s < by_size.size() && s < 2; ++s) {
      const CellBox& b = found.solid_boxes[by_size[s]];
      add_where("piece of " + std::to_string(b.cells) + " cell(s) at " + fmt(world_lo(b)) + " .. " + fmt(world_hi(b)));
    }
  }
  if (where.empty()) {
    const Box3 b = c.domain.bounds();
    add_where("domain bounds " + fmt(b.lo) + " .. " + fmt(b.hi));
  }
  // A cell fits a wall of thickness t with gap g on both sides for any alignment if t >= h (2 + 2g).
  double suggestion = 0.5 * h;
  if (thickness > 0.0) suggestion = std::min(suggestion, thickness / (2.0 + 2.0 * c.gap_world / h));
  suggestion = std::max(suggestion, h / 8.0);
  // Never more than the part's thinnest extent allows (a cell far larger than the part: --cell-size
  // 1e9 on a unit cube used to suggest half of it, again and again).
  const double shortest = c.domain.bounds().size().minCoeff();
  if (shortest > 0.0) suggestion = std::min(suggestion, shortest / (2.0 + 2.0 * c.gap_world / h));
  suggestion = round_down_3(suggestion);
  throw TopologyError(what, where, "--cell-size " + fmt(suggestion) + " (or a smaller --gap)", suggestion);
}

HexMesh build_hex_mesh(const Classifier& c, const std::vector<std::uint8_t>& state) {
  const Lattice& L = c.lat;
  std::vector<int> node(static_cast<size_t>(L.vertices()), -1);
  long kept = 0;
  for (int k = 0; k < L.nz; ++k)
    for (int j = 0; j < L.ny; ++j)
      for (int i = 0; i < L.nx; ++i) {
        if (!(state[L.cell(i, j, k)] & kKept)) continue;
        ++kept;
        for (int b = 0; b < 8; ++b) node[L.vertex(i + (b & 1), j + (b >> 1 & 1), k + (b >> 2 & 1))] = 0;
      }
  HexMesh m;
  int next = 0;
  for (int k = 0; k <= L.nz; ++k)
    for (int j = 0; j <= L.ny; ++j)
      for (int i = 0; i <= L.nx; ++i) {
        int& n = node[L.vertex(i, j, k)];
        if (n < 0) continue;
        n = next++;
      }
  m.positions.reserve(next);
  for (int k = 0; k <= L.nz; ++k)
    for (int j = 0; j <= L.ny; ++j)
      for (int i = 0; i <= L.nx; ++i)
        if (node[L.vertex(i, j, k)] >= 0) m.positions.push_back(c.cell_lo(i, j, k));
  m.hexes.reserve(kept);
  for (int k = 0; k < L.nz; ++k)
    for (int j = 0; j < L.ny; ++j)
      for (int i = 0; i < L.nx; ++i) {
        if (!(state[L.cell(i, j, k)] & kKept)) continue;
        auto v = [&](int di, int dj, int dk) { return node[L.vertex(i + di, j + dj, k + dk)]; };
        m.hexes.push_back({v(0, 0, 0), v(1, 0, 0), v(1, 1, 0), v(0, 1, 0), v(0, 0, 1), v(1, 0, 1), v(1, 1, 1),
                           v(0, 1, 1)});
      }
  m.constraints.assign(m.positions.size(), NodeConstraint{});
  m.layer.assign(m.hexes.size(), HexLayer::Primitive);
  return m;
}

}  // namespace

double round_down_3(double v) {
  if (!(v > 0.0)) return v;
  const double e = std::pow(10.0, std::floor(std::log10(v)) - 2.0);
  return std::floor(v / e) * e;
}

bool block_is_manifold(int mask) { return block_tables().badness.at(static_cast<size_t>(mask)) == 0; }

double resolve_cell_size(const GridOptions& options, const Box3& bounds) {
  validate(options);
  if (bounds.empty() || !bounds.lo.allFinite() || !bounds.hi.allFinite())
    throw InputError("", "the domain's bounding box is empty", "", "check the surface");
  const Vec3 size = bounds.size();
  const double longest = size.maxCoeff();
  if (!(longest > 0.0)) throw InputError("", "the domain's bounding box has zero size", fmt(bounds.lo));
  if (options.cell_size_world > 0.0) return options.cell_size_world;
  if (options.cells_along_longest > 0) return longest / options.cells_along_longest;
  if (options.target_hex_count > 0) {
    const Vec3 s = size.cwiseMax(Vec3::Constant(1e-3 * longest));
    return std::cbrt(s.x() * s.y() * s.z() / static_cast<double>(options.target_hex_count));
  }
  return longest / 24.0;
}

GridSpec resolve_grid(const GridOptions& options, const Box3& bounds) {
  const double h = resolve_cell_size(options, bounds);
  GridSpec g;
  g.cell_size_world = h;
  double nodes = 1.0;
  for (int a = 0; a < 3; ++a) {
    double lo_index, cells;
    if (options.has_origin) {
      lo_index = std::floor((bounds.lo[a] - options.origin[a]) / h) - 1.0;
      const double hi_index = std::ceil((bounds.hi[a] - options.origin[a]) / h) + 1.0;
      cells = hi_index - lo_index;
      g.origin[a] = options.origin[a] + lo_index * h;
    } else {
      // Centred: the grid planes sit symmetrically about the box centre, so a box whose size is a
      // whole number of cells has its faces exactly on grid planes, whatever its float noise.
      cells = std::max(1.0, std::ceil(bounds.size()[a] / h - 1e-6)) + 2.0;
      g.origin[a] = bounds.centre()[a] - 0.5 * cells * h;
    }
    nodes *= cells + 1.0;
    if (!(nodes <= kMaxGridNodes))
      throw OptionError("cell-size", "cell size " + fmt(h) + " gives a grid of more than 2^31 nodes; use a larger --cell-size or fewer --cells");
    g.dims[a] = static_cast<int>(cells);
  }
  return g;
}

PrimitiveMesh build_primitive_mesh(const Domain& domain, const ExpectedTopology& expected, const GridOptions& options,
                                   const ProgressFn& progress) {
  PrimitiveMesh out;
  out.grid = resolve_grid(options, domain.bounds());
  PrimitiveMeshReport& rep = out.report;
  rep.expected = expected;
  const double h = out.grid.cell_size_world;
  Classifier c{domain, out.grid, Lattice{out.grid.dims[0], out.grid.dims[1], out.grid.dims[2]}, options.gap_cells * h};
  rep.cells_total = c.lat.cells();
  report_progress(progress, "grid", 0.0, "classifying " + std::to_string(rep.cells_total) + " cells");

  auto t0 = Clock::now();
  std::vector<std::uint8_t> state(static_cast<size_t>(rep.cells_total), 0);
  int threads = options.thread_count > 0 ? options.thread_count : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(1, std::min<int>(threads, static_cast<int>(std::max(1L, rep.cells_total / 4096))));
  classify(c, threads, state, rep.cells_by_distance_field, rep.cells_tested_exactly);
  for (auto s : state) rep.cells_kept_by_classification += s & kKept;
  rep.classify_seconds = seconds_since(t0);
  report_progress(progress, "grid", 0.7, "repairing");

  t0 = Clock::now();
  Repairer r{c, state, 0.5 * h + c.gap_world};
  rep.repair_rounds = repair_manifold(r, rep.non_manifold_vertices_found);
  rep.repair_cells_added = r.added;
  rep.repair_cells_removed = r.removed;
  if (!non_manifold_vertices(r).empty())
    throw InvariantError("primitive mesh: manifold repair left non-manifold grid vertices");
  // Drop specks. Removing a whole face-connected component keeps every block manifold (a manifold
  // block's filled cells are face-connected, so all belong to one component).
  std::vector<CellBox> specks;
  {
    std::vector<int> label(static_cast<size_t>(rep.cells_total), 0);
    auto comps = label_components(c.lat, [&](long cell) { return (state[cell] & kKept) != 0; }, label, 1);
    for (long cell = 0; cell < rep.cells_total; ++cell)
      if (label[cell] && comps[label[cell] - 1].cells < options.min_component_cells)
        state[cell] = static_cast<std::uint8_t>(state[cell] & ~kKept);
    for (const auto& b : comps)
      if (b.cells < options.min_component_cells) {
        specks.push_back(b);
        ++rep.specks_dropped;
        rep.speck_cells_dropped += b.cells;
      }
  }
  rep.repair_seconds = seconds_since(t0);
  report_progress(progress, "grid", 0.8, "topology");

  t0 = Clock::now();
  const TopologyCount topo = count_topology(c.lat, state);
  rep.found = topo.topo;
  rep.boundary_euler_characteristic = topo.euler;
  rep.topology_seconds = seconds_since(t0);
  const bool mismatch = (expected.components >= 0 && expected.components != topo.topo.components) ||
                        (expected.cavities >= 0 && expected.cavities != topo.topo.cavities) ||
                        (expected.genus >= 0 && expected.genus != topo.topo.genus);
  if (mismatch) throw_topology_error(c, state, expected, topo, specks);
  report_progress(progress, "grid", 0.9, "building hexes");

  t0 = Clock::now();
  out.mesh = build_hex_mesh(c, state);
  rep.cells_kept = out.mesh.hex_count();
  rep.mesh_seconds = seconds_since(t0);
  report_progress(progress, "grid", 1.0, std::to_string(rep.cells_kept) + " hexes");
  return out;
}

}  // namespace hf
