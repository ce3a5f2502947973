#include "src/pipeline/options.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "src/common/errors.hpp"

namespace hf {
namespace {

std::string range_text(double lo, double hi) {
  std::ostringstream s;
  s.precision(10);  // 1.000001 (penalty-growth's exclusive bound 1) must not print as 1
  s << "[" << lo << ", " << hi << "]";
  return s.str();
}

std::vector<OptionSpec> make_specs() {
  std::vector<OptionSpec> v;
  auto add = [&](std::string name, std::string hint, std::string help,
                 std::function<void(PipelineOptions&, const std::string&)> set) {
    v.push_back({std::move(name), std::move(hint), std::move(help), std::move(set)});
  };
  // Boundary description
  add("weld-tolerance", "WORLD", "weld input vertices closer than this (world units; default 0 = exact STL welding)",
      [](PipelineOptions& o, const std::string& s) {
        o.read.weld_tolerance_world = parse_number_option("weld-tolerance", s, 0.0, 1e30);
      });
  add("self-intersection-check", "BOOL", "test the input for self-intersections (default true; false skips it)",
      [](PipelineOptions& o, const std::string& s) {
        o.check.self_intersections = parse_bool_option("self-intersection-check", s);
      });
  add("feature-angle", "DEG", "an edge is a characteristic curve if its face normals differ by more than this "
                              "(degrees, (0, 180); default 35)",
      [](PipelineOptions& o, const std::string& s) {
        o.features.angle_degrees = parse_number_option("feature-angle", s, 1e-9, 180.0 - 1e-9);
      });
  add("keep-all-curves", "BOOL", "keep every curve the angle rule finds; default false: curves judged "
                               "triangulation noise (on a rough surface, or ending nowhere and short or "
                               "unsteady) are dropped and their edges made smooth (see README)",
      [](PipelineOptions& o, const std::string& s) {
        o.features.drop_noise_curves = !parse_bool_option("keep-all-curves", s);
      });
  add("feature-file", "FILE", "feature file adding/removing sharp edges and marking corners (see README)",
      [](PipelineOptions& o, const std::string& s) { o.features.feature_file = s; });
  // Primitive mesh
  add("cell-size", "WORLD", "grid cell edge length (world units); wins over --cells and --target-hexes",
      [](PipelineOptions& o, const std::string& s) {
        o.grid.cell_size_world = parse_number_option("cell-size", s, 1e-12, 1e30);
      });
  add("cells", "N", "grid cells along the longest side of the bounding box (default 24)",
      [](PipelineOptions& o, const std::string& s) {
        o.grid.cells_along_longest = static_cast<int>(parse_integer_option("cells", s, 1, 100000));
      });
  add("target-hexes", "N", "choose the cell size for about this many primitive hexes",
      [](PipelineOptions& o, const std::string& s) {
        o.grid.target_hex_count = parse_integer_option("target-hexes", s, 1, 2000000000L);
      });
  add("gap", "CELLS", "distance kept between the primitive mesh and the surface, in cells (room for the "
                      "envelope layers)",
      [](PipelineOptions& o, const std::string& s) { o.grid.gap_cells = parse_number_option("gap", s, 0.0, 10.0); });
  add("min-component-cells", "N", "drop connected specks of fewer primitive cells than this",
      [](PipelineOptions& o, const std::string& s) {
        o.grid.min_component_cells = static_cast<int>(parse_integer_option("min-component-cells", s, 1, 1000000000L));
      });
  add("adaptive", "BOOL", "adaptive resolution: refine the grid locally where the input asks (thin walls, gaps, "
                         "short or close curves, curvature); the cell size above is then the coarsest (default "
                         "true for 'mesh' on a file, false for the built-in case and scenarios)",
      [](PipelineOptions& o, const std::string& s) { o.adaptive = parse_bool_option("adaptive", s); });
  add("max-levels", "N", "adaptive: refinement levels below the coarsest cell, each a third of the last, in [0, 6] "
                         "(default 3)",
      [](PipelineOptions& o, const std::string& s) {
        o.refinement.max_levels = static_cast<int>(parse_integer_option("max-levels", s, 0, 6));
      });
  add("finest-cell-size", "WORLD", "adaptive: smallest cell asked for (world units; default the coarsest / 3^levels)",
      [](PipelineOptions& o, const std::string& s) {
        o.finest_cell_size_world = parse_number_option("finest-cell-size", s, 1e-12, 1e30);
      });
  add("cells-across-wall", "N", "adaptive: cells asked across the thinnest wall (default 4)",
      [](PipelineOptions& o, const std::string& s) {
        o.sizing.cells_across_wall = parse_number_option("cells-across-wall", s, 1.0, 100.0);
      });
  add("curvature-angle", "DEG", "adaptive: the surface may turn at most this much over one cell (default 25)",
      [](PipelineOptions& o, const std::string& s) {
        o.sizing.curvature_angle_degrees = parse_number_option("curvature-angle", s, 1.0, 90.0);
      });
  add("grading", "G", "adaptive sizing: the asked size grows at most G per unit distance away from where it is "
                      "asked (default 1)",
      [](PipelineOptions& o, const std::string& s) { o.sizing.grading = parse_number_option("grading", s, 0.01, 100.0); });
  add("max-refined-cells", "N", "adaptive: budget of cells of the refined grid (default 2,000,000)",
      [](PipelineOptions& o, const std::string& s) {
        o.refinement.max_cells = parse_integer_option("max-refined-cells", s, 1, 2000000000L);
      });
  add("adaptive-retries", "N", "adaptive: local refinements after a topology error or a curve without a path "
                               "(default 4)",
      [](PipelineOptions& o, const std::string& s) {
        o.adaptive_retries = static_cast<int>(parse_integer_option("adaptive-retries", s, 0, 20));
      });
  // Characteristic nodes
  add("min-curve-cells", "CELLS", "curves shorter than this many cells get no path and are treated as absent "
                                  "(their junctions are not pinned); 0 routes every curve (default 0.5)",
      [](PipelineOptions& o, const std::string& s) {
        o.paths.min_curve_length_cells = parse_number_option("min-curve-cells", s, 0.0, 100.0);
      });
  add("max-path-distance", "CELLS", "a path that would end farther than this from its curve (cells) is dropped and "
                                    "the curve treated as absent; 0 keeps every path (default 1)",
      [](PipelineOptions& o, const std::string& s) {
        o.paths.max_path_distance_cells = parse_number_option("max-path-distance", s, 0.0, 1000.0);
      });
  add("release-unresolved-junctions", "BOOL", "a junction none of whose curves got a path pins no node "
                                             "(default true)",
      [](PipelineOptions& o, const std::string& s) {
        o.paths.release_unresolved_junctions = parse_bool_option("release-unresolved-junctions", s);
      });
  add("unresolved-patch", "NAME", "patch of the nodes of a region crossed by unresolved curves: region (default), "
                                  "closest, any (the closest surface point)",
      [](PipelineOptions& o, const std::string& s) { o.paths.unresolved_patch = parse_unresolved_patch(s); });
  add("allow-unresolved-features", "BOOL",
      "mesh even when some curves get no path or some patch no region of its own at this cell size (they "
      "are treated as absent, with a warning); default false: a topology error with a suggested cell size",
      [](PipelineOptions& o, const std::string& s) {
        o.allow_unresolved_features = parse_bool_option("allow-unresolved-features", s);
      });
  // Enveloping
  add("envelope", "NAME", "enveloping scheme: none, mode1, double-mode2, double-nonisomorphic (default)",
      [](PipelineOptions& o, const std::string& s) { o.envelope.scheme = parse_envelope_scheme(s); });
  // Smoothing
  add("preset", "NAME", "smoothing preset (see 'Smoothing presets' in README; default 'default')",
      [](PipelineOptions& o, const std::string& s) {
        smoothing_preset(s);  // validates the name
        o.smoothing_preset = s;
      });
  add("smoothing-method", "NAME", "override the preset's method: global, local, laplacian",
      [](PipelineOptions& o, const std::string& s) { o.smoothing_overrides.method = parse_smoothing_method(s); });
  add("minimizer", "NAME", "override the preset's minimizer: lm, dogleg, lbfgs",
      [](PipelineOptions& o, const std::string& s) { o.smoothing_overrides.minimizer = parse_smoothing_minimizer(s); });
  add("linear-solver", "NAME", "override the preset's linear solver: sparse_normal_cholesky, cgnr",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.linear_solver = parse_smoothing_linear_solver(s);
      });
  add("objective", "NAME", "override the preset's objective: oddy, condition",
      [](PipelineOptions& o, const std::string& s) { o.smoothing_overrides.objective = parse_smoothing_objective(s); });
  add("penalty-start", "XI", "penalty constant of the first step once the mesh is untangled (dimensionless, > 0)",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.penalty_xi0 = parse_number_option("penalty-start", s, 1e-12, 1e12);
      });
  add("penalty-growth", "FACTOR", "penalty multiplier between steps (> 1)",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.penalty_growth = parse_number_option("penalty-growth", s, 1.000001, 1e6);
      });
  add("untangle-penalty", "XI", "penalty constant while untangling (soft: boundary nodes may leave the surface; > 0)",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.untangle_penalty_xi = parse_number_option("untangle-penalty", s, 1e-12, 1e12);
      });
  add("penalty-steps", "N", "at most this many penalty steps",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.penalty_steps = static_cast<int>(parse_integer_option("penalty-steps", s, 1, 100));
      });
  add("max-iterations", "N", "solver iterations per penalty step",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.max_iterations_per_step =
            static_cast<int>(parse_integer_option("max-iterations", s, 1, 100000));
      });
  add("function-tolerance", "REL", "stop a minimisation when the objective's relative decrease falls below this",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.function_tolerance = parse_number_option("function-tolerance", s, 0.0, 1.0);
      });
  add("max-corners-per-problem", "N", "smooth in parts of at most this many hex corners each, then their seams (0: one problem)",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.max_corners_per_problem = parse_integer_option("max-corners-per-problem", s, 0, 1000000000);
      });
  add("free-layers", "N", "optimise nodes within this many hex layers of the boundary (the rest are kept)",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.free_layers = static_cast<int>(parse_integer_option("free-layers", s, 0, 1000000));
      });
  add("tolerance", "REL", "constraint tolerance relative to the mean edge length",
      [](PipelineOptions& o, const std::string& s) {
        o.smoothing_overrides.tolerance_relative = parse_number_option("tolerance", s, 1e-12, 1.0);
      });
  add("threads", "N", "worker threads (0 = all cores)", [](PipelineOptions& o, const std::string& s) {
    o.threads = static_cast<int>(parse_integer_option("threads", s, 0, 1024));
  });
  add("voxels-per-cell", "N", "distance-field voxels per grid cell edge (default: 4, or 2 above 200,000 triangles or 4M voxels)",
      [](PipelineOptions& o, const std::string& s) {
        o.voxels_per_cell = parse_number_option("voxels-per-cell", s, 1.0, 32.0);
      });
  add("skip-smoothing", "BOOL", "stop after enveloping (debugging; the mesh keeps its starting geometry)",
      [](PipelineOptions& o, const std::string& s) { o.skip_smoothing = parse_bool_option("skip-smoothing", s); });
  add("rescue-rounds", "N",
      "when smoothing leaves inverted hexes, release the constraints of the boundary nodes around them and "
      "smooth again, at most N times (default 2; 0 = never)",
      [](PipelineOptions& o, const std::string& s) {
        o.rescue_rounds = static_cast<int>(parse_integer_option("rescue-rounds", s, 0, 10));
      });
  add("refine-attempts", "N",
      "on a topology error (a wall or feature thinner than the cells), retry at the suggested cell size, at "
      "most N times (default 0: stop with the error)",
      [](PipelineOptions& o, const std::string& s) {
        o.refine_attempts = static_cast<int>(parse_integer_option("refine-attempts", s, 0, 10));
      });
  add("refine-max-cells", "N", "no retry whose grid would have more cells than N (default 20,000,000)",
      [](PipelineOptions& o, const std::string& s) {
        o.refine_max_grid_cells = parse_integer_option("refine-max-cells", s, 1, 4000000000L);
      });
  add("max-memory-gb", "GIB",
      "refuse a run whose estimated peak memory exceeds this many GiB, before allocating (default 0: half "
      "of the physical memory)",
      [](PipelineOptions& o, const std::string& s) {
        o.max_memory_gb = parse_number_option("max-memory-gb", s, 0.0, 1e9);
      });
  return v;
}

}  // namespace

