// Option names, validation and the presets of the smoothing stage: the one place where text
// becomes an enum.
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "solvers/smoothing.hpp"
#include "src/common/errors.hpp"

namespace hf {
namespace {

template <typename E, size_t N>
E parse_enum(std::string_view option, std::string_view text, const std::array<std::pair<std::string_view, E>, N>& table) {
  for (const auto& [name, value] : table)
    if (name == text) return value;
  std::string valid;
  for (const auto& [name, value] : table) valid += (valid.empty() ? "" : ", ") + std::string(name);
  throw OptionError(std::string(option), "unknown value '" + std::string(text) + "'; valid: " + valid);
}

template <typename E, size_t N>
std::string_view enum_name(E v, const std::array<std::pair<std::string_view, E>, N>& table) {
  for (const auto& [name, value] : table)
    if (value == v) return name;
  return "?";
}

constexpr std::array<std::pair<std::string_view, SmoothingMethod>, 3> kMethods{{
    {"global", SmoothingMethod::Global}, {"local", SmoothingMethod::Local}, {"laplacian", SmoothingMethod::Laplacian}}};
constexpr std::array<std::pair<std::string_view, SmoothingMinimizer>, 3> kMinimizers{{
    {"levenberg_marquardt", SmoothingMinimizer::LevenbergMarquardt},
    {"dogleg", SmoothingMinimizer::Dogleg},
    {"lbfgs", SmoothingMinimizer::LineSearchLbfgs}}};
constexpr std::array<std::pair<std::string_view, SmoothingLinearSolver>, 2> kLinearSolvers{{
    {"sparse_normal_cholesky", SmoothingLinearSolver::SparseNormalCholesky}, {"cgnr", SmoothingLinearSolver::Cgnr}}};
constexpr std::array<std::pair<std::string_view, SmoothingObjective>, 2> kObjectives{{
    {"oddy", SmoothingObjective::Oddy}, {"condition", SmoothingObjective::ConditionNumber}}};

struct Preset {
  const char* name;
  SmoothingOptions (*make)();
};

// Each preset changes only what its name says, starting from the defaults.
const std::array<Preset, 11> kPresets{{
    {"default", [] { return SmoothingOptions{}; }},
    {"lm_cgnr",
     [] {
       SmoothingOptions o;
       o.minimizer = SmoothingMinimizer::LevenbergMarquardt;
       o.linear_solver = SmoothingLinearSolver::Cgnr;
       return o;
     }},
    {"lm_cholesky",
     [] {
       SmoothingOptions o;
       o.minimizer = SmoothingMinimizer::LevenbergMarquardt;
       o.linear_solver = SmoothingLinearSolver::SparseNormalCholesky;
       return o;
     }},
    {"dogleg",
     [] {
       SmoothingOptions o;
       o.minimizer = SmoothingMinimizer::Dogleg;
       o.linear_solver = SmoothingLinearSolver::SparseNormalCholesky;
       return o;
     }},
    {"lbfgs",
     [] {
       SmoothingOptions o;
       o.minimizer = SmoothingMinimizer::LineSearchLbfgs;
       o.max_iterations_per_step = 500;  // first-order: many cheap iterations
       // Line-search steps lower psi by little each, so the tail rule stopped them far from the
       // constraints (103k block: max violation 0.57 L, min SJ 0.021); Ceres' tolerance decides.
       o.tail_function_tolerance = 0.0;
       return o;
     }},
    {"condition",
     [] {
       SmoothingOptions o;
       o.objective = SmoothingObjective::ConditionNumber;
       return o;
     }},
    // The worst-hex phase after the Oddy phase (solvers/worst_hex.cpp): part of the default since it
    // raised every shipped scenario's min SJ (bench/results/worst_hexes.md); no_worst_hex is the
    // default before it, for comparisons.
    {"worst_hex",
     [] {
       SmoothingOptions o;
       o.worst_hex_rounds = 4;
       return o;
     }},
    {"no_worst_hex",
     [] {
       SmoothingOptions o;
       o.worst_hex_rounds = 0;
       return o;
     }},
    {"all_nodes",
     [] {
       SmoothingOptions o;
       o.free_layers = -1;
       return o;
     }},
    {"local",
     [] {
       SmoothingOptions o;
       o.method = SmoothingMethod::Local;
       o.max_iterations_per_step = 50;  // sweeps
       return o;
     }},
    {"laplacian",
     [] {
       SmoothingOptions o;
       o.method = SmoothingMethod::Laplacian;
       o.max_iterations_per_step = 200;
       return o;
     }},
}};

}  // namespace

SmoothingMethod parse_smoothing_method(std::string_view t) { return parse_enum("smoothing.method", t, kMethods); }
SmoothingMinimizer parse_smoothing_minimizer(std::string_view t) {
  return parse_enum("smoothing.minimizer", t, kMinimizers);
}
SmoothingLinearSolver parse_smoothing_linear_solver(std::string_view t) {
  return parse_enum("smoothing.linear_solver", t, kLinearSolvers);
}
SmoothingObjective parse_smoothing_objective(std::string_view t) {
  return parse_enum("smoothing.objective", t, kObjectives);
}
std::string_view to_string(SmoothingMethod v) { return enum_name(v, kMethods); }
std::string_view to_string(SmoothingMinimizer v) { return enum_name(v, kMinimizers); }
std::string_view to_string(SmoothingLinearSolver v) { return enum_name(v, kLinearSolvers); }
std::string_view to_string(SmoothingObjective v) { return enum_name(v, kObjectives); }

void validate(const SmoothingOptions& o) {
  auto require = [](bool ok, const char* option, const std::string& what) {
    if (!ok) throw OptionError(std::string("smoothing.") + option, what);
  };
  auto finite_positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  require(o.num_threads >= 1, "num_threads", "must be >= 1, got " + std::to_string(o.num_threads));
  require(finite_positive(o.penalty_xi0), "penalty_xi0", "must be finite and > 0");
  require(finite_positive(o.untangle_penalty_xi), "untangle_penalty_xi", "must be finite and > 0");
  require(std::isfinite(o.penalty_growth) && o.penalty_growth > 1.0, "penalty_growth", "must be finite and > 1");
  require(o.penalty_steps >= 1, "penalty_steps", "must be >= 1, got " + std::to_string(o.penalty_steps));
  require(finite_positive(o.tolerance_relative), "tolerance_relative", "must be finite and > 0");
  require(o.max_iterations_per_step >= 1, "max_iterations_per_step", "must be >= 1");
  require(o.max_linear_iterations >= 1, "max_linear_iterations", "must be >= 1");
  require(std::isfinite(o.function_tolerance) && o.function_tolerance >= 0.0, "function_tolerance",
          "must be finite and >= 0");
  require(o.max_corners_per_problem >= 0, "max_corners_per_problem", "must be >= 0 (0: one problem)");
  require(std::isfinite(o.tail_function_tolerance) && o.tail_function_tolerance >= 0.0,
          "tail_function_tolerance", "must be finite and >= 0");
  require(finite_positive(o.max_seconds_per_step), "max_seconds_per_step", "must be finite and > 0");
  require(finite_positive(o.untangle_epsilon_relative), "untangle_epsilon_relative", "must be finite and > 0");
  require(finite_positive(o.untangle_epsilon_retry_relative), "untangle_epsilon_retry_relative", "must be finite and > 0");
  require(o.untangle_max_rounds >= 0, "untangle_max_rounds", "must be >= 0");
  require(o.untangle_local_layers >= 0, "untangle_local_layers", "must be >= 0");
  require(o.untangle_iterations_per_round >= 1, "untangle_iterations_per_round", "must be >= 1");
  require(o.untangle_grow_layers >= 0, "untangle_grow_layers", "must be >= 0");
  require(o.worst_hex_rounds >= 0, "worst_hex_rounds", "must be >= 0 (0: off)");
  require(o.worst_hex_threshold > 0.0 && o.worst_hex_threshold <= 1.0, "worst_hex_threshold", "must be in (0, 1]");
  require(o.tangle_free_rings >= 0 && o.tangle_free_rings <= 8, "tangle_free_rings", "must be in [0, 8]");
  require(o.worst_hex_margin >= 0.0 && std::isfinite(o.worst_hex_margin), "worst_hex_margin", "must be finite and >= 0");
  require(o.worst_hex_rings >= 0, "worst_hex_rings", "must be >= 0");
  require(o.worst_hex_power >= 2 && o.worst_hex_power % 2 == 0 && o.worst_hex_power <= 64, "worst_hex_power",
          "must be even, in [2, 64]");
  require(finite_positive(o.worst_hex_weight), "worst_hex_weight", "must be finite and > 0");
  require(o.worst_hex_iterations >= 1, "worst_hex_iterations", "must be >= 1");
  require(o.local_newton_iterations >= 1, "local_newton_iterations", "must be >= 1");
  require(o.laplacian_relaxation > 0.0 && o.laplacian_relaxation <= 1.0, "laplacian_relaxation",
          "must be in (0, 1]");
  require(!(o.method == SmoothingMethod::Global && o.minimizer == SmoothingMinimizer::Dogleg &&
            o.linear_solver != SmoothingLinearSolver::SparseNormalCholesky),
          "linear_solver", "dogleg needs an exact factorisation: use sparse_normal_cholesky");
}

SmoothingOptions smoothing_preset(std::string_view name) {
  for (const auto& p : kPresets)
    if (name == p.name) return p.make();
  std::string valid;
  for (const auto& p : kPresets) valid += (valid.empty() ? "" : ", ") + std::string(p.name);
  throw OptionError("smoothing.preset", "unknown preset '" + std::string(name) + "'; valid: " + valid);
}

std::vector<std::string> smoothing_preset_names() {
  std::vector<std::string> out;
  for (const auto& p : kPresets) out.emplace_back(p.name);
  return out;
}

}  // namespace hf
