// Problem set-up shared by the smoothing methods: which nodes move, which corners enter the
// objective, the length scale, the measures reported after each step, and the penalty block.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <string>
#include <thread>

#include "solvers/oddy_residual.hpp"
#include "solvers/smoothing_detail.hpp"
#include "src/common/errors.hpp"
#include "src/constraint_target.hpp"
#include "src/mesh_topology.hpp"
#include "src/quality.hpp"

namespace hf::smoothing_detail {
namespace {

void check_input(const HexMesh& mesh, const Domain& domain) {
  const int n = mesh.node_count();
  if (!mesh.constraints.empty() && static_cast<int>(mesh.constraints.size()) != n)
    throw InputError("", "mesh has " + std::to_string(mesh.constraints.size()) + " node constraints for " +
                             std::to_string(n) + " nodes", "smoothing input");
  for (int h = 0; h < mesh.hex_count(); ++h) {
    Hex sorted = mesh.hexes[h];
    for (int v : sorted)
      if (v < 0 || v >= n)
        throw InputError("", "hex references node " + std::to_string(v) + " of " + std::to_string(n),
                         "hex " + std::to_string(h));
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      throw InputError("", "hex uses a node twice (collapsed hexes cannot be smoothed)", "hex " + std::to_string(h));
  }
  for (int v = 0; v < static_cast<int>(mesh.constraints.size()); ++v) {
    const NodeConstraint& c = mesh.constraints[v];
    int count = 0;
    const char* what = "";
    switch (c.role) {
      case NodeRole::Junction: count = domain.junction_count(), what = "junction"; break;
      case NodeRole::Curve: count = domain.curve_count(), what = "curve"; break;
      case NodeRole::Surface:
        if (c.id == -1) continue;  // any patch
        count = domain.patch_count(), what = "patch";
        break;
      case NodeRole::Interior: continue;
    }
    if (c.id < 0 || c.id >= count)
      throw InputError("", std::string("node constraint names ") + what + " " + std::to_string(c.id) +
                               " but the domain has " + std::to_string(count),
                       "node " + std::to_string(v));
  }
}

}  // namespace

double corner_det(const HexMesh& mesh, const CornerNodes& c) {
  const Vec3& o = mesh.positions[c[0]];
  return (mesh.positions[c[1]] - o).dot((mesh.positions[c[2]] - o).cross(mesh.positions[c[3]] - o));
}

double centre_det(const HexMesh& mesh, const Hex& h) {
  const auto x = [&](int k) -> const Vec3& { return mesh.positions[h[k]]; };
  const Vec3 a = 0.25 * (x(1) - x(0) + x(2) - x(3) + x(5) - x(4) + x(6) - x(7));
  const Vec3 b = 0.25 * (x(3) - x(0) + x(2) - x(1) + x(7) - x(4) + x(6) - x(5));
  const Vec3 c = 0.25 * (x(4) - x(0) + x(5) - x(1) + x(6) - x(2) + x(7) - x(3));
  return a.dot(b.cross(c));
}

bool hex_inverted(const HexMesh& mesh, const Hex& h) {
  for (int c = 0; c < 8; ++c) {
    const auto& nb = kCornerNeighbours[c];
    if (corner_det(mesh, {h[c], h[nb[0]], h[nb[1]], h[nb[2]]}) <= 0.0) return true;
  }
  return centre_det(mesh, h) <= 0.0;
}

Setup make_setup(const HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                 const std::vector<std::uint8_t>& keep_fixed) {
  check_input(mesh, domain);
  Setup s;
  const int n = mesh.node_count();
  s.residuals_per_corner = options.objective == SmoothingObjective::Oddy ? kOddyResiduals : kConditionResiduals;

  // Unique edge neighbours (CSR).
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(mesh.hexes.size() * 24);
  for (const Hex& h : mesh.hexes)
    for (const auto& e : kHexEdges) {
      pairs.emplace_back(h[e[0]], h[e[1]]);
      pairs.emplace_back(h[e[1]], h[e[0]]);
    }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  s.edge_offsets.assign(n + 1, 0);
  for (const auto& p : pairs) ++s.edge_offsets[p.first + 1];
  for (int v = 0; v < n; ++v) s.edge_offsets[v + 1] += s.edge_offsets[v];
  s.edge_neighbours.resize(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) s.edge_neighbours[i] = pairs[i].second;

  // L from the edges that have a length (a flat pillow has zero-length ones).
  Box3 box;
  for (const Vec3& p : mesh.positions) box.extend(p);
  const double tiny = 1e-12 * std::max(box.diagonal(), 1e-300);
  double sum = 0.0;
  long count = 0;
  for (const auto& p : pairs)
    if (p.first < p.second) {
      const double len = (mesh.positions[p.first] - mesh.positions[p.second]).norm();
      if (len > tiny) sum += len, ++count;
    }
  if (count == 0 && !mesh.hexes.empty())
    throw InputError("", "every hex edge has zero length", "smoothing input");
  s.edge_length = count ? sum / static_cast<double>(count) : 1.0;

  for (int v = 0; v < static_cast<int>(mesh.constraints.size()); ++v)
    if (mesh.constraints[v].role != NodeRole::Interior) s.constrained_nodes.push_back(v);

  // Free nodes: breadth-first distance (in hex edges) from the boundary and constrained nodes.
  s.is_free.assign(n, 0);
  if (options.free_layers < 0) {
    for (const Hex& h : mesh.hexes)
      for (int v : h) s.is_free[v] = 1;
  } else {
    std::vector<int> depth(n, -1), frontier;
    for (const auto& q : boundary_quads(mesh))
      for (int v : q.nodes)
        if (depth[v] < 0) depth[v] = 0, frontier.push_back(v);
    for (int v : s.constrained_nodes)
      if (depth[v] < 0) depth[v] = 0, frontier.push_back(v);
    for (int d = 0; d < options.free_layers && !frontier.empty(); ++d) {
      std::vector<int> next;
      for (int v : frontier)
        for (int k = s.edge_offsets[v]; k < s.edge_offsets[v + 1]; ++k) {
          const int w = s.edge_neighbours[k];
          if (depth[w] < 0) depth[w] = d + 1, next.push_back(w);
        }
      frontier.swap(next);
    }
    for (int v = 0; v < n; ++v) s.is_free[v] = depth[v] >= 0;
  }
  for (int v : s.constrained_nodes) s.is_free[v] = 1;
  if (!keep_fixed.empty()) {
    for (int v = 0; v < n; ++v)
      if (keep_fixed[v]) s.is_free[v] = 0;
    s.constrained_nodes.erase(std::remove_if(s.constrained_nodes.begin(), s.constrained_nodes.end(),
                                             [&](int v) { return keep_fixed[v] != 0; }),
                              s.constrained_nodes.end());
  }
  collect_free(mesh, s);
  // An inverted hex must be able to move, and the kept nodes behind it must not pin the tangle:
  // free the nodes of the hexes within options.tangle_free_rings rings of it. A pass smoothed beside
  // others frees no more later (tri_plate_holes: six slabs kept 5-83 hexes inverted after their
  // capped steps, with the primitive nodes one layer behind the envelope held). The default
  // crank: min SJ 0.269 -> 0.354 with the worst-hex phase. Not where the problem is smoothed in
  // parts (smooth_mesh_in_frame, options.tangle_free_rings): avax_Bunny's untangling then became
  // a 66,934-node problem instead of 49,748 and untangled worse per round (1,541 -> 518 inverted
  // against -> 273); held in the local untangling only, the run still took 230 s instead of 157 s.
  add_tangle_rings(mesh, s, options.tangle_free_rings, keep_fixed);
  return s;
}

namespace {

// round(log3(mean edge of h / L)), within [-6, 6]; 0 for a hex with no length.
std::int8_t size_level(const HexMesh& mesh, const Hex& h, double L) {
  double sum = 0.0;
  for (const auto& e : kHexEdges) sum += (mesh.positions[h[e[0]]] - mesh.positions[h[e[1]]]).norm();
  const double mean = sum / 12.0;
  if (!(mean > 0.0) || !(L > 0.0)) return 0;
  const long level = std::lround(std::log(mean / L) / std::log(3.0));
  return static_cast<std::int8_t>(std::clamp(level, -6L, 6L));
}

}  // namespace

double level_volume_factor(int level) { return std::pow(27.0, level); }

void collect_free(const HexMesh& mesh, Setup& s) {
  s.free_nodes.clear();
  for (int v = 0; v < mesh.node_count(); ++v)
    if (s.is_free[v]) s.free_nodes.push_back(v);
  s.corners.clear();
  s.hexes.clear();
  s.corner_level.clear();
  s.hex_level.clear();
  for (int id = 0; id < mesh.hex_count(); ++id) {
    const Hex& h = mesh.hexes[id];
    bool any = false;
    const std::int8_t level = size_level(mesh, h, s.edge_length);
    for (int c = 0; c < 8; ++c) {
      const auto& nb = kCornerNeighbours[c];
      const CornerNodes cn{h[c], h[nb[0]], h[nb[1]], h[nb[2]]};
      if (s.is_free[cn[0]] || s.is_free[cn[1]] || s.is_free[cn[2]] || s.is_free[cn[3]])
        s.corners.push_back(cn), s.corner_level.push_back(level), any = true;
    }
    if (any) s.hexes.push_back(id), s.hex_level.push_back(level);
  }
}

HexIncidence::HexIncidence(const HexMesh& mesh) : start(mesh.node_count() + 1, 0) {
  for (const Hex& h : mesh.hexes)
    for (int v : h) ++start[v + 1];
  for (int v = 0; v < mesh.node_count(); ++v) start[v + 1] += start[v];
  hexes.resize(start.back());
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (int h = 0; h < mesh.hex_count(); ++h)
    for (int v : mesh.hexes[h]) hexes[fill[v]++] = h;
}

Setup sub_setup(const HexMesh& mesh, const HexIncidence& incidence, const Setup& full,
                const std::vector<int>& free_nodes, bool confined) {
  Setup s;
  s.is_free.assign(mesh.node_count(), 0);
  for (int v : free_nodes) s.is_free[v] = 1;
  s.free_nodes = free_nodes;
  for (int v : free_nodes)
    if (!mesh.constraints.empty() && mesh.constraints[v].role != NodeRole::Interior) s.constrained_nodes.push_back(v);
  for (int v : free_nodes)
    for (int k = incidence.start[v]; k < incidence.start[v + 1]; ++k) s.hexes.push_back(incidence.hexes[k]);
  std::sort(s.hexes.begin(), s.hexes.end());
  s.hexes.erase(std::unique(s.hexes.begin(), s.hexes.end()), s.hexes.end());
  for (int id : s.hexes) {  // collect_free's order: hex, then corner
    const Hex& h = mesh.hexes[id];
    const std::int8_t level = size_level(mesh, h, full.edge_length);
    s.hex_level.push_back(level);
    for (int c = 0; c < 8; ++c) {
      const auto& nb = kCornerNeighbours[c];
      const CornerNodes cn{h[c], h[nb[0]], h[nb[1]], h[nb[2]]};
      if (s.is_free[cn[0]] || s.is_free[cn[1]] || s.is_free[cn[2]] || s.is_free[cn[3]])
        s.corners.push_back(cn), s.corner_level.push_back(level);
    }
  }
  s.edge_length = full.edge_length;
  s.residuals_per_corner = full.residuals_per_corner;
  s.confined = confined;
  return s;
}

std::vector<std::vector<int>> free_components(const HexMesh& mesh, const HexIncidence& incidence, const Setup& setup) {
  std::vector<int> group(mesh.node_count(), -1), stack;
  std::vector<std::vector<int>> components;
  for (int seed : setup.free_nodes) {
    if (group[seed] >= 0) continue;
    const int id = static_cast<int>(components.size());
    components.emplace_back();
    group[seed] = id;
    stack.assign(1, seed);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      components[id].push_back(v);
      for (int k = incidence.start[v]; k < incidence.start[v + 1]; ++k)
        for (int u : mesh.hexes[incidence.hexes[k]])
          if (setup.is_free[u] && group[u] < 0) group[u] = id, stack.push_back(u);
    }
    std::sort(components[id].begin(), components[id].end());
  }
  return components;
}

