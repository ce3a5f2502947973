// The baseline: Jacobi Laplacian smoothing with projection. A free interior node moves toward the
// mean of its edge neighbours; a surface node toward the mean of its constrained neighbours, a curve
// node toward the mean of its neighbours on the same curve or at a junction, and each is then
// projected onto its target (a junction node sits on its junction). No quality control: the
// reference the optimisation-based methods are compared with.
#include <algorithm>
#include <cmath>

#include "solvers/smoothing_detail.hpp"
#include "src/constraint_target.hpp"

namespace hf::smoothing_detail {
namespace {

class LaplacianSolver final : public StepSolver {
 public:
  LaplacianSolver(HexMesh& mesh, const Domain& domain, const Setup& setup, const SmoothingOptions& options)
      : mesh_(mesh), domain_(domain), setup_(setup), options_(options) {}

  int residual_blocks() const override { return 0; }

  SolveOutcome solve(double /*xi*/, double /*delta*/) override {
    const auto& free = setup_.free_nodes;
    std::vector<Vec3> next(free.size());
    std::vector<double> moved(free.size());
    const double stop_move = 0.01 * options_.tolerance_relative * setup_.edge_length;
    SolveOutcome out;
    out.termination = "NO_CONVERGENCE";
    for (int it = 0; it < options_.max_iterations_per_step; ++it) {
      parallel_for(0, static_cast<int>(free.size()), options_.num_threads, [&](int i) {
        next[i] = relaxed(free[i]);
        moved[i] = (next[i] - mesh_.positions[free[i]]).norm();
      });
      double max_move = 0.0;
      for (size_t i = 0; i < free.size(); ++i) {
        mesh_.positions[free[i]] = next[i];
        max_move = std::max(max_move, moved[i]);
      }
      ++out.iterations;
      if (max_move < stop_move) {
        out.termination = "CONVERGENCE";
        break;
      }
    }
    return out;
  }

 private:
  NodeConstraint constraint(int v) const { return mesh_.constraints.empty() ? NodeConstraint{} : mesh_.constraints[v]; }

  // Does neighbour w pull node v (with constraint c) along its own curve or surface?
  bool pulls(const NodeConstraint& c, int w) const {
    const NodeConstraint cw = constraint(w);
    switch (c.role) {
      case NodeRole::Interior: return true;
      case NodeRole::Surface: return cw.role != NodeRole::Interior;
      case NodeRole::Curve: return cw.role == NodeRole::Junction || (cw.role == NodeRole::Curve && cw.id == c.id);
      case NodeRole::Junction: return false;
    }
    return false;
  }

  Vec3 relaxed(int v) const {
    const NodeConstraint c = constraint(v);
    const Vec3& x = mesh_.positions[v];
    Vec3 sum = Vec3::Zero();
    int count = 0;
    for (int k = setup_.edge_offsets[v]; k < setup_.edge_offsets[v + 1]; ++k) {
      const int w = setup_.edge_neighbours[k];
      if (pulls(c, w)) sum += mesh_.positions[w], ++count;
    }
    Vec3 y = count ? Vec3(x + options_.laplacian_relaxation * (sum / count - x)) : x;
    return c.role == NodeRole::Interior ? y : constraint_target(domain_, y, c);
  }

  HexMesh& mesh_;
  const Domain& domain_;
  const Setup& setup_;
  const SmoothingOptions& options_;
};

}  // namespace

std::unique_ptr<StepSolver> make_laplacian_solver(HexMesh& mesh, const Domain& domain, const Setup& setup,
                                                  const SmoothingOptions& options) {
  return std::make_unique<LaplacianSolver>(mesh, domain, setup, options);
}

}  // namespace hf::smoothing_detail
