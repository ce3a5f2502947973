// The worst-hex phase (after the Oddy phase): a Ceres problem over the nodes of the hexes below
// options.worst_hex_threshold (where none is: the worst within worst_hex_margin of the worst) and
// `worst_hex_rings` rings around them, minimising
//   mu sum_frames (tau / sj)^p (worst_hex_residual.hpp: a smooth maximum of 1/SJ over the 9 frames
//   of every hex with a free node) + xi sum_k |(X_k - Y_k(X_k)) - (X0_k - Y_k(X0_k))|^2 / L^2 (the
//   penalty blocks of the Oddy phase at its last xi, holding each node's offset from its target)
//   + 1e-2 sum_free |X - X_round_start|^2 / L^2 (weak anchors, see Anchor) + the edge floors,
// so boundary nodes keep sliding on their patch / curve / junction and the worst hex rises. A round
// is kept only if it raises the region's smallest scaled Jacobian, inverts nothing and leaves every
// constrained node of the region within the constraint tolerance; otherwise the mesh goes back.
// No Oddy term: measured on the crank shaft (32 cells), Oddy + mu (tau/SJ)^8 reached min SJ 0.197
// (mu 100), 0.260 (mu 1e4) and the smooth maximum alone 0.263 in 3 rounds of 50 iterations, with
// mean SJ 0.8176 -> 0.828: the Oddy sum of the region (~2e4) only holds the worst hex back.
#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "solvers/smoothing_detail.hpp"
#include "solvers/worst_hex_cost.hpp"
#include "src/constraint_target.hpp"
#include "src/quality.hpp"

namespace hf::smoothing_detail {
namespace {

// r = w ((x - Y(x)) - (x0 - Y(x0))): the node's offset from its target held where the Oddy phase
// left it. A node slides along its patch / curve as freely as under the plain penalty, but one that
// snapping left a little off (a snap that would have cost quality) is not pulled in at the worst
// hex's expense: nop_cuboid_torus_with_step at the last xi (3e9) pulled nodes 7e-4 L off back in
// and lowered min SJ 0.026 -> 0.019, while the softer first xi (3e5) let nodes use the whole
// tolerance, which the final snap then refused to undo (crank shaft symmetry planes 1e-6 off).
class Penalty final : public ceres::SizedCostFunction<3, 3> {
 public:
  Penalty(const Domain& domain, NodeConstraint c, double w, double fd_step, const Vec3& start)
      : domain_(domain), c_(c), w_(w), fd_step_(fd_step) {
    penalty_residual(domain_, c_, start.data(), w_, fd_step_, offset_, nullptr);
  }
  bool Evaluate(double const* const* p, double* r, double** jacobians) const override {
    penalty_residual(domain_, c_, p[0], w_, fd_step_, r, jacobians && jacobians[0] ? jacobians[0] : nullptr);
    for (int k = 0; k < 3; ++k) r[k] -= offset_[k];
    return true;
  }

 private:
  const Domain& domain_;
  NodeConstraint c_;
  double w_, fd_step_;
  double offset_[3];
};

// r = w (x - x0) / L: each free node held weakly where the round found it. The smooth maximum sees
// only the worst frames, so without it the nodes that do not shape them drift as the solver's path
// happens to take them (l_block at 10 cells in mm and in m: nodes 3 % of the diagonal apart).
class Anchor final : public ceres::SizedCostFunction<3, 3> {
 public:
  Anchor(const Vec3& start, double w) : start_(start), w_(w) {}
  bool Evaluate(double const* const* p, double* r, double** jacobians) const override {
    for (int k = 0; k < 3; ++k) r[k] = w_ * (p[0][k] - start_[k]);
    if (jacobians && jacobians[0])
      for (int k = 0; k < 9; ++k) jacobians[0][k] = k % 4 == 0 ? w_ : 0.0;
    return true;
  }

