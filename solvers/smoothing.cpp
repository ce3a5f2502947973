// smooth_mesh(): the penalty schedule, the untangling phase and the stopping rule, around whichever
// method minimises psi at a given xi.
#include "solvers/smoothing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <atomic>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include <glog/logging.h>

#include "solvers/normalized_domain.hpp"
#include "solvers/smoothing_detail.hpp"
#include "src/common/errors.hpp"
#include "src/constraint_target.hpp"
#include "src/quality.hpp"

namespace hf {
namespace {

using namespace smoothing_detail;
using Clock = std::chrono::steady_clock;

constexpr double kMinUntangleEpsilon = 1e-6;  // floor of the shrinking untangling eps (in L^3)
constexpr int kStalledStepsAllowed = 2;       // penalty steps in a row that leave a tangle no smaller

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

// The nodes within `layers` hex layers of an inverted hex that `full` frees, and the constrained
// ones among them: a small problem for untangling a few scattered tangles.
Setup local_untangle_setup(const HexMesh& mesh, const Setup& full, int layers) {
  std::vector<std::uint8_t> near(mesh.node_count(), 0);
  auto mark_if_inverted = [&](const Hex& h) {
    if (hex_inverted(mesh, h))
      for (int v : h) near[v] = 1;
  };
  if (full.confined)
    for (int h : full.hexes) mark_if_inverted(mesh.hexes[h]);
  else
    for (const Hex& h : mesh.hexes) mark_if_inverted(h);
  grow_by_hex_rings(mesh, near, layers);
  Setup local = full;
  for (int v = 0; v < mesh.node_count(); ++v) local.is_free[v] = full.is_free[v] && near[v];
  local.constrained_nodes.clear();
  for (int v : full.constrained_nodes)
    if (local.is_free[v]) local.constrained_nodes.push_back(v);
  collect_free(mesh, local);
  return local;
}

// Escobar's eps across untangling rounds: the small first eps as long as each round leaves fewer
// hexes inverted (delta shrinks with the smallest determinant, so it closes in); once a round
// makes no progress, the large retry eps (gets most of a tangle out fast), tenfold smaller per
// further round. Measured on the crank shaft at 84 cells: the local problem leaves 3 of ~300
// inverted after the first round; jumping to the large eps there re-tangled 41 and never
// recovered in four rounds, a second small round finishes.
class UntangleEpsilon {
 public:
  explicit UntangleEpsilon(const SmoothingOptions& o) : o_(o) {}
  double value() const {
    return retries_ == 0 ? o_.untangle_epsilon_relative
                         : std::max(o_.untangle_epsilon_retry_relative * std::pow(0.1, retries_ - 1), kMinUntangleEpsilon);
  }
  void after_round(int inverted_before, int inverted_after) {
    if (retries_ > 0 || inverted_after >= inverted_before) ++retries_;
  }
  void restart() { retries_ = 0; }