const std::vector<OptionSpec>& pipeline_option_specs() {
  static const std::vector<OptionSpec> specs = make_specs();
  return specs;
}

void set_pipeline_option(PipelineOptions& options, const std::string& name, const std::string& value) {
  for (const OptionSpec& spec : pipeline_option_specs())
    if (spec.name == name) {
      spec.set(options, value);
      return;
    }
  std::string valid;
  for (const OptionSpec& spec : pipeline_option_specs()) valid += (valid.empty() ? "" : ", ") + spec.name;
  throw OptionError(name, "unknown option; valid options: " + valid);
}

double parse_number_option(const std::string& option, const std::string& text, double lo, double hi) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    throw OptionError(option, "\"" + text + "\" is not a number; expected a value in " + range_text(lo, hi));
  if (v < lo || v > hi) throw OptionError(option, "value " + text + " is outside the valid range " + range_text(lo, hi));
  return v;
}

long parse_integer_option(const std::string& option, const std::string& text, long lo, long hi) {
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw OptionError(option, "\"" + text + "\" is not a whole number; expected one in " +
                                  range_text(double(lo), double(hi)));
  if (v < lo || v > hi)
    throw OptionError(option, "value " + text + " is outside the valid range " + range_text(double(lo), double(hi)));
  return v;
}

bool parse_bool_option(const std::string& option, const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "true" || t == "1" || t == "yes" || t == "on") return true;
  if (t == "false" || t == "0" || t == "no" || t == "off") return false;
  throw OptionError(option, "\"" + text + "\" is not a boolean; use true or false");
}

}  // namespace hf
