// End-to-end benchmark: run_pipeline on the built-in crank-shaft quarter at about 10k, 100k and
// (with --max-hexes 1000000) 1M final hexes. Prints per-stage times, total, hexes per second, peak
// resident memory and the scaled-Jacobian figures of each run.
//
// Usage: bench_pipeline [--targets 10000,100000,1000000] [--max-hexes 100000] [--cells N,N,...]
//                       [--threads N] [--preset NAME]
// --cells skips the calibration and meshes at exactly those grid resolutions.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "geometry/shapes.hpp"
#include "src/pipeline/options.hpp"
#include "src/pipeline/pipeline.hpp"
#include "src/pipeline/regression.hpp"

namespace {

std::vector<long> parse_list(const char* text) {
  std::vector<long> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(std::atol(item.c_str()));
  return out;
}

struct Run {
  long target = 0;
  int cells = 0;
  hf::PipelineResult result;
  double peak_rss_mb = 0;
};

hf::PipelineOptions base_options(int threads, const std::string& preset) {
  hf::PipelineOptions o;
  o.threads = threads;
  o.smoothing_preset = preset;
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<long> targets = {10000, 100000, 1000000};
  std::vector<long> fixed_cells;
  long max_hexes = 100000;
  int threads = 0;
  std::string preset = "default";
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--targets") && has_value) targets = parse_list(argv[++i]);
    else if (!std::strcmp(argv[i], "--max-hexes") && has_value) max_hexes = std::atol(argv[++i]);
    else if (!std::strcmp(argv[i], "--cells") && has_value) fixed_cells = parse_list(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && has_value) threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--preset") && has_value) preset = argv[++i];
    else {
      std::fprintf(stderr,
                   "usage: bench_pipeline [--targets N,N,..] [--max-hexes N] [--cells N,N,..] [--threads N] "
                   "[--preset NAME]\n");
      return 2;
    }
  }

  const hf::SurfaceMesh part = hf::shapes::crankshaft_quarter();
  std::printf("crank-shaft quarter: %zu vertices, %zu triangles; threads %d (0 = all), preset %s\n",
              part.vertices.size(), part.triangles.size(), threads, preset.c_str());

  // Final hexes grow like cells^3 (the primitive mesh) plus an envelope part like cells^2:
  // calibrate on two cheap runs without smoothing (smoothing does not change the count), then
  // fit hexes = a*c^3 + b*c^2 and solve for the cells of each target.
  std::vector<std::pair<long, int>> plan;  // target, cells
  if (!fixed_cells.empty()) {
    for (long c : fixed_cells) plan.emplace_back(0, static_cast<int>(c));
  } else {
    double c_[2] = {32, 56}, h_[2] = {0, 0};  // 16 and 28 undershot 100k by a quarter (76k)
    for (int k = 0; k < 2; ++k) {
      hf::PipelineOptions o = base_options(threads, preset);
      o.grid.cells_along_longest = static_cast<int>(c_[k]);
      o.skip_smoothing = true;
      h_[k] = hf::run_pipeline(part, o).mesh.hex_count();
      std::printf("calibration: --cells %d -> %.0f hexes (no smoothing)\n", int(c_[k]), h_[k]);
    }
    // h/c^2 = a*c + b: a line through the two calibration points.
    const double y0 = h_[0] / (c_[0] * c_[0]), y1 = h_[1] / (c_[1] * c_[1]);
    const double a = (y1 - y0) / (c_[1] - c_[0]), b = y0 - a * c_[0];
    std::printf("fit: hexes = %.4f c^3 %+.4f c^2\n", a, b);
    for (long t : targets) {
      if (t > max_hexes) {
        std::printf("target %ld skipped (above --max-hexes %ld)\n", t, max_hexes);
        continue;
      }
      double c = std::cbrt(t / std::max(a, 1e-12));
      for (int it = 0; it < 50; ++it) c -= (a * c * c * c + b * c * c - t) / (3 * a * c * c + 2 * b * c);  // Newton
      plan.emplace_back(t, std::max(4, static_cast<int>(std::lround(c))));
    }
  }

  std::vector<Run> runs;
  for (const auto& [target, cells] : plan) {
    hf::PipelineOptions o = base_options(threads, preset);
    o.grid.cells_along_longest = cells;
    std::fprintf(stderr, "running --cells %d (target %ld)...\n", cells, target);
    hf::reset_peak_rss();
    Run r;
    r.target = target;
    r.cells = cells;
    r.result = hf::run_pipeline(part, o);
    r.peak_rss_mb = hf::peak_rss_mb();
    r.result.surface = {};  // keep the figures, not every mesh
    r.result.mesh.positions.clear();
    r.result.mesh.positions.shrink_to_fit();
    r.result.mesh.hexes.clear();
    r.result.mesh.hexes.shrink_to_fit();
    runs.push_back(std::move(r));
    const Run& last = runs.back();
    std::printf("--cells %d: %d hexes in %.2f s\n", cells, last.result.quality.hex_count, last.result.total_seconds);
    std::fflush(stdout);
  }

  // Per-stage table: stages as rows, runs as columns (stage lists may differ; match by name).
  std::vector<std::string> stages;
  for (const Run& r : runs)
    for (const hf::StageTime& t : r.result.times)
      if (std::find(stages.begin(), stages.end(), t.stage) == stages.end()) stages.push_back(t.stage);
  std::printf("\n%-22s", "");
  for (const Run& r : runs) std::printf(" %12s", ("cells " + std::to_string(r.cells)).c_str());
  std::printf("\n%-22s", "target hexes");
  for (const Run& r : runs) std::printf(" %12ld", r.target);
  std::printf("\n%-22s", "final hexes");
  for (const Run& r : runs) std::printf(" %12d", r.result.quality.hex_count);
  for (const std::string& s : stages) {
    std::printf("\n%-22s", (s + " s").c_str());
    for (const Run& r : runs) {
      double sec = 0;
      for (const hf::StageTime& t : r.result.times)
        if (t.stage == s) sec += t.seconds;
      std::printf(" %12.3f", sec);
    }
  }
  std::printf("\n%-22s", "total s");
  for (const Run& r : runs) std::printf(" %12.3f", r.result.total_seconds);
  std::printf("\n%-22s", "hexes / s");
  for (const Run& r : runs) std::printf(" %12.0f", r.result.quality.hex_count / std::max(r.result.total_seconds, 1e-9));
  std::printf("\n%-22s", "peak RSS MB");
  for (const Run& r : runs) std::printf(" %12.0f", r.peak_rss_mb);
  std::printf("\n%-22s", "min scaled Jacobian");
  for (const Run& r : runs) std::printf(" %12.4f", r.result.quality.scaled_jacobian.min);
  std::printf("\n%-22s", "mean scaled Jacobian");
  for (const Run& r : runs) std::printf(" %12.4f", r.result.quality.scaled_jacobian.mean);
  std::printf("\n%-22s", "inverted (SJ <= 0)");
  for (const Run& r : runs) std::printf(" %12d", r.result.quality.nonpositive_scaled_jacobian);
  std::printf("\n%-22s", "smoothing converged");
  for (const Run& r : runs) std::printf(" %12s", r.result.smoothing_report.converged ? "yes" : "no");
  std::printf("\n");
  return 0;
}