 private:
  const SmoothingOptions& o_;
  int retries_ = 0;
};

// The measures a step report and the whole run's report share.
template <typename Report>
void record(const Measures& m, Report& r) {
  r.max_violation_relative = m.max_violation_relative;
  r.max_violation_node = m.max_violation_node;
  r.mean_violation_relative = m.mean_violation_relative;
  r.min_scaled_jacobian = m.min_scaled_jacobian;
  r.mean_scaled_jacobian = m.mean_scaled_jacobian;
  r.inverted_hexes = m.inverted_hexes;
}

int inverted_hexes_in(const HexMesh& mesh, const Setup& setup) {
  int n = 0;
  for (int h : setup.hexes) n += hex_inverted(mesh, mesh.hexes[h]) ? 1 : 0;
  return n;
}

// One regularised minimisation (the solver moves mesh) with Escobar's delta for the smallest
// corner determinant now, each in units of its own cell's size ((3^level L)^3; the solver scales
// delta back by 27^level), eps from the schedule, which then learns whether the round helped.
// Escobar: the regularised optimum itself is untangled when eps is small (h(det) ~ det for
// det >> delta).
SolveOutcome untangle_round(StepSolver& solver, const HexMesh& mesh, const Setup& setup, UntangleEpsilon& eps,
                            double xi) {
  const double l3 = setup.edge_length * setup.edge_length * setup.edge_length;
  const int before = inverted_hexes_in(mesh, setup);
  const double e = eps.value();
  const double smallest_scaled = min_corner_det_scaled(mesh, setup);
  SolveOutcome out = solver.solve(xi, l3 * std::sqrt(e * (e - smallest_scaled)));
  eps.after_round(before, inverted_hexes_in(mesh, setup));
  return out;
}

std::string objective_name(const SmoothingOptions& o) {
  return o.objective == SmoothingObjective::Oddy ? "oddy" : "condition";
}

}  // namespace

namespace smoothing_detail {

int snap_to_targets(HexMesh& mesh, const Domain& domain, const Setup& setup, const HexIncidence* incidence) {
  std::optional<HexIncidence> own;
  if (!incidence) incidence = &own.emplace(mesh);
  // min scaled Jacobian of v's hexes, -inf if one is inverted (a corner or the centre)
  auto worst_at = [&](int v) {
    double worst = std::numeric_limits<double>::infinity();
    for (int k = incidence->start[v]; k < incidence->start[v + 1]; ++k) {
      const int h = incidence->hexes[k];
      if (hex_inverted(mesh, mesh.hexes[h])) return -std::numeric_limits<double>::infinity();
      worst = std::min(worst, hex_scaled_jacobian(hex_corners(mesh, h)));
    }
    return worst;
  };
  int moved = 0;
  for (int v : setup.constrained_nodes) {
    const Vec3 old = mesh.positions[v];
    const Vec3 y = constraint_target(domain, old, mesh.constraints[v]);
    if (y == old) continue;
    const double before = worst_at(v);
    mesh.positions[v] = y;
    if (worst_at(v) < kSnapKeptQuality * before)
      mesh.positions[v] = old;
    else
      ++moved;
  }
  return moved;
}

}  // namespace smoothing_detail

void set_solver_log_quiet(bool quiet) {
  FLAGS_minloglevel = quiet ? google::GLOG_FATAL : google::GLOG_INFO;
}

SmoothingReport smooth_mesh(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                            const ProgressFn& progress) {
  return smooth_mesh(mesh, domain, options, progress, {});
}

namespace {

// The local untangling of the tangles `setup` frees (see untangle_locally).
void untangle_near(HexMesh& mesh, const Domain& domain, const Setup& setup, const SmoothingOptions& options,
                   SmoothingReport& report, const ProgressFn& progress) {
  // Rebuilt round by round around what is still inverted once that has at least halved: the flat
  // pillow of bench_smoothing goes 11,502 -> 4 -> 1 -> 1 -> 0 inverted hexes, and rounds 2-4 ran
  // over the first round's problem, nearly every free node (26.7 s for 103k hexes).
  Setup local;
  std::unique_ptr<StepSolver> local_solver;
  int built_for = 0;  // inverted hexes when the local problem was built
  UntangleEpsilon eps(options);
  // A large tangle takes minutes here, before any penalty step: say so as it goes.
  int round_now = 0, inverted_now = 0;
  auto on_iteration = [&](int it) {
    report_progress(progress, "smoothing", 0.0,
                    "untangling " + std::to_string(inverted_now) + " inverted hexes on " + std::to_string(local.free_nodes.size()) +
                        " nodes: round " + std::to_string(round_now + 1) + ", iteration " + std::to_string(it));
  };
  for (int round = 0; round < options.untangle_max_rounds; ++round) {
    if (min_corner_det_relative(mesh, setup) > 0.0) break;
    const int inverted = inverted_hexes_in(mesh, setup);
    round_now = round;
    inverted_now = inverted;
    if (!local_solver || 2 * inverted <= built_for) {
      local_solver.reset();  // it refers to local
      local = local_untangle_setup(mesh, setup, options.untangle_local_layers);
      local_solver = make_global_solver(mesh, domain, local, options, progress ? on_iteration : std::function<void(int)>{});
      built_for = inverted;
      report.local_untangle_free_nodes = std::max(report.local_untangle_free_nodes, static_cast<int>(local.free_nodes.size()));
    }
    if (min_corner_det_relative(mesh, local) > 0.0) break;
    report.local_untangle_iterations +=
        untangle_round(*local_solver, mesh, local, eps, options.untangle_penalty_xi).iterations;
    ++report.local_untangle_rounds;
  }
}

// Scattered tangles first on their own small problem (global method): an LM iteration over every
// free node costs the same whether one hex or a thousand are inverted. Tangles whose neighbourhoods
// no hex joins are separate problems, side by side (confined: each reads and moves only its own
// hexes' nodes, so the mesh does not depend on the thread count). Counts go to report.
void untangle_locally(HexMesh& mesh, const Domain& domain, const Setup& setup, const SmoothingOptions& options,
                      SmoothingReport& report, const ProgressFn& progress) {
  if (options.untangle_local_layers <= 0 || min_corner_det_relative(mesh, setup) > 0.0) return;
  const auto t_local = Clock::now();
  const HexIncidence incidence(mesh);
  const std::vector<std::vector<int>> groups =
      free_components(mesh, incidence, local_untangle_setup(mesh, setup, options.untangle_local_layers));
  if (groups.size() <= 1) {
    untangle_near(mesh, domain, setup, options, report, progress);
  } else {
    std::mutex progress_mutex;
    ProgressFn locked;
    if (progress)
      locked = [&](std::string_view stage, double f, std::string_view detail) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        progress(stage, f, detail);
      };
    std::vector<SmoothingReport> reports(groups.size());
    run_tasks(static_cast<int>(groups.size()), options.num_threads, [&](int g, int) {
      untangle_near(mesh, domain, sub_setup(mesh, incidence, setup, groups[g], true), options, reports[g], locked);
    });
    int free_nodes = 0, rounds = 0;
    for (const SmoothingReport& r : reports) {
      free_nodes += r.local_untangle_free_nodes;
      rounds = std::max(rounds, r.local_untangle_rounds);  // side by side
      report.local_untangle_iterations += r.local_untangle_iterations;
    }
    report.local_untangle_free_nodes = std::max(report.local_untangle_free_nodes, free_nodes);
    report.local_untangle_rounds += rounds;
  }
  report.local_untangle_seconds += seconds_since(t_local);
}

// One smoothing problem over the nodes `setup` frees (options validated).
SmoothingReport smooth_one_problem(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                                   const ProgressFn& progress, Setup setup) {
  const auto t_start = Clock::now();
  SmoothingReport report;
  report.free_nodes = static_cast<int>(setup.free_nodes.size());
  report.constrained_nodes = static_cast<int>(setup.constrained_nodes.size());
  report.mean_edge_length_world = setup.edge_length;
  const Measures initial = measure(mesh, domain, setup, options);
  report.initial_inverted_hexes = initial.inverted_hexes;
  if (mesh.hexes.empty()) {
    report.converged = true;
    report.reason = "empty mesh";
    return report;
  }

  int step_now = 0;
  double reported = 0.0;  // progress never goes back, though each minimisation restarts its count
  auto on_iteration = [&](int it) {
    const double f = (step_now + std::min(1.0, it / double(options.max_iterations_per_step))) / options.penalty_steps;
    reported = std::max(reported, std::min(f, (step_now + 1.0) / options.penalty_steps));
    // The fraction assumes the whole schedule (most runs converge in 2 of 8 steps): say where it is.
    report_progress(progress, "smoothing", reported, format("penalty step %.0f, iteration %.0f", step_now, it));
  };
  std::unique_ptr<StepSolver> solver;
  auto build_solver = [&] {
    solver.reset();  // it refers to setup
    switch (options.method) {
      case SmoothingMethod::Global:
        solver = make_global_solver(mesh, domain, setup, options, progress ? on_iteration : std::function<void(int)>{});
        break;
      case SmoothingMethod::Local: solver = make_local_solver(mesh, domain, setup, options); break;
      case SmoothingMethod::Laplacian: solver = make_laplacian_solver(mesh, domain, setup, options); break;
    }
    report.residual_blocks = solver->residual_blocks();
  };
  build_solver();
  int grow_budget = options.untangle_grow_layers;

  if (options.method == SmoothingMethod::Global) untangle_locally(mesh, domain, setup, options, report, progress);

  Measures last = initial;
  int fewest_inverted = initial.inverted_hexes, stalled_steps = 0;
  double xi = options.penalty_xi0;
  UntangleEpsilon eps(options);  // over the whole run (continuation)
  for (int s = 0; s < options.penalty_steps; ++s) {
    step_now = s;
    const auto t_step = Clock::now();
    SmoothingStepReport r;
    r.step = s;
    r.xi = xi;
    auto add = [&r](const SolveOutcome& o) {
      r.iterations += o.iterations;
      r.termination += (r.termination.empty() ? "" : "+") + o.termination;
      if (!o.summary.empty()) r.solver_summaries.push_back(o.summary);
    };
    if (options.method == SmoothingMethod::Laplacian) {
      r.xi = 0.0;
      r.objective_kind = "laplacian";
      add(solver->solve(r.xi, 0.0));
    } else {
      int failed_in_a_row = 0;
      for (; r.untangle_rounds < options.untangle_max_rounds; ++r.untangle_rounds) {
        if (min_corner_det_relative(mesh, setup) > 0.0) break;
        r.untangle_xi = options.untangle_penalty_xi;
        add(untangle_round(*solver, mesh, setup, eps, r.untangle_xi));
        if (min_corner_det_relative(mesh, setup) > 0.0) continue;
        if (++failed_in_a_row >= 2 && grow_budget > 0 && free_around_inverted(mesh, setup) > 0) {
          --grow_budget;
          ++r.grown_layers;
          build_solver();
          report.free_nodes = static_cast<int>(setup.free_nodes.size());
          failed_in_a_row = 0;
          eps.restart();  // the enlarged problem starts again from the small eps
        }
      }
      if (s == 0 && report.local_untangle_rounds > 0) {  // the local untangling belongs to step 0
        r.untangle_rounds += report.local_untangle_rounds;
        r.iterations += report.local_untangle_iterations;
        r.termination = "local untangling" + (r.termination.empty() ? "" : "+" + r.termination);
        r.untangle_xi = options.untangle_penalty_xi;
      }
      r.objective_kind = (r.untangle_rounds ? "untangle+" : "") + objective_name(options);
      if (min_corner_det_relative(mesh, setup) > 0.0)
        add(solver->solve(r.xi, 0.0));
      else
        r.objective_kind = "untangle";
    }
    last = measure(mesh, domain, setup, options);
    r.objective = last.objective;
    record(last, r);
    r.time_seconds = seconds_since(t_step) + (s == 0 ? report.local_untangle_seconds : 0.0);
    report.steps.push_back(r);
    reported = (s + 1.0) / options.penalty_steps;
    report_progress(progress, "smoothing", reported,
                    format("step %.0f xi %.3g max violation %.3g", s, r.xi, r.max_violation_relative));
    if (last.inverted_hexes == 0 && last.max_violation_relative <= options.tolerance_relative) {
      report.converged = true;
      report.reason = format("constraints within %.3g L and no inverted hex after penalty step %.0f",
                             options.tolerance_relative, s);
      break;
    }
    // A tangle that two whole steps of untangling did not shrink below its best will not shrink in
    // the next ones either: stop and say so, rather than repeating the schedule (on the models that
    // end inverted this was most of the time); the caller may release constraints. Two, not one:
    // tetg_gear went 808, 716, 823, then 68, 46, ..., 38.
    if (last.inverted_hexes > 0 && options.method != SmoothingMethod::Laplacian) {
      stalled_steps = last.inverted_hexes < fewest_inverted ? 0 : stalled_steps + 1;
      fewest_inverted = std::min(fewest_inverted, last.inverted_hexes);
      if (stalled_steps >= kStalledStepsAllowed) {
        report.reason = "untangling stalled: " + std::to_string(last.inverted_hexes) +
                        " inverted hexes after penalty step " + std::to_string(s) + ", no fewer than " +
                        std::to_string(fewest_inverted) + " after an earlier step";
        break;
      }
    }
    // A stiffer penalty would pin a tangled boundary in place: xi grows only once the mesh is valid.
    if (last.inverted_hexes == 0 || options.method == SmoothingMethod::Laplacian) xi *= options.penalty_growth;
  }
  if (!report.converged && report.reason.empty()) {
    report.reason = format("penalty schedule exhausted: max violation %.3g L (tolerance %.3g L)",
                           last.max_violation_relative, options.tolerance_relative) +
                    ", " + std::to_string(last.inverted_hexes) + " inverted hexes";
  }
  if (report.converged && options.snap_to_targets) {
    report.snapped_nodes = snap_to_targets(mesh, domain, setup);
    last = measure(mesh, domain, setup, options);
  }
  record(last, report);
  report.time_seconds = seconds_since(t_start);
  return report;
}

// Slab of each free node of `full`, and how many slabs there are (at most `parts`; -1 for the
// other nodes). Slabs are runs of consecutive breadth-first layers of the hex graph (two nodes are
// neighbours if they share a hex), grown from the nodes at the low end of the longest axis and cut
// where the free nodes before a layer reach the next k/parts. A hex's nodes are pairwise
// neighbours, so they lie in at most two consecutive layers and a hex touches at most two
// consecutive slabs, however graded the mesh (cut by coordinate, a coarse hex spanned three thin
// slabs): each seam meets only the next seams.
std::pair<std::vector<int>, int> slabs_of(const HexMesh& mesh, const HexIncidence& incidence, const Setup& full,
                                          int parts) {
  const int n = mesh.node_count();
  const std::vector<int>& start = incidence.start;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int v : full.free_nodes) lo = lo.cwiseMin(mesh.positions[v]), hi = hi.cwiseMax(mesh.positions[v]);
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  std::vector<int> by_coordinate;
  for (int v = 0; v < n; ++v)
    if (start[v + 1] > start[v]) by_coordinate.push_back(v);
  std::sort(by_coordinate.begin(), by_coordinate.end(), [&](int a, int b) {
    const double pa = mesh.positions[a][axis], pb = mesh.positions[b][axis];
    return pa < pb || (pa == pb && a < b);
  });
  // Breadth first from the lowest nodes (within half an edge of the lowest); a part of the mesh
  // the search does not reach (another body) starts again from its own lowest nodes.
  std::vector<int> layer(n, -1), queue;
  queue.reserve(by_coordinate.size());
  for (size_t i = 0; i < by_coordinate.size(); ++i) {
    if (layer[by_coordinate[i]] >= 0) continue;
    size_t head = queue.size();
    const double low = mesh.positions[by_coordinate[i]][axis] + 0.5 * full.edge_length;
    for (size_t j = i; j < by_coordinate.size() && mesh.positions[by_coordinate[j]][axis] <= low; ++j)
      if (layer[by_coordinate[j]] < 0) layer[by_coordinate[j]] = 0, queue.push_back(by_coordinate[j]);
    for (; head < queue.size(); ++head) {
      const int v = queue[head];
      for (int k = start[v]; k < start[v + 1]; ++k)
        for (int u : mesh.hexes[incidence.hexes[k]])
          if (layer[u] < 0) layer[u] = layer[v] + 1, queue.push_back(u);
    }
  }
  int layers = 0;
  for (int v : full.free_nodes) layers = std::max(layers, layer[v] + 1);
  std::vector<long> before(layers + 1, 0);  // free nodes in the layers below
  for (int v : full.free_nodes) ++before[layer[v] + 1];
  for (int l = 0; l < layers; ++l) before[l + 1] += before[l];
  const long total = static_cast<long>(full.free_nodes.size());
  std::vector<int> slab_of_layer(layers, 0);
  int slabs = 0, last = -1;
  for (int l = 0; l < layers; ++l) {
    if (before[l + 1] == before[l]) {  // no free node: goes with the slab below
      slab_of_layer[l] = std::max(0, slabs - 1);
      continue;
    }
    const int want = static_cast<int>(before[l] * parts / std::max(1L, total));
    if (want != last) ++slabs, last = want;  // consecutive numbers, even where a layer skips a cut
    slab_of_layer[l] = slabs - 1;
  }
  std::vector<int> slab(n, -1);
  for (int v : full.free_nodes) slab[v] = slab_of_layer[layer[v]];
  return {slab, std::max(1, slabs)};
}

