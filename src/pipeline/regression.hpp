#pragma once
// Scenario-driven regression runs and solver-comparison studies.
#include <functional>
#include <string>
#include <vector>

#include "src/pipeline/scenario.hpp"

namespace hf {

struct RegressionOptions {
  bool include_slow = false;          // run scenarios marked "slow" too
  double quality_margin = 0.02;       // allowed drop of min scaled Jacobian vs the baseline (absolute)
  double time_margin_relative = 0.5;  // allowed slowdown vs the baseline (0.5 = 50% slower)
  double time_floor_seconds = 1.0;    // runs faster than this are never flagged as slow
};

struct RegressionRun {
  std::vector<ScenarioOutcome> outcomes;
  bool all_passed() const;
};

// Called with each outcome while its result (the mesh) is still there, before run_regression drops it
// (pictures for the HTML report); not called for scenarios left out.
using OutcomeFn = std::function<void(const ScenarioOutcome&)>;

RegressionRun run_regression(const std::string& dir, const RegressionOptions& options, const ProgressFn& progress = {},
                             const OutcomeFn& on_outcome = {});

// One CSV field: quoted (quotes doubled) when it holds a comma, a quote or a newline.
std::string csv_escape(const std::string& s);

// Table columns: scenario, hexes, min / mean scaled Jacobian, Hausdorff, curve deviation, time, pass/fail.
std::string regression_table(const std::vector<ScenarioOutcome>& outcomes);
std::string regression_csv(const std::vector<ScenarioOutcome>& outcomes);
std::string regression_json(const std::vector<ScenarioOutcome>& outcomes);

// Quality drops and slowdowns beyond the margins against a stored regression_json() file, in words.
std::vector<std::string> compare_with_baseline(const std::vector<ScenarioOutcome>& outcomes,
                                               const std::string& baseline_path, const RegressionOptions& options);

struct SolverComparisonRow {
  std::string preset;
  ScenarioOutcome outcome;
  double max_violation_relative = 0;  // largest boundary-node distance to its target / cell size
  int iterations = 0;
};

// `draw`, when set, sees each preset's outcome while its mesh still exists (the result is dropped
// after it: a comparison keeps only the numbers).
std::vector<SolverComparisonRow> compare_solvers(const Scenario& scenario, const std::vector<std::string>& presets,
                                                 const ProgressFn& progress = {},
                                                 const std::function<void(const std::string& preset,
                                                                          const ScenarioOutcome&)>& draw = {});
std::string comparison_table(const std::vector<SolverComparisonRow>& rows);
std::string comparison_csv(const std::vector<SolverComparisonRow>& rows);
std::string comparison_json(const std::vector<SolverComparisonRow>& rows);

// Peak resident memory of this process since the last reset_peak_rss(), in MiB (Linux VmHWM).
double peak_rss_mb();
void reset_peak_rss();

}  // namespace hf
