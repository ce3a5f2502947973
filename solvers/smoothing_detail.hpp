#pragma once
// Internals shared by the smoothing methods (solvers/*.cpp and their tests only). Ceres-free.
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "solvers/smoothing.hpp"

namespace hf::smoothing_detail {

// Node ids of one corner frame: the corner, then its three neighbours (kCornerNeighbours order).
using CornerNodes = std::array<int, 4>;

// What every method needs to know about the problem, computed once.
struct Setup {
  std::vector<std::uint8_t> is_free;   // per node: optimised (1) or kept (0)
  std::vector<int> free_nodes;         // ascending ids
  std::vector<CornerNodes> corners;    // corners with at least one free node (hex order, corner order)
  std::vector<int> hexes;              // ids of the hexes with at least one free node, ascending
  std::vector<int> constrained_nodes;  // ascending ids of nodes with a non-interior constraint
  std::vector<int> edge_offsets, edge_neighbours;  // CSR: unique hex-edge neighbours of each node
  double edge_length = 1.0;  // L: mean length of the non-degenerate hex edges at the start
  // Size level of each corner's hex (parallel to corners) and of each hex (parallel to hexes):
  // round(log3(its mean edge / L)) when the corners were collected, 0 throughout a uniform mesh.
  // The untangling's regularisation delta of a corner is scaled by 27^level: one delta for all,
  // sized by L, is as large as the whole determinant of a cell three levels finer (which then
  // cannot be told inverted from not: tri_plate_holes' finest cells stayed tangled for minutes).
  std::vector<std::int8_t> corner_level, hex_level;
  // Hex rings around the inverted hexes make_setup freed (SmoothingOptions::tangle_free_rings; 0 in
  // a problem smoothed in parts); free_around_inverted frees one ring more.
  int tangle_rings = 0;
  int residuals_per_corner = 5;
  // A pass solved beside others (smoothing in parts): measure() and the search for tangles look
  // only at `hexes`, and no layer is freed around a tangle, so the pass reads and writes nothing
  // another pass writes (the mesh then cannot depend on which finishes first).
  bool confined = false;
};

// Throws InputError on an unknown constraint id.
// keep_fixed: empty, or one flag per node; flagged nodes are neither free nor constrained.
Setup make_setup(const HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                 const std::vector<std::uint8_t>& keep_fixed = {});

// Rebuilds free_nodes and corners from is_free.
void collect_free(const HexMesh& mesh, Setup& setup);

// The hexes of each node (CSR).
struct HexIncidence {
  std::vector<int> start;  // node v's hexes are hexes[start[v] .. start[v + 1])
  std::vector<int> hexes;
  explicit HexIncidence(const HexMesh& mesh);
};
// The setup that frees `free_nodes` (ascending, free in `full`), with full's length scale and
// objective; the same as restricting full.is_free and collect_free(), in time proportional to the
// nodes' hexes (no edge lists: the global method does not use them).
Setup sub_setup(const HexMesh& mesh, const HexIncidence& incidence, const Setup& full,
                const std::vector<int>& free_nodes, bool confined);
// setup's free nodes in groups that no hex joins (two free nodes of one hex are in one group),
// each ascending, the groups in the order of their smallest node: independent problems.
std::vector<std::vector<int>> free_components(const HexMesh& mesh, const HexIncidence& incidence, const Setup& setup);
// Runs task(i, worker) for i in [0, count) on up to `threads` workers (worker in [0,
// worker_count(count, threads))), each taking the next task when it is done; the first exception
// (by task index) is rethrown after all have finished.
int worker_count(int count, int threads);
void run_tasks(int count, int threads, const std::function<void(int task, int worker)>& task);
// Marks every node of a hex that has a marked node, `rings` times.
void grow_by_hex_rings(const HexMesh& mesh, std::vector<std::uint8_t>& marked, int rings);
// Frees the nodes within `rings` hex rings of the hexes inverted now (hex_inverted(); 0: their own
// nodes), except keep_fixed ones (empty: none), and sets Setup::tangle_rings = rings (make_setup
// with options.tangle_free_rings; smoothing a whole mesh as one problem after counting its corners
// without them); returns how many nodes were added.
int add_tangle_rings(const HexMesh& mesh, Setup& setup, int rings, const std::vector<std::uint8_t>& keep_fixed);
// Frees the nodes within Setup::tangle_rings + 1 hex rings of the hexes inverted now (hex_inverted());
// returns how many nodes were added (0 for a confined setup).
int free_around_inverted(const HexMesh& mesh, Setup& setup);

// Corner determinant det(A) in world units cubed.
double corner_det(const HexMesh& mesh, const CornerNodes& c);
// Determinant of the hex's centre frame (Verdict's principal axes X_k / 4: the mean of the four
// edges along each local axis), world units cubed: Verdict's Jacobian at the centre. A hex can
// have every corner positive and a negative centre (it then has scaled Jacobian < 0).
double centre_det(const HexMesh& mesh, const Hex& h);
// Some corner or the centre determinant <= 0 (Verdict Jacobian <= 0).
bool hex_inverted(const HexMesh& mesh, const Hex& h);
// Smallest corner determinant over setup.corners and centre determinant over setup.hexes, in
// units of L^3 (+inf if there are none).
double min_corner_det_relative(const HexMesh& mesh, const Setup& setup);
// The same, each determinant in units of its own size, (3^level L)^3 (Setup::corner_level).
double min_corner_det_scaled(const HexMesh& mesh, const Setup& setup);
// 27^level: a cell `level` 3-refinements coarser (negative: finer) than L has this much volume.
double level_volume_factor(int level);
// Smallest Verdict scaled Jacobian over setup.hexes (+inf if none).
double min_scaled_jacobian_in(const HexMesh& mesh, const Setup& setup);

// measure() over setup.hexes if setup.confined, else over every hex of the mesh.
struct Measures {
  double objective = 0.0;  // pure metric summed over setup.corners (inf if one is undefined)
  double max_violation_relative = 0.0;
  int max_violation_node = -1;  // the constrained node where it is (-1: none constrained)
  double mean_violation_relative = 0.0;
  double min_scaled_jacobian = 0.0;   // src/quality.hpp; a degenerate hex (Verdict sentinel) counts as 0
  double mean_scaled_jacobian = 0.0;
  int inverted_hexes = 0;  // hex_inverted(): a corner or the centre determinant <= 0
};
Measures measure(const HexMesh& mesh, const Domain& domain, const Setup& setup, const SmoothingOptions& options);

// The penalty block of a constrained node: r = w (x - Y(x)) and, if jacobian != nullptr, its
// Jacobian w (I - dY/dx) (row-major 3x3), dY/dx by central differences of the projection with step
// fd_step (Y is treated as the closest point, so only its derivative is approximated).
void penalty_residual(const Domain& domain, const NodeConstraint& c, const double* x, double w, double fd_step,
                      double* residual, double* jacobian);

// When the pure phase of the global method may stop, and which iterate it keeps. The tail begins
// at the first successful iteration that lowers psi by less than `tolerance` of it. There psi
// hardly moves but the smallest scaled Jacobian still swings from iterate to iterate (torus:
// 0.25 ... 0.40 over the last 30 iterations), so the iterate with the best smallest scaled
// Jacobian is kept, and the minimisation ends kPatience iterations after the last gain of kGain
// (crank at 92 cells: patience 10 -> 5 took 21.8 s to 17.5 s with the same min SJ 0.1717; the
// scenarios kept their min SJ within 0.006).
class TailRule {
 public:
  static constexpr double kGain = 1e-3;
  static constexpr int kPatience = 5;
  explicit TailRule(double tolerance) : tolerance_(tolerance) {}
  // After each successful iteration; true once in the tail (never with tolerance 0).
  bool in_tail(double cost, double cost_change) {
    if (tolerance_ > 0.0 && cost_change < tolerance_ * cost) started_ = true;
    return started_;
  }
  // In the tail: the iterate's smallest scaled Jacobian; true if it is the new best (keep it).
  bool record(int iteration, double worst) {
    if (best_at_ >= 0 && !(worst > best_ + kGain)) return false;
    best_ = worst;
    best_at_ = iteration;
    return true;
  }
  bool stop(int iteration) const { return best_at_ >= 0 && iteration - best_at_ >= kPatience; }
  bool has_best() const { return best_at_ >= 0; }
  double best() const { return best_; }