// The nodes of `marked` that a pass may move (free in `full`, not kept), in groups no hex joins,
// each ascending, the groups in the order of their smallest node.
std::vector<std::vector<int>> unfinished_places(const HexMesh& mesh, const HexIncidence& incidence, const Setup& full,
                                                const std::vector<std::uint8_t>& keep_fixed,
                                                const std::vector<std::uint8_t>& marked) {
  Setup movable;
  movable.is_free.assign(mesh.node_count(), 0);
  for (int v : full.free_nodes)
    if (marked[v] && (keep_fixed.empty() || !keep_fixed[v])) movable.is_free[v] = 1, movable.free_nodes.push_back(v);
  return free_components(mesh, incidence, movable);
}

// Smooths in parts: every slab with the others held where they were, side by side, then the seams
// between two slabs (the nodes within kSeamRings hex rings of both), side by side where they share
// no hex. No pass sees what another of its round does, so the mesh is the same on any number of
// threads. Ceres' memory follows the passes that run at once.
SmoothingReport smooth_in_parts(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                                const ProgressFn& progress, const std::vector<std::uint8_t>& keep_fixed,
                                const Setup& full, int wanted_parts) {
  constexpr int kSeamRings = 2, kSlabPenaltySteps = 3;
  constexpr double kFinishBelowScaledJacobian = 0.02;
  constexpr int kFinishRings = 6;
  const auto t_start = Clock::now();
  const HexIncidence incidence(mesh);
  const std::pair<std::vector<int>, int> slabbing = slabs_of(mesh, incidence, full, wanted_parts);
  const std::vector<int>& slab = slabbing.first;  // not a structured binding: lambdas capture these
  const int parts = slabbing.second;
  SmoothingReport total;
  total.free_nodes = static_cast<int>(full.free_nodes.size());
  total.constrained_nodes = static_cast<int>(full.constrained_nodes.size());
  total.mean_edge_length_world = full.edge_length;
  total.initial_inverted_hexes = measure(mesh, domain, full, options).inverted_hexes;
  // Untangled on the whole first: a tangle across two slabs cannot be undone with one of them held.
  untangle_locally(mesh, domain, full, options, total, progress);
  const int passes = 2 * parts;  // slabs, seams, and a finishing pass where needed
  std::mutex progress_mutex;
  double reported = 0.0;
  auto pass_name = [&](int pass) {
    return pass < parts       ? "part " + std::to_string(pass + 1) + " of " + std::to_string(parts)
           : pass < passes - 1 ? "seam " + std::to_string(pass - parts + 1) + " of " + std::to_string(parts - 1)
                               : std::string("finishing");
  };
  // One problem over the nodes `free_here` frees (and `full` and keep_fixed allow).
  auto solve_pass = [&](HexMesh& work, int pass, const SmoothingOptions& pass_options,
                        const std::vector<std::uint8_t>& free_here, bool confined) {
    ProgressFn part_progress;
    if (progress)
      part_progress = [&, pass](std::string_view stage, double f, std::string_view detail) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        reported = std::max(reported, (pass + f) / passes);
        progress(stage, reported, pass_name(pass) + (detail.empty() ? "" : ": " + std::string(detail)));
      };
    // The whole problem's setup restricted to the pass (make_setup per pass cost ~0.5 s at 100k),
    // built from the pass's nodes' hexes, nothing of the whole copied (its corners: 128 MB at 1M).
    std::vector<int> free_nodes;
    for (int v : full.free_nodes)
      if (free_here[v] && (keep_fixed.empty() || !keep_fixed[v])) free_nodes.push_back(v);
    return smooth_one_problem(work, domain, pass_options, part_progress,
                              sub_setup(work, incidence, full, free_nodes, confined));
  };
  std::string last_reason;
  auto fold = [&](int pass, const SmoothingReport& r) {
    for (SmoothingStepReport step : r.steps) {
      step.pass = pass + 1;
      total.steps.push_back(step);
    }
    total.residual_blocks = std::max(total.residual_blocks, r.residual_blocks);
    total.snapped_nodes += r.snapped_nodes;
    total.local_untangle_free_nodes = std::max(total.local_untangle_free_nodes, r.local_untangle_free_nodes);
    total.local_untangle_rounds += r.local_untangle_rounds;
    total.local_untangle_iterations += r.local_untangle_iterations;
    total.local_untangle_seconds += r.local_untangle_seconds;
    last_reason = r.reason;
  };
  // Independent problems (their free nodes share no hex), one after the other, each free to grow
  // where it stays tangled: each runs for its own iterations, not for the hardest one's.
  auto solve_places = [&](int pass, const std::vector<std::vector<int>>& places) {
    const int count = static_cast<int>(places.size());
    for (int k = 0; k < count; ++k) {
      ProgressFn place_progress;
      if (progress)
        place_progress = [&, k](std::string_view stage, double f, std::string_view detail) {
          reported = std::max(reported, (pass + (k + f) / count) / passes);
          progress(stage, reported,
                   pass_name(pass) + " " + std::to_string(k + 1) + " of " + std::to_string(count) +
                       (detail.empty() ? "" : ": " + std::string(detail)));
        };
      fold(pass, smooth_one_problem(mesh, domain, options, place_progress,
                                    sub_setup(mesh, incidence, full, places[k], false)));
    }
  };
  // Passes (pass number, free-node mask), in rounds. Every pass of a round starts from the mesh as
  // the round found it, on a copy per worker, and writes back the nodes it moved; so a round's
  // passes may run in any order or side by side. jacobi: one round, each pass with the others held
  // where they were (the slabs: none sees another's smoothed nodes, so none is squeezed against
  // them). Otherwise a pass joins the first round with no pass whose free nodes share a hex with its
  // own (greedy colouring, in the given order; the seams), and sees the rounds before it.
  auto run_passes = [&](const std::vector<std::pair<int, std::vector<std::uint8_t>>>& list, const SmoothingOptions& o,
                        bool jacobi) {
    const int count = static_cast<int>(list.size());
    std::vector<std::vector<int>> rounds;
    if (jacobi) {
      rounds.emplace_back(count);
      for (int i = 0; i < count; ++i) rounds[0][i] = i;
    } else {
      std::vector<std::vector<std::uint8_t>> touched(count, std::vector<std::uint8_t>(mesh.hex_count(), 0));
      for (int i = 0; i < count; ++i)
        for (int h = 0; h < mesh.hex_count(); ++h)
          for (int v : mesh.hexes[h])
            if (list[i].second[v] && full.is_free[v]) touched[i][h] = 1;
      auto conflict = [&](int i, int j) {
        for (int h = 0; h < mesh.hex_count(); ++h)
          if (touched[i][h] && touched[j][h]) return true;
        return false;
      };
      for (int i = 0; i < count; ++i) {
        size_t r = 0;
        for (; r < rounds.size(); ++r)
          if (std::none_of(rounds[r].begin(), rounds[r].end(), [&](int j) { return conflict(i, j); })) break;
        if (r == rounds.size()) rounds.emplace_back();
        rounds[r].push_back(i);
      }
    }
    for (const std::vector<int>& round : rounds) {
      // Confined: a pass of several measures its own hexes and frees no more nodes (those may be
      // another pass's).
      const bool confined = jacobi || round.size() > 1;
      const std::vector<Vec3> start = mesh.positions;
      const int workers = worker_count(static_cast<int>(round.size()), options.num_threads);
      std::vector<HexMesh> work(workers, mesh);
      SmoothingOptions pass_options = o;  // the threads a pass may use inside (local untangling)
      pass_options.num_threads = std::max(1, options.num_threads / workers);
      std::vector<SmoothingReport> reports(round.size());
      std::mutex write_back;
      run_tasks(static_cast<int>(round.size()), options.num_threads, [&](int k, int w) {
        HexMesh& copy = work[w];
        copy.positions = start;
        reports[k] = solve_pass(copy, list[round[k]].first, pass_options, list[round[k]].second, confined);
        const std::lock_guard<std::mutex> lock(write_back);
        for (int v = 0; v < mesh.node_count(); ++v)
          if (!(copy.positions[v] == start[v])) mesh.positions[v] = copy.positions[v];
      });
      for (size_t k = 0; k < round.size(); ++k) fold(list[round[k]].first, reports[k]);
    }
  };
  auto mask_of = [&](auto&& in_pass) {
    std::vector<std::uint8_t> m(mesh.node_count(), 0);
    for (int v = 0; v < mesh.node_count(); ++v) m[v] = in_pass(v) ? 1 : 0;
    return m;
  };
  // Seam k | k+1: the free nodes of hexes with nodes in both slabs, and kSeamRings more rings.
  std::vector<std::vector<std::uint8_t>> seams(parts - 1, std::vector<std::uint8_t>(mesh.node_count(), 0));
  for (int k = 0; k + 1 < parts; ++k) {
    std::vector<std::uint8_t>& seam = seams[k];
    for (const Hex& h : mesh.hexes) {
      bool left = false, right = false;
      for (int v : h) left = left || slab[v] == k, right = right || slab[v] == k + 1;
      if (left && right)
        for (int v : h) seam[v] = 1;
    }
    grow_by_hex_rings(mesh, seam, kSeamRings);
    for (int v = 0; v < mesh.node_count(); ++v) seam[v] = seam[v] && slab[v] >= 0;
  }
  // A slab pass gets kSlabPenaltySteps: next to a held slab a boundary node may have no valid way to
  // its target (crank at 80 cells: one slab ran all 8 steps, xi up to 3e19), and its seam pass,
  // with both sides free, finishes it. Not 2: at 196 cells a slab ended its second step at 1.03e-3 L
  // (tolerance 1e-3) away from any seam, and the whole run was reported unconverged.
  SmoothingOptions slab_options = options;
  slab_options.penalty_steps = std::min(options.penalty_steps, kSlabPenaltySteps);
  {
    std::vector<std::pair<int, std::vector<std::uint8_t>>> list;
    for (int k = 0; k < parts; ++k) list.emplace_back(k, mask_of([&](int v) { return slab[v] == k; }));
    run_passes(list, slab_options, true);
  }
  {
    std::vector<std::pair<int, std::vector<std::uint8_t>>> list;
    for (int k = 0; k + 1 < parts; ++k) list.emplace_back(parts + k, std::move(seams[k]));
    run_passes(list, options, false);
  }

  Measures m = measure(mesh, domain, full, options);
  // Finishing pass: a slab whose capped penalty steps ended over the tolerance away from a seam, or
  // that squeezed a hex nearly flat against a held neighbour, is finished with the whole schedule
  // and both sides free (sort_flywheel at cell 0.516: slab 2 ended at 0.004 L with a hex at SJ
  // 1.5e-5; one problem gets 0.041). Kept only if it inverts nothing and is not worse in both the
  // violation and the worst hex.
  {
    std::vector<std::uint8_t> unfinished(mesh.node_count(), 0);
    const double limit = options.tolerance_relative * full.edge_length;
    for (int v : full.constrained_nodes)
      if ((mesh.positions[v] - constraint_target(domain, mesh.positions[v], mesh.constraints[v])).norm() > limit)
        unfinished[v] = 1;
    for (int h = 0; h < mesh.hex_count(); ++h) {
      bool free_hex = false;
      for (int v : mesh.hexes[h]) free_hex = free_hex || full.is_free[v];
      if (free_hex && hex_scaled_jacobian(hex_corners(mesh, h)) < kFinishBelowScaledJacobian)
        for (int v : mesh.hexes[h]) unfinished[v] = 1;
    }
    if (std::find(unfinished.begin(), unfinished.end(), 1) != unfinished.end()) {
      grow_by_hex_rings(mesh, unfinished, kFinishRings);
      const std::vector<Vec3> before = mesh.positions;
      // Unfinished places that no hex joins are independent problems: one problem over all of them
      // would run every one for as many iterations as the hardest needs (tri_plate_holes: 7
      // penalty steps, 3,762 iterations over one problem of all of them, 650 s).
      const std::vector<std::vector<int>> places = unfinished_places(mesh, incidence, full, keep_fixed, unfinished);
      if (places.size() <= 1)
        fold(passes - 1, solve_pass(mesh, passes - 1, options, unfinished, false));
      else
        solve_places(passes - 1, places);
      const Measures after = measure(mesh, domain, full, options);
      const bool worse = after.inverted_hexes > m.inverted_hexes ||
                         (after.max_violation_relative > m.max_violation_relative &&
                          after.min_scaled_jacobian < m.min_scaled_jacobian);
      if (worse) {
        mesh.positions = before;
        last_reason += " (finishing pass undone: it made the mesh worse)";
      } else {
        m = after;
      }
    }
  }
  total.converged = m.inverted_hexes == 0 && m.max_violation_relative <= options.tolerance_relative;
  // A slab pass that ended within tolerance but not converged left its nodes unsnapped.
  if (total.converged && options.snap_to_targets) {
    total.snapped_nodes += snap_to_targets(mesh, domain, full);
    m = measure(mesh, domain, full, options);
  }
  record(m, total);
  total.reason = "smoothed in " + std::to_string(parts) + " parts and their seams (max_corners_per_problem " +
                 std::to_string(options.max_corners_per_problem) + "); " +
                 (total.converged ? format("constraints within %.3g L and no inverted hex", options.tolerance_relative)
                                  : format("max violation %.3g L, %.0f inverted hexes", m.max_violation_relative,
                                           m.inverted_hexes)) +
                 "; last pass: " + last_reason;
  total.time_seconds = seconds_since(t_start);
  return total;
}

}  // namespace

