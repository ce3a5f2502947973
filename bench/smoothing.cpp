// Smoothing benchmark: time and peak memory of smooth_mesh() on an n^3 block wrapped in one
// pillow layer (flat start) inside the analytic box domain, every node jittered by 0.1 cell.
// Each case runs in its own child process so that its peak RSS is its own.
//
//   bench_smoothing                       default preset at ~10k, ~100k, ~1M hexes; every other preset at
//                                         ~100k (the sparse-Cholesky ones at ~10k)
//   bench_smoothing --sizes 10000,1000000 --presets default,local [--verbose] [--threads 2]
//   overrides for studies: --xi0 X, --eps E (untangle epsilon), --jitter J (cells), --free-layers K,
//   --ftol F (function tolerance), --growth G (xi factor), --cg N (CGNR iterations per step),
//   --summaries (print Ceres' full report of every minimisation), --newton N (local: iterations per node)
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "solvers/smoothing.hpp"
#include "tests/support/smoothing_domain.hpp"

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

// Smallest n with n^3 + 6 n^2 >= hexes.
int block_size_for(long hexes) {
  int n = 1;
  while (static_cast<long>(n) * n * n + 6L * n * n < hexes) ++n;
  return n;
}

double rss_mb_now() {
  long pages = 0, resident = 0;
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (f) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

struct Overrides {
  double xi0 = 0.0, eps = 0.0, jitter = 0.1, ftol = 0.0, growth = 0.0;
  int free_layers = -100, threads = 1, cg = 0, newton = 0;
  bool summaries = false;
};

void run_case(const std::string& preset, long target_hexes, const Overrides& ov, bool verbose) {
  const int n = block_size_for(target_hexes);
  hf::HexMesh mesh = hf::test::pillowed_block(n);
  hf::test::jitter_nodes(mesh, ov.jitter);
  const auto box = hf::test::pillowed_block_domain(n);
  hf::SmoothingOptions options = hf::smoothing_preset(preset);
  options.num_threads = ov.threads;
  if (ov.xi0 > 0) options.penalty_xi0 = ov.xi0;
  if (ov.eps > 0) options.untangle_epsilon_relative = ov.eps;
  if (ov.free_layers != -100) options.free_layers = ov.free_layers;
  if (ov.ftol > 0) options.function_tolerance = ov.ftol;
  if (ov.growth > 0) options.penalty_growth = ov.growth;
  if (ov.cg > 0) options.max_linear_iterations = ov.cg;
  options.keep_solver_summaries = ov.summaries;
  if (ov.newton > 0) options.local_newton_iterations = ov.newton;
  const double rss_before = rss_mb_now();
  rusage before{};
  getrusage(RUSAGE_SELF, &before);
  const auto t0 = std::chrono::steady_clock::now();
  const hf::SmoothingReport r = hf::smooth_mesh(mesh, box, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double peak_mb = usage.ru_maxrss / 1024.0;
  auto cpu = [](const rusage& u) {
    return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  const double cpu_seconds = cpu(usage) - cpu(before);
  const int hexes = mesh.hex_count();
  std::printf("%-12s %8d %8d %5zu %8.2f %8.2f %9.1f %9.1f %8.2f %5s %7.3f %7.3f %9.2e %6d\n", preset.c_str(),
              hexes, r.free_nodes, r.steps.size(), seconds, cpu_seconds, peak_mb, peak_mb - rss_before,
              peak_mb * 1024.0 / hexes, r.converged ? "yes" : "no", r.min_scaled_jacobian, r.mean_scaled_jacobian,
              r.max_violation_relative, r.initial_inverted_hexes);
  if (verbose) {
    for (const auto& s : r.steps)
      std::printf("    step %d xi %-8.3g %-14s it %4d rounds %d  %6.2f s  viol max %.2e mean %.2e  SJ min %.3f mean %.3f"
                  "  inverted %d  phi %.4g  %s\n",
                  s.step, s.xi, s.objective_kind.c_str(), s.iterations, s.untangle_rounds, s.time_seconds,
                  s.max_violation_relative, s.mean_violation_relative, s.min_scaled_jacobian, s.mean_scaled_jacobian,
                  s.inverted_hexes, s.objective, s.termination.c_str());
    for (const auto& s : r.steps)
      for (const auto& text : s.solver_summaries) std::printf("%s\n", text.c_str());
    int listed = 0;
    for (int h = 0; h < mesh.hex_count() && listed < 8; ++h) {
      const auto& hx = mesh.hexes[h];
      double worst = 1e300;
      for (int c = 0; c < 8; ++c) {
        const auto& nb = hf::kCornerNeighbours[c];
        const hf::Vec3& o = mesh.positions[hx[c]];
        worst = std::min(worst, (mesh.positions[hx[nb[0]]] - o).dot((mesh.positions[hx[nb[1]]] - o).cross(mesh.positions[hx[nb[2]]] - o)));
      }
      if (worst > 0) continue;
      hf::Vec3 centre = hf::Vec3::Zero();
      for (int v : hx) centre += mesh.positions[v] / 8.0;
      std::printf("    inverted hex %d (layer %d) at (%.2f %.2f %.2f), min corner det %.3g\n", h,
                  static_cast<int>(mesh.layer.empty() ? 0 : static_cast<int>(mesh.layer[h])), centre.x(), centre.y(),
                  centre.z(), worst);
      ++listed;
    }
    // FNV-1a over the final positions: equal hashes = bitwise-equal meshes (determinism checks).
    unsigned long long hash = 1469598103934665603ull;
    for (const auto& p : mesh.positions)
      for (int k = 0; k < 3; ++k) {
        unsigned long long bits;
        std::memcpy(&bits, &p[k], sizeof bits);
        hash = (hash ^ bits) * 1099511628211ull;
      }
    std::printf("    %s; snapped %d; residual blocks %d; positions hash %016llx\n", r.reason.c_str(), r.snapped_nodes,
                r.residual_blocks, hash);
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<long> default_sizes = {10000, 100000, 1000000};
  std::vector<std::string> presets;
  std::vector<long> sizes;
  bool verbose = false;
  Overrides ov;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--verbose") verbose = true;
    else if (a == "--sizes" && i + 1 < argc)
      for (const auto& s : split(argv[++i])) sizes.push_back(std::atol(s.c_str()));
    else if (a == "--presets" && i + 1 < argc) presets = split(argv[++i]);
    else if (a == "--threads" && i + 1 < argc) ov.threads = std::atoi(argv[++i]);
    else if (a == "--xi0" && i + 1 < argc) ov.xi0 = std::atof(argv[++i]);
    else if (a == "--eps" && i + 1 < argc) ov.eps = std::atof(argv[++i]);
    else if (a == "--jitter" && i + 1 < argc) ov.jitter = std::atof(argv[++i]);
    else if (a == "--ftol" && i + 1 < argc) ov.ftol = std::atof(argv[++i]);
    else if (a == "--growth" && i + 1 < argc) ov.growth = std::atof(argv[++i]);
    else if (a == "--cg" && i + 1 < argc) ov.cg = std::atoi(argv[++i]);
    else if (a == "--summaries") ov.summaries = true;
    else if (a == "--newton" && i + 1 < argc) ov.newton = std::atoi(argv[++i]);
    else if (a == "--free-layers" && i + 1 < argc) ov.free_layers = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--sizes N,N] [--presets a,b] [--threads T] [--xi0 X] [--eps E] [--jitter J]"
                   " [--free-layers K] [--ftol F] [--growth G] [--cg N] [--newton N] [--summaries] [--verbose]\n", argv[0]);
      return 2;
    }
  }
  std::vector<std::pair<std::string, long>> cases;
  if (presets.empty() && sizes.empty()) {
    for (long s : default_sizes) cases.emplace_back("default", s);
    // Exact factorisation (Eigen's simplicial LDLT in Debian's Ceres: no SuiteSparse) grows too fast
    // for 100k hexes: those presets run at ~10k.
    for (const auto& p : hf::smoothing_preset_names())
      if (p != "default")
        cases.emplace_back(p, hf::smoothing_preset(p).linear_solver == hf::SmoothingLinearSolver::SparseNormalCholesky &&
                                      hf::smoothing_preset(p).method == hf::SmoothingMethod::Global
                                  ? 10000
                                  : 100000);
  } else {
    if (presets.empty()) presets = {"default"};
    if (sizes.empty()) sizes = {100000};
    for (long s : sizes)
      for (const auto& p : presets) cases.emplace_back(p, s);
  }
  std::printf("%-12s %8s %8s %5s %8s %8s %9s %9s %8s %5s %7s %7s %9s %6s\n", "preset", "hexes", "free", "steps",
              "time_s", "cpu_s", "peak_MB", "delta_MB", "KB/hex", "conv", "minSJ", "meanSJ", "viol_max", "inv0");
  std::fflush(stdout);
  for (const auto& [preset, size] : cases) {
    const pid_t pid = fork();
    if (pid == 0) {
      try {
        run_case(preset, size, ov, verbose);
      } catch (const std::exception& e) {
        std::printf("%-12s failed: %s\n", preset.c_str(), e.what());
      }
      std::fflush(stdout);
      _exit(0);
    }
    int status = 0;
    waitpid(pid, &status, 0);
  }
  return 0;
}
