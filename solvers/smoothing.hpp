#pragma once
// Stage 5, mesh smoothing (the paper's eq. (1)): minimise
//   psi(X) = phi(X) + xi * sum_k |X_k - Y_k(X_k)|^2 / L^2
// over the node positions X, where phi sums a corner distortion metric (Oddy by default) over every
// hex corner, Y_k is the closest point of boundary node k on its own patch / curve / junction
// (constraint_target()), and L the mean edge length. The penalty constant xi grows step by step
// (sequential unconstrained minimisation); the targets follow the nodes inside every evaluation.
//
// Untangling: a mesh with flat or inverted corners or hex centres (Oddy is infinite at a corner)
// is first minimised with the regularised mean ratio of Escobar et al. (finite through inversion;
// solvers/oddy_residual.hpp), round by round with a shrinking regularisation, until every corner
// and centre Jacobian (Verdict's nine points) is positive; a tangle
// that kept nodes pin in place gets one more layer of free nodes around it. Then the pure metric
// takes over and any step that would invert a corner is rejected, so the mesh stays valid. xi only
// grows once the mesh is valid (a stiff penalty would pin a tangled boundary). Stops when every
// constrained node is within tolerance_relative * L of its target and no hex is inverted, or reports
// why not.
//
// Methods: the global Ceres problem (trust region or line search), a local one (each node in turn
// with Ceres' TinySolver, nodes of one colour of the node graph in parallel), and a
// Laplacian-plus-projection baseline. Every method is deterministic, whatever num_threads. All of
// them query the Domain from several threads when num_threads > 1 (its const queries must be
// thread-safe): the global method solves independent problems side by side (slabs, seams, the
// worst-hex and local-untangling groups). Ceres stays inside solvers/*.cpp.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/domain.hpp"
#include "src/common/progress.hpp"
#include "src/hex_mesh.hpp"