namespace {

// The worst-hex phase on a valid result, at the last penalty step's xi (the constraints the Oddy
// phase ended with; see the penalty in worst_hex.cpp).
void worst_hex_after(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                     const std::vector<std::uint8_t>& keep_fixed, SmoothingReport& r) {
  if (options.worst_hex_rounds <= 0 || r.inverted_hexes > 0 || r.steps.empty()) return;
  double xi = options.penalty_xi0;
  for (const SmoothingStepReport& s : r.steps) xi = std::max(xi, s.xi);
  const auto t0 = Clock::now();
  worst_hex_phase(mesh, domain, options, keep_fixed, xi, r);
  r.time_seconds += seconds_since(t0);
}

// The body of smooth_mesh, in whatever frame mesh and domain share.
SmoothingReport smooth_mesh_in_frame(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                                     const ProgressFn& progress, const std::vector<std::uint8_t>& keep_fixed) {
  if (!keep_fixed.empty() && keep_fixed.size() != mesh.positions.size())
    throw InvariantError("smoothing: keep_fixed has " + std::to_string(keep_fixed.size()) + " entries for " +
                         std::to_string(mesh.positions.size()) + " nodes");
  if (options.method == SmoothingMethod::Global && options.max_corners_per_problem > 0 && !mesh.hexes.empty()) {
    SmoothingOptions in_parts = options;  // counted, and split, without the ring around tangles
    in_parts.tangle_free_rings = 0;
    Setup full = make_setup(mesh, domain, in_parts, keep_fixed);
    const long corners = static_cast<long>(full.corners.size());
    // An even number of slabs where there are several: they run side by side in pairs (100k crank
    // on 2 cores: 3 slabs 31-35 s, 4 slabs 23-26 s); the count must not follow the thread count, or
    // the mesh would.
    long parts = (corners + options.max_corners_per_problem - 1) / options.max_corners_per_problem;
    if (parts > 1) parts += parts % 2;
    if (parts <= 1) add_tangle_rings(mesh, full, options.tangle_free_rings, keep_fixed);
    SmoothingReport r = parts > 1 ? smooth_in_parts(mesh, domain, options, progress, keep_fixed, full, static_cast<int>(parts))
                                  : smooth_one_problem(mesh, domain, options, progress, std::move(full));
    worst_hex_after(mesh, domain, options, keep_fixed, r);
    return r;
  }
  SmoothingReport r = smooth_one_problem(mesh, domain, options, progress, make_setup(mesh, domain, options, keep_fixed));
  worst_hex_after(mesh, domain, options, keep_fixed, r);
  return r;
}

}  // namespace

SmoothingReport smooth_mesh(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                            const ProgressFn& progress, const std::vector<std::uint8_t>& keep_fixed) {
  validate(options);
  // Smoothed in the unit frame of the domain (solvers/normalized_domain.hpp): the same part in any
  // units and at any place is the same problem for Ceres.
  const Frame frame = frame_of(domain);
  const FramedDomain framed(domain, frame);
  for (Vec3& x : mesh.positions) x = frame.to_frame(x);
  SmoothingReport report;
  try {
    report = smooth_mesh_in_frame(mesh, framed, options, progress, keep_fixed);
  } catch (...) {
    for (Vec3& x : mesh.positions) x = frame.to_world(x);
    throw;
  }
  for (Vec3& x : mesh.positions) x = frame.to_world(x);
  report.mean_edge_length_world *= frame.size;
  return report;
}

}  // namespace hf