 private:
  double tolerance_;
  bool started_ = false;
  double best_ = 0.0;
  int best_at_ = -1;
};

// One minimisation of psi at fixed xi and delta (delta > 0: regularised untangling objective).
struct SolveOutcome {
  int iterations = 0;
  std::string termination;
  std::string summary;  // Ceres' full report, if options.keep_solver_summaries (global method)
};

class StepSolver {
 public:
  virtual ~StepSolver() = default;
  virtual SolveOutcome solve(double xi, double delta) = 0;
  virtual int residual_blocks() const = 0;
};

std::unique_ptr<StepSolver> make_global_solver(HexMesh& mesh, const Domain& domain, const Setup& setup,
                                               const SmoothingOptions& options,
                                               std::function<void(int iteration)> on_iteration = {});
std::unique_ptr<StepSolver> make_local_solver(HexMesh& mesh, const Domain& domain, const Setup& setup,
                                              const SmoothingOptions& options);
std::unique_ptr<StepSolver> make_laplacian_solver(HexMesh& mesh, const Domain& domain, const Setup& setup,
                                                  const SmoothingOptions& options);

// After convergence: puts each constrained node exactly on its target unless that inverts one of
// its hexes or lowers their smallest scaled Jacobian below kSnapKeptQuality of what it was;
// returns how many moved. Sequential in node order, so each decision sees the earlier ones.
// Why the quality rule: a corner whose four nodes all belong to one plane patch is flat once they
// are exactly on it. The penalty keeps such a corner a tolerance off the plane (scaled Jacobian
// ~0.01-0.05); snapping made it 1e-15 (crank shaft at 84 cells with other penalty schedules).
inline constexpr double kSnapKeptQuality = 0.9;
int snap_to_targets(HexMesh& mesh, const Domain& domain, const Setup& setup, const HexIncidence* incidence = nullptr);

// The worst-hex phase (SmoothingOptions::worst_hex_*; solvers/worst_hex.cpp) on a smoothed mesh, with
// penalty constant xi; updates report's end measures and worst_hex_* fields. Global method only.
void worst_hex_phase(HexMesh& mesh, const Domain& domain, const SmoothingOptions& options,
                     const std::vector<std::uint8_t>& keep_fixed, double xi, SmoothingReport& report);

// Runs body(i) for i in [begin, end) on up to `threads` threads in fixed contiguous chunks.
void parallel_for(int begin, int end, int threads, const std::function<void(int)>& body);

}  // namespace hf::smoothing_detail