 private:
  Vec3 start_;
  double w_;
};

constexpr double kAnchorWeight = 1e-2;  // against mu = 1 on the smooth maximum

double max_violation(const HexMesh& mesh, const Domain& domain, const Setup& s) {
  double worst = 0.0;
  for (int v : s.constrained_nodes)
    worst = std::max(worst, (mesh.positions[v] - constraint_target(domain, mesh.positions[v], mesh.constraints[v])).norm());
  return worst / s.edge_length;
}

constexpr int kMarginHexes = 256;  // at most this many hexes targeted within the margin

// The region of one round: the full problem's free nodes within the rings around the hexes below
// the threshold, except `retired` ones (empty: nothing to do).
std::vector<int> region_nodes(const HexMesh& mesh, const Setup& full, const SmoothingOptions& o,
                              const std::vector<std::uint8_t>& retired) {
  std::vector<double> sj(mesh.hex_count(), std::numeric_limits<double>::infinity());
  double worst = std::numeric_limits<double>::infinity();
  for (int h = 0; h < mesh.hex_count(); ++h) {
    bool free_hex = false;
    for (int v : mesh.hexes[h]) free_hex = free_hex || (full.is_free[v] && !retired[v]);
    if (!free_hex) continue;
    sj[h] = hex_scaled_jacobian(hex_corners(mesh, h));
    worst = std::min(worst, sj[h]);
  }
  std::vector<std::uint8_t> near(mesh.node_count(), 0);
  if (worst < o.worst_hex_threshold) {
    for (int h = 0; h < mesh.hex_count(); ++h)
      if (sj[h] < o.worst_hex_threshold)
        for (int v : mesh.hexes[h]) near[v] = 1;
  } else {
    // Within the margin: the kMarginHexes worst only, by SJ then id (jack_ink, worst 0.51: the
    // whole margin was 41,488 free nodes, 17.5 s for +0.016).
    std::vector<int> within;
    for (int h = 0; h < mesh.hex_count(); ++h)
      if (sj[h] < worst + o.worst_hex_margin) within.push_back(h);
    auto by_sj = [&](int a, int b) { return sj[a] < sj[b] || (sj[a] == sj[b] && a < b); };
    if (within.size() > static_cast<size_t>(kMarginHexes)) {
      std::nth_element(within.begin(), within.begin() + kMarginHexes, within.end(), by_sj);
      within.resize(kMarginHexes);
    }
    for (int h : within)
      for (int v : mesh.hexes[h]) near[v] = 1;
  }
  grow_by_hex_rings(mesh, near, o.worst_hex_rings);
  std::vector<int> nodes;
  for (int v : full.free_nodes)
    if (near[v] && !retired[v]) nodes.push_back(v);
  return nodes;
}

double max_edge_ratio_in(const HexMesh& mesh, const Setup& s) {
  double worst = 0.0;
  for (int h : s.hexes) worst = std::max(worst, hex_edge_ratio(hex_corners(mesh, h)));
  return worst;
}

// How much a round whose worst hex is already above the threshold (targeted by the margin) may
// raise its region's largest edge ratio: the smooth maximum of 1/SJ alone stretches fair hexes
// (cavity_box, worst 0.41: edge ratio 3.7 -> 7.6). Below the threshold the worst hex comes first
// (the same guard there: crank 0.31 -> 0.15, t_slot_block 0.39 -> 0.20; with 1.5x instead of
// 1.05x there: crank 0.17, 9 scenarios below their bounds: its gains come with stretching).
// Up to kFairEdgeRatio it may grow freely (a transition hex of the 3-refinement templates has about 3
// as built; the distorted block of the tests went 1.7 -> 2.0 with its worst hex 0.37 -> 0.93).
constexpr double kEdgeRatioGrowth = 1.05, kFairEdgeRatio = 3.0;

// The shortest an edge may become in the phase, relative to its length at the start (the Oddy
// phase's result, whose edges are sane: crank, shortest 0.19 of the mean).
constexpr double kEdgeFloor = 0.5;

// One round: returns true if kept.
bool worst_hex_round(HexMesh& mesh, const Domain& domain, const Setup& s, const SmoothingOptions& o, double xi,
                     const std::vector<Vec3>& phase_start, double& before, double& after) {
  before = min_scaled_jacobian_in(mesh, s);
  after = before;
  if (!(before > 0.0) || !std::isfinite(before)) return false;  // inverted or empty: not this phase's job
  const double violation_before = max_violation(mesh, domain, s);
  const double ratio_before = max_edge_ratio_in(mesh, s);
  double tau = before;
  const int half_p = o.worst_hex_power / 2;
  const double sqrt_mu = std::sqrt(o.worst_hex_weight);
  WorstHexCornerCost corner_cost(&tau, half_p, sqrt_mu);
  WorstHexCentreCost centre_cost(&tau, half_p, sqrt_mu);
  std::vector<std::unique_ptr<Penalty>> penalties;
  const double w = std::sqrt(xi) / s.edge_length, fd_step = 1e-6 * s.edge_length;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.disable_all_safety_checks = true;
  ceres::Problem problem(po);
  auto block = [&](int v) { return mesh.positions[v].data(); };
  for (const auto& c : s.corners) {
    problem.AddResidualBlock(&corner_cost, nullptr, block(c[0]), block(c[1]), block(c[2]), block(c[3]));
  }
  for (int id : s.hexes) {
    const Hex& h = mesh.hexes[id];
    problem.AddResidualBlock(&centre_cost, nullptr, block(h[0]), block(h[1]), block(h[2]), block(h[3]), block(h[4]),
                             block(h[5]), block(h[6]), block(h[7]));
  }
  for (int v : s.constrained_nodes) {
    penalties.push_back(std::make_unique<Penalty>(domain, mesh.constraints[v], w, fd_step, mesh.positions[v]));
    problem.AddResidualBlock(penalties.back().get(), nullptr, block(v));
  }
  // Every edge of the region with a free node keeps kEdgeFloor of its length at the phase's start.
  std::vector<std::pair<int, int>> edges;
  for (int id : s.hexes)
    for (const auto& e : kHexEdges) {
      const int a = mesh.hexes[id][e[0]], b = mesh.hexes[id][e[1]];
      if (s.is_free[a] || s.is_free[b]) edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::vector<std::unique_ptr<EdgeFloorCost>> floors;
  floors.reserve(edges.size());
  for (const auto& [a, b] : edges) {
    floors.push_back(std::make_unique<EdgeFloorCost>(kEdgeFloor * (phase_start[a] - phase_start[b]).norm(), sqrt_mu));
    problem.AddResidualBlock(floors.back().get(), nullptr, block(a), block(b));
  }
  std::vector<std::unique_ptr<Anchor>> anchors;
  anchors.reserve(s.free_nodes.size());
  for (int v : s.free_nodes) {
    anchors.push_back(std::make_unique<Anchor>(mesh.positions[v], std::sqrt(kAnchorWeight) / s.edge_length));
    problem.AddResidualBlock(anchors.back().get(), nullptr, block(v));
  }
  std::vector<double*> blocks;
  problem.GetParameterBlocks(&blocks);
  for (double* b : blocks) {
    const long v = (b - mesh.positions.front().data()) / 3;
    if (!s.is_free[v]) problem.SetParameterBlockConstant(b);
  }
  std::vector<Vec3> saved;  // only the region's nodes: others may be another region's, moving
  saved.reserve(s.free_nodes.size());
  for (int v : s.free_nodes) saved.push_back(mesh.positions[v]);
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::CGNR;
  so.preconditioner_type = ceres::JACOBI;
  so.max_linear_solver_iterations = o.max_linear_iterations;
  so.max_num_iterations = o.worst_hex_iterations;
  // Not Ceres' 1e-6: the first LM steps on this objective are often rejected (a frame would invert
  // or its 1/SJ^p grows), and the first accepted step after the radius has shrunk changes the cost
  // by less than 1e-6 of it, which ended the solve at once with nothing gained: t_slot_block stayed
  // at min SJ 0.199 (8 rejected steps, then |dcost|/cost 9.6e-7); with 1e-10 it rose to 0.394.
  so.function_tolerance = 1e-10;
  so.max_solver_time_in_seconds = o.max_seconds_per_step;
  so.num_threads = 1;  // deterministic, as the other phases
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  after = min_scaled_jacobian_in(mesh, s);
  const double violation_after = max_violation(mesh, domain, s);
  bool inverted = false;
  for (int h : s.hexes) inverted = inverted || hex_inverted(mesh, mesh.hexes[h]);
  const bool keep = !inverted && after > before &&
                    violation_after <= std::max(o.tolerance_relative, violation_before) &&
                    (before < o.worst_hex_threshold ||
                     max_edge_ratio_in(mesh, s) <= std::max(kEdgeRatioGrowth * ratio_before, kFairEdgeRatio));
  if (!keep) {
    for (size_t k = 0; k < saved.size(); ++k) mesh.positions[s.free_nodes[k]] = saved[k];
    after = before;
  }
  return keep;
}

}  // namespace

void worst_hex_phase(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                     const std::vector<std::uint8_t>& keep_fixed, double xi, SmoothingReport& report) {
  if (options.worst_hex_rounds <= 0 || options.method != SmoothingMethod::Global || mesh.hexes.empty()) return;
  const auto t0 = std::chrono::steady_clock::now();
  const Setup full = make_setup(mesh, domain, options, keep_fixed);
  const HexIncidence incidence(mesh);
  // Each group of the region that no hex joins is its own problem, with its own tau (its smallest
  // scaled Jacobian) and its own keep-or-undo; the groups run side by side (they share no node a
  // problem moves or reads). A group whose round was undone is not tried again.
  std::vector<std::uint8_t> retired(mesh.node_count(), 0);
  const std::vector<Vec3> phase_start = mesh.positions;
  for (int round = 0; round < options.worst_hex_rounds; ++round) {
    const std::vector<int> region = region_nodes(mesh, full, options, retired);
    if (region.empty()) break;
    report.worst_hex_free_nodes = std::max(report.worst_hex_free_nodes, static_cast<int>(region.size()));
    const Setup whole = sub_setup(mesh, incidence, full, region, false);
    const std::vector<std::vector<int>> groups = free_components(mesh, incidence, whole);
    std::vector<std::uint8_t> kept(groups.size(), 0);
    std::vector<int> snapped(groups.size(), 0);
    run_tasks(static_cast<int>(groups.size()), options.num_threads, [&](int g, int) {
      const Setup s = sub_setup(mesh, incidence, full, groups[g], true);
      double before = 0.0, after = 0.0;
      kept[g] = worst_hex_round(mesh, domain, s, options, xi, phase_start, before, after) ? 1 : 0;
      if (kept[g] && options.snap_to_targets) snapped[g] = snap_to_targets(mesh, domain, s, &incidence);
    });
    bool any = false;
    for (size_t g = 0; g < groups.size(); ++g) {
      any = any || kept[g];
      report.snapped_nodes += snapped[g];
      if (!kept[g])
        for (int v : groups[g]) retired[v] = 1;
    }
    if (!any) break;
    ++report.worst_hex_rounds;
  }
  report.worst_hex_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Measures m = measure(mesh, domain, full, options);
  report.max_violation_relative = m.max_violation_relative;
  report.max_violation_node = m.max_violation_node;
  report.mean_violation_relative = m.mean_violation_relative;
  report.min_scaled_jacobian = m.min_scaled_jacobian;
  report.mean_scaled_jacobian = m.mean_scaled_jacobian;
  report.inverted_hexes = m.inverted_hexes;
}

}  // namespace hf::smoothing_detail