namespace hf {

enum class SmoothingMethod {
  Global,     // one Ceres problem over every free node
  Local,      // each free node in turn (graph colouring, parallel), Ceres TinySolver
  Laplacian,  // average of neighbours, constrained nodes projected onto their targets
};
enum class SmoothingMinimizer {
  LevenbergMarquardt,  // Ceres trust region, Levenberg-Marquardt
  Dogleg,              // Ceres trust region, traditional dogleg (needs sparse_normal_cholesky)
  LineSearchLbfgs,     // Ceres line search, L-BFGS directions, Wolfe line search
};
enum class SmoothingLinearSolver {
  SparseNormalCholesky,  // Ceres SPARSE_NORMAL_CHOLESKY (Eigen's sparse LDLT in this build)
  Cgnr,                  // Ceres CGNR, Jacobi preconditioner (matrix-free normal equations)
};
enum class SmoothingObjective {
  Oddy,             // Verdict corner Oddy (default)
  ConditionNumber,  // Verdict corner condition number, residual kappa - 1
};

// Text <-> enum, in one place. Unknown text: OptionError naming the option and the valid names.
SmoothingMethod parse_smoothing_method(std::string_view text);
SmoothingMinimizer parse_smoothing_minimizer(std::string_view text);
SmoothingLinearSolver parse_smoothing_linear_solver(std::string_view text);
SmoothingObjective parse_smoothing_objective(std::string_view text);
std::string_view to_string(SmoothingMethod v);
std::string_view to_string(SmoothingMinimizer v);
std::string_view to_string(SmoothingLinearSolver v);
std::string_view to_string(SmoothingObjective v);

struct SmoothingOptions {
  SmoothingMethod method = SmoothingMethod::Global;  // which smoother
  SmoothingObjective objective = SmoothingObjective::Oddy;  // phi, summed over hex corners
  SmoothingMinimizer minimizer = SmoothingMinimizer::LevenbergMarquardt;  // global method only
  SmoothingLinearSolver linear_solver = SmoothingLinearSolver::Cgnr;  // trust-region minimizers only
  // Worker threads (results do not depend on it); >= 1. The global method runs independent Ceres
  // problems side by side, each single-threaded: Ceres 2.1 sums parallel evaluations in scheduling
  // order, which would make the mesh depend on the thread count.
  int num_threads = 1;
  // Nodes at most this many hex edges away from a boundary or constrained node are optimised; the
  // rest keep their positions (deep primitive cells are already cubes). Negative: every node.
  // Nodes of inverted hexes are always optimised.
  int free_layers = 1;
  // Hex rings around every inverted hex whose nodes are free from the start too (held nodes right
  // behind a tangle pinned it: crank 0.269 -> 0.354), where the problem is solved as one; a problem
  // smoothed in parts (see max_corners_per_problem) gets none: there they cost time for nothing
  // (avax_Bunny 157 s -> over 400 s, cgal_part 239 s -> over 330 s). In [0, 8].
  int tangle_free_rings = 1;
  // xi of the first penalty step of the metric phase (dimensionless: distances are / L), and its
  // growth after each step. The penalty pulls a node to its closest target point, so a stiff one
  // still lets nodes slide along their patch or curve: it need not start soft once the mesh is
  // untangled. Measured on the crank shaft at 84 cells (76k hexes): starting at 3e5 instead of 30
  // takes 2 metric steps instead of 4, 21 s instead of 39, min scaled Jacobian 0.175 instead of 0.169.
  double penalty_xi0 = 3e5;
  double penalty_growth = 100.0;  // xi is multiplied by this after each step that ends untangled; > 1
  // xi while untangling (the regularised phase): soft, so that boundary nodes may leave their
  // surface to undo a tangle. At 3e5 the crank-shaft envelope stays tangled for 400 iterations.
  double untangle_penalty_xi = 30.0;
  int penalty_steps = 8;        // at most this many penalty steps; >= 1
  // Converged when every constrained node is within tolerance_relative * L of its target.
  double tolerance_relative = 1e-3;
  int max_iterations_per_step = 100;  // Ceres iterations per minimisation (local: sweeps per step)
  double function_tolerance = 1e-5;   // Ceres: stop when |d psi| / psi falls below this
  // Global method, metric phase: once an iteration lowers psi by less than this fraction, keep the
  // iterate with the best smallest scaled Jacobian and stop 10 iterations after its last gain
  // (smoothing_detail::TailRule); 0: off. Measured on the crank shaft at 92 cells (98.5k hexes): at
  // function_tolerance alone the first metric step ran into its 100-iteration limit, a tail that
  // lowered psi by 0.2 % and not the worst hex. A plain tolerance of 1e-4 instead cost quality on
  // small cases whose worst hex swings from iterate to iterate (torus 0.395 -> 0.333).
  double tail_function_tolerance = 1e-4;
  int max_linear_iterations = 500;    // CGNR: conjugate-gradient iterations per trust-region step
  double max_seconds_per_step = 600.0;  // Ceres wall-time limit of one minimisation
  // Untangling: delta = L^3 sqrt(eps (eps - s)), s the smallest corner determinant (in L^3), as in
  // Escobar's rule. eps = untangle_epsilon_relative in the first regularised minimisation, then
  // untangle_epsilon_retry_relative, then ten times smaller in each further one. Measured: the
  // crank-shaft envelope (24-40 cells) untangles in one round at 0.01 but needs four at 0.3; a flat
  // jittered pillow (bench_smoothing) keeps one hex inverted for 16 rounds from 0.01 or 0.03 and
  // untangles in one round from 0.3. Small first, large on failure serves both.
  double untangle_epsilon_relative = 0.01;
  double untangle_epsilon_retry_relative = 0.3;
  int untangle_max_rounds = 4;  // regularised minimisations per penalty step before giving up
  int untangle_iterations_per_round = 50;  // Ceres iterations of one regularised minimisation; >= 1
  // When two regularised minimisations in a row leave hexes inverted, free one more layer of hexes
  // around them (at most this many times per run) and untangle again: a tangle pinned by kept
  // nodes cannot be undone from inside.
  int untangle_grow_layers = 3;
  // Global method: before the first penalty step, untangle on a small problem of the free nodes
  // within this many hex layers of an inverted hex (the rest kept); whatever stays tangled is
  // then untangled on the whole problem as before. 0: off.
  int untangle_local_layers = 3;
  // Global method: a problem with more hex corners than this is smoothed in parts (an even number of
  // slabs of breadth-first hex layers, side by side, each with the others held where they were, then
  // each seam between two slabs); the untangling runs on the whole first. Ceres needs about 0.7 KB
  // per corner block, per problem running. Measured in session 5, one slab at a time, on the
  // crank shaft at 92 cells (98,541 hexes, 265k corners), idle: one problem 17.5 s, 318 MB peak,
  // min SJ 0.172; parts of 100k corners (3 slabs) 16.4-18.0 s, 178-183 MB, 0.171; of 50k 19.9 s,
  // 146 MB, 0.170. 0: always one problem.
  long max_corners_per_problem = 100000;
  // After convergence, put every constrained node exactly on its target unless that inverts a hex.
  bool snap_to_targets = true;
  // Worst-hex phase (solvers/worst_hex.cpp), after the Oddy phase: up to this many rounds of a
  // Ceres problem over the hexes below worst_hex_threshold and worst_hex_rings rings around them,
  // minimising worst_hex_weight * sum over their frames of (tau / SJ)^worst_hex_power (a smooth
  // maximum of 1/SJ, tau the smallest SJ at the start of the round) under the Oddy phase's last
  // penalty; a round is kept only if the smallest SJ rises and the constraints hold. 0: off.
  int worst_hex_rounds = 4;
  double worst_hex_threshold = 0.4;  // hexes below this scaled Jacobian are targeted; in (0, 1]
  // ... and, where the round's worst is already above the threshold, the 256 worst hexes within this
  // margin of it (remesh_upset_billet: four interior hexes at 0.41, untargeted at 0.4). >= 0.
  double worst_hex_margin = 0.1;
  int worst_hex_rings = 1;           // hex rings of free nodes around them; >= 0
  int worst_hex_power = 8;           // p, even, >= 2
  double worst_hex_weight = 1.0;     // mu, > 0: against the penalty blocks
  int worst_hex_iterations = 50;     // Ceres iterations per round; >= 1
  bool keep_solver_summaries = false;  // copy Ceres' FullReport() of every minimisation into the report
  int local_newton_iterations = 10;   // local method: TinySolver iterations per node visit
  double laplacian_relaxation = 0.5;  // Laplacian: fraction of the move to the neighbour average
};

// Throws OptionError for a value out of range or an unsupported combination.
void validate(const SmoothingOptions& options);

// Ceres logs warnings through glog on stderr whatever its logging_type (e.g. a failed linear solve
// before a retried step). quiet = true drops every such line below FATAL; the CLI's --quiet sets it.
void set_solver_log_quiet(bool quiet);

// Presets for solver-comparison studies. smoothing_preset("default") == SmoothingOptions{}.
// Unknown name: OptionError listing smoothing_preset_names().
SmoothingOptions smoothing_preset(std::string_view name);
std::vector<std::string> smoothing_preset_names();

// One penalty step. Distances relative to L (SmoothingReport::mean_edge_length_world).
struct SmoothingStepReport {
  int step = 0;
  int pass = 0;  // smoothed in parts (max_corners_per_problem): 1..parts the slabs, then the seams; 0: one problem
  double xi = 0.0;  // penalty constant of this step (0 for the Laplacian method, which projects)
  double untangle_xi = 0.0;  // penalty constant of its untangling rounds (0: none)
  // What was minimised: "oddy" / "condition" (pure metric), "untangle+oddy" / "untangle+condition"
  // (regularised first, then pure), "untangle" (still tangled after untangle_max_rounds), "laplacian".
  std::string objective_kind;
  // phi at the end of the step: the pure metric summed over the corners that have a free node
  // (inf while a corner is inverted).
  double objective = 0.0;
  double max_violation_relative = 0.0;   // max |X_k - Y_k| / L over constrained nodes
  int max_violation_node = -1;           // where (a node id of the smoothed mesh; -1: none constrained)
  double mean_violation_relative = 0.0;  // mean of the same
  double min_scaled_jacobian = 0.0;   // Verdict hex scaled Jacobian (8 corners + centre), min over hexes
  double mean_scaled_jacobian = 0.0;  // mean over hexes
  int inverted_hexes = 0;             // hexes with a corner or the centre determinant <= 0 (Verdict Jacobian <= 0)
  int iterations = 0;                 // minimiser iterations (local: sweeps; Laplacian: iterations)
  int untangle_rounds = 0;            // regularised minimisations in this step
  int grown_layers = 0;               // hex layers freed around a remaining tangle (untangle_grow_layers)
  double time_seconds = 0.0;
  std::string termination;  // Ceres termination type(s) as text, e.g. "CONVERGENCE"
  std::vector<std::string> solver_summaries;  // Ceres' full reports (keep_solver_summaries, global method)
};

struct SmoothingReport {
  std::vector<SmoothingStepReport> steps;
  bool converged = false;
  std::string reason;  // why it stopped, in words
  int free_nodes = 0;         // nodes optimised
  int constrained_nodes = 0;  // nodes with a junction / curve / surface constraint
  int residual_blocks = 0;    // corner blocks + one penalty block per constrained node (the untangling problem adds one per hex)
  double mean_edge_length_world = 0.0;  // L
  int snapped_nodes = 0;  // nodes put exactly on their targets at the end
  // The mesh at the end (after snapping).
  double max_violation_relative = 0.0;
  int max_violation_node = -1;  // the constrained node farthest from its target (-1: none constrained)
  double mean_violation_relative = 0.0;
  double min_scaled_jacobian = 0.0;
  double mean_scaled_jacobian = 0.0;
  int inverted_hexes = 0;
  int initial_inverted_hexes = 0;
  // The local untangling before the first step (untangle_local_layers; 0 when off or not needed);
  // its rounds, iterations and time are also counted in steps[0].
  int local_untangle_free_nodes = 0;  // of its largest problem (rebuilt smaller as the tangle shrinks)
  int local_untangle_rounds = 0;
  int local_untangle_iterations = 0;
  double local_untangle_seconds = 0.0;
  // The worst-hex phase (worst_hex_rounds): rounds kept, largest free-node count, its time.
  int worst_hex_rounds = 0;
  int worst_hex_free_nodes = 0;
  double worst_hex_seconds = 0.0;
  double time_seconds = 0.0;
};

// Smooths mesh in place: positions change, topology and constraints do not. mesh.constraints may be
// empty (all interior). Throws OptionError (bad options), InputError (a constraint id the domain
// does not have, a node id out of range).
SmoothingReport smooth_mesh(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                            const ProgressFn& progress = {});

// The same, with the nodes where keep_fixed[v] != 0 held in place (neither optimised nor counted as
// constrained): a local re-smoothing around a few bad hexes costs what the region costs, not the
// whole mesh. keep_fixed has one entry per node. Nodes of hexes that stay tangled may still be
// freed (untangle_grow_layers).
SmoothingReport smooth_mesh(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                            const ProgressFn& progress, const std::vector<std::uint8_t>& keep_fixed);

}  // namespace hf