int worker_count(int count, int threads) { return std::max(1, std::min(threads, count)); }

void run_tasks(int count, int threads, const std::function<void(int, int)>& task) {
  const int t = worker_count(count, threads);
  std::vector<std::exception_ptr> errors(count);
  std::atomic<int> next{0};
  auto worker = [&](int w) {
    for (int i = next++; i < count; i = next++) {
      try {
        task(i, w);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < t; ++k) pool.emplace_back(worker, k);
  worker(0);
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

void grow_by_hex_rings(const HexMesh& mesh, std::vector<std::uint8_t>& marked, int rings) {
  for (int r = 0; r < rings; ++r) {
    std::vector<std::uint8_t> next = marked;
    for (const Hex& h : mesh.hexes)
      if (std::any_of(h.begin(), h.end(), [&](int v) { return marked[v] != 0; }))
        for (int v : h) next[v] = 1;
    marked.swap(next);
  }
}

namespace {

int free_rings_around_inverted(const HexMesh& mesh, Setup& s, int rings, const std::vector<std::uint8_t>& keep_fixed) {
  std::vector<std::uint8_t> near(mesh.node_count(), 0);
  for (const Hex& h : mesh.hexes)
    if (hex_inverted(mesh, h))
      for (int v : h) near[v] = 1;
  grow_by_hex_rings(mesh, near, rings);
  int added = 0;
  for (int v = 0; v < mesh.node_count(); ++v)
    if (near[v] && !s.is_free[v] && (keep_fixed.empty() || !keep_fixed[v])) s.is_free[v] = 1, ++added;
  if (added) collect_free(mesh, s);
  return added;
}

}  // namespace

int add_tangle_rings(const HexMesh& mesh, Setup& s, int rings, const std::vector<std::uint8_t>& keep_fixed) {
  s.tangle_rings = rings;
  return free_rings_around_inverted(mesh, s, rings, keep_fixed);
}

int free_around_inverted(const HexMesh& mesh, Setup& s) {
  if (s.confined) return 0;
  // Not one more ring per call: in parts (no ring at the start) that took sort_flywheel's finishing
  // places from max violation 0.045 L to 2.5 L (Hausdorff 0.06 % -> 1.5 %).
  return free_rings_around_inverted(mesh, s, s.tangle_rings + 1, {});
}

double min_scaled_jacobian_in(const HexMesh& mesh, const Setup& setup) {
  double m = std::numeric_limits<double>::infinity();
  for (int h : setup.hexes) m = std::min(m, hex_scaled_jacobian(hex_corners(mesh, h)));
  return m;
}

double min_corner_det_relative(const HexMesh& mesh, const Setup& setup) {
  double m = std::numeric_limits<double>::infinity();
  for (const auto& c : setup.corners) m = std::min(m, corner_det(mesh, c));
  for (int h : setup.hexes) m = std::min(m, centre_det(mesh, mesh.hexes[h]));
  const double l3 = setup.edge_length * setup.edge_length * setup.edge_length;
  return m / l3;
}

double min_corner_det_scaled(const HexMesh& mesh, const Setup& setup) {
  const double l3 = setup.edge_length * setup.edge_length * setup.edge_length;
  double m = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < setup.corners.size(); ++i)
    m = std::min(m, corner_det(mesh, setup.corners[i]) / (l3 * level_volume_factor(setup.corner_level[i])));
  for (size_t i = 0; i < setup.hexes.size(); ++i)
    m = std::min(m, centre_det(mesh, mesh.hexes[setup.hexes[i]]) / (l3 * level_volume_factor(setup.hex_level[i])));
  return m;
}

Measures measure(const HexMesh& mesh, const Domain& domain, const Setup& setup, const SmoothingOptions& options) {
  Measures m;
  double r[kOddyResiduals];
  for (const auto& c : setup.corners) {
    const double* p[4] = {mesh.positions[c[0]].data(), mesh.positions[c[1]].data(), mesh.positions[c[2]].data(),
                          mesh.positions[c[3]].data()};
    const bool ok = options.objective == SmoothingObjective::Oddy
                        ? oddy_corner_residual(p[0], p[1], p[2], p[3], r)
                        : condition_corner_residual(p[0], p[1], p[2], p[3], r);
    if (!ok) {
      m.objective = std::numeric_limits<double>::infinity();
      continue;
    }
    for (int i = 0; i < setup.residuals_per_corner; ++i) m.objective += r[i] * r[i];
  }
  double sum = 0.0;
  for (int v : setup.constrained_nodes) {
    const Vec3& x = mesh.positions[v];
    const double d = (x - constraint_target(domain, x, mesh.constraints[v])).norm() / setup.edge_length;
    if (m.max_violation_node < 0 || d > m.max_violation_relative) {
      m.max_violation_relative = d;
      m.max_violation_node = v;
    }
    sum += d;
  }
  if (!setup.constrained_nodes.empty()) m.mean_violation_relative = sum / setup.constrained_nodes.size();

  double sj_sum = 0.0;
  const size_t count = setup.confined ? setup.hexes.size() : mesh.hexes.size();
  m.min_scaled_jacobian = count == 0 ? 0.0 : std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < count; ++i) {
    const int h = setup.confined ? setup.hexes[i] : static_cast<int>(i);
    double sj = hex_scaled_jacobian(hex_corners(mesh, h));
    if (is_verdict_sentinel(QualityMetric::ScaledJacobian, sj)) sj = 0.0;
    m.min_scaled_jacobian = std::min(m.min_scaled_jacobian, sj);
    sj_sum += sj;
    if (hex_inverted(mesh, mesh.hexes[h])) ++m.inverted_hexes;
  }
  if (count > 0) m.mean_scaled_jacobian = sj_sum / count;
  return m;
}

void penalty_residual(const Domain& domain, const NodeConstraint& c, const double* x, double w, double fd_step,
                      double* residual, double* jacobian) {
  const Vec3 p(x[0], x[1], x[2]);
  const Vec3 y = constraint_target(domain, p, c);
  for (int i = 0; i < 3; ++i) residual[i] = w * (p[i] - y[i]);
  if (!jacobian) return;
  Eigen::Matrix3d dy = Eigen::Matrix3d::Zero();
  if (c.role != NodeRole::Junction) {
    for (int k = 0; k < 3; ++k) {
      Vec3 a = p, b = p;
      a[k] += fd_step;
      b[k] -= fd_step;
      dy.col(k) = (constraint_target(domain, a, c) - constraint_target(domain, b, c)) / (2.0 * fd_step);
    }
  }
  const Eigen::Matrix3d j = w * (Eigen::Matrix3d::Identity() - dy);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) jacobian[3 * r + k] = j(r, k);
}

void parallel_for(int begin, int end, int threads, const std::function<void(int)>& body) {
  const int n = end - begin;
  const int t = std::max(1, std::min(threads, n / 16));  // at least 16 items per thread
  if (t <= 1) {
    for (int i = begin; i < end; ++i) body(i);
    return;
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(t);
  pool.reserve(t);
  for (int k = 0; k < t; ++k) {
    const int lo = begin + static_cast<int>(static_cast<long>(n) * k / t);
    const int hi = begin + static_cast<int>(static_cast<long>(n) * (k + 1) / t);
    pool.emplace_back([lo, hi, &body, &error = errors[k]] {
      try {
        for (int i = lo; i < hi; ++i) body(i);
      } catch (...) {
        error = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace hf::smoothing_detail
