// Benchmark of stage 1's geometry: find_features, the distance field and the AABB trees of
// make_surface_domain, and the queries the later stages make, on a ~1M-triangle torus (and the
// a plate with a hole). Prints one table; asserts nothing.
//
//   cmake --build build --target bench_distance_field && ./build/bench/bench_distance_field [major minor]
//   ./build/bench/bench_distance_field --models [dir]   one row per third-party model (default
//       HEXFORGE_SHARED_DIR/bench/models): feature counts, build time, and how often the SDF sign
//       disagrees with the exact inside() farther than 2 voxels from the surface (expected: never).
//   ./build/bench/bench_distance_field --rule [cells_along...]   the pipeline's voxel-size rule: for tori
//       of 0.1M to 1M triangles and grids of 24 (the default) and 80 cells along the longest side, the
//       features + make_surface_domain build at 4 and 2 voxels per cell with the pipeline's band
//       ((band_cells + gap_cells) cells), each row in its own child process (its own peak RSS).
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <algorithm>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "geometry/distance_field.hpp"
#include "geometry/features.hpp"
#include "geometry/shapes.hpp"
#include "geometry/surface_domain.hpp"
#include "geometry/surface_io.hpp"
#include "src/pipeline/pipeline.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // Linux reports KiB
}

std::vector<hf::Vec3> random_points(const hf::Box3& b, double margin, size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<hf::Vec3> pts(n);
  const hf::Vec3 lo = b.lo - hf::Vec3::Constant(margin), size = b.size() + hf::Vec3::Constant(2 * margin);
  for (auto& p : pts) p = lo + hf::Vec3(u(rng), u(rng), u(rng)).cwiseProduct(size);
  return pts;
}

// Wall seconds, and the process CPU seconds since the previous row (all threads; other load on the
// machine inflates wall time, not CPU time).
double g_cpu_mark = 0.0;
void row(const char* what, double s, const std::string& extra = {}) {
  const double cpu = cpu_seconds();
  std::printf("  %-46s %8.3f s wall %8.3f s cpu  %s\n", what, s, cpu - g_cpu_mark, extra.c_str());
  g_cpu_mark = cpu_seconds();
}
void mark() { g_cpu_mark = cpu_seconds(); }

// Runs f(i) for i in [0, n) on `threads` threads; returns wall seconds.
template <class F>
double timed_parallel(size_t n, int threads, F f) {
  auto t0 = Clock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      for (size_t i = n * t / threads; i < n * (t + 1) / threads; ++i) f(i);
    });
  for (auto& th : pool) th.join();
  return seconds_since(t0);
}

void bench(const char* name, const hf::SurfaceMesh& s, double cell_world, double band_cells) {
  std::printf("%s: %zu triangles, %zu vertices, cell %.3g, voxel %.3g (cell/4), band %.3g (%.3g cells)\n", name,
              s.triangles.size(), s.vertices.size(), cell_world, cell_world / 4, band_cells * cell_world,
              band_cells);
  const hf::DomainOptions dopt{cell_world / 4, band_cells * cell_world};

  mark();
  auto t0 = Clock::now();
  hf::FeatureReport rep;
  hf::FeatureGraph g = hf::find_features(s, {}, &rep);
  const double t_features = seconds_since(t0);
  row("find_features", t_features,
      std::to_string(g.curves.size()) + " curves, " + std::to_string(g.junctions.size()) + " junctions, " +
          std::to_string(g.patch_count) + " patches");

  t0 = Clock::now();
  std::size_t voxels = 0, sdf_bytes = 0;
  {
    hf::DistanceField f(s, {dopt.voxel_size_world, dopt.band_width_world});
    voxels = f.active_voxel_count();
    sdf_bytes = f.memory_bytes();
  }
  row("DistanceField alone", seconds_since(t0),
      std::to_string(voxels) + " active voxels, " + std::to_string(sdf_bytes >> 20) + " MiB");

  t0 = Clock::now();
  auto dom = hf::make_surface_domain(s, g, dopt);
  const double t_domain = seconds_since(t0);
  row("make_surface_domain (SDF + trees)", t_domain);
  std::printf("  %-46s %8.3f s wall\n", "features + domain", t_features + t_domain);

  const hf::Box3 b = dom->bounds();
  const auto pts = random_points(b, 3 * cell_world, 1000000, 1);
  mark();
  for (int threads : {1, 2}) {
    double sum = 0;
    std::vector<double> out(pts.size());
    double t = timed_parallel(pts.size(), threads, [&](size_t i) { out[i] = dom->signed_distance(pts[i]); });
    for (double v : out) sum += v;
    row(("1M signed_distance, " + std::to_string(threads) + " thread(s)").c_str(), t,
        "checksum " + std::to_string(sum));
  }
  // Points near the surface, as the smoother asks: jitter closest points by up to one cell.
  std::vector<hf::Vec3> near(100000);
  {
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-cell_world, cell_world);
    for (size_t i = 0; i < near.size(); ++i)
      near[i] = dom->closest_on_surface(pts[i]) + hf::Vec3(u(rng), u(rng), u(rng));
  }
  mark();
  for (int threads : {1, 2}) {
    std::vector<hf::Vec3> out(near.size());
    double t = timed_parallel(near.size(), threads, [&](size_t i) { out[i] = dom->closest_on_surface(near[i]); });
    row(("100k closest_on_surface (near), " + std::to_string(threads) + " thr").c_str(), t);
  }
  {
    std::vector<hf::Vec3> out(near.size());
    double t = timed_parallel(near.size(), 1, [&](size_t i) { out[i] = dom->closest_on_surface(pts[i]); });
    row("100k closest_on_surface (anywhere), 1 thr", t);
  }
  if (dom->patch_count() > 0) {
    std::vector<hf::Vec3> out(near.size());
    double t = timed_parallel(near.size(), 1, [&](size_t i) {
      out[i] = dom->closest_on_patch(near[i], static_cast<int>(i % dom->patch_count()));
    });
    row("100k closest_on_patch (near), 1 thr", t);
  }
  if (dom->curve_count() > 0) {
    std::vector<hf::Vec3> out(near.size());
    double t = timed_parallel(near.size(), 1, [&](size_t i) {
      out[i] = dom->closest_on_curve(near[i], static_cast<int>(i % dom->curve_count()));
    });
    row("100k closest_on_curve (near), 1 thr", t);
  }
  {
    std::vector<int> out(near.size());
    double t = timed_parallel(near.size(), 1, [&](size_t i) { out[i] = dom->closest_patch(near[i]); });
    row("100k closest_patch (near), 1 thr", t);
  }
  {
    std::vector<char> out(near.size());
    double t = timed_parallel(near.size(), 1, [&](size_t i) { out[i] = dom->inside(pts[i]); });
    row("100k inside, 1 thr", t);
  }
  {
    std::vector<char> out(near.size());
    const hf::Vec3 half = hf::Vec3::Constant(cell_world / 2);
    double t = timed_parallel(near.size(), 1, [&](size_t i) {
      out[i] = dom->box_intersects_surface(near[i] - half, near[i] + half);
    });
    row("100k box_intersects_surface (cell, near), 1 thr", t);
  }
  std::printf("  peak RSS so far: %.0f MiB\n\n", peak_rss_mb());
}

int sweep_models(const std::string& dir) {
  namespace fsys = std::filesystem;
  std::vector<fsys::path> files;
  for (const auto& e : fsys::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() != ".md") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::printf("%-36s %8s %7s %6s %6s %6s %8s %9s %8s\n", "model", "tris", "curves", "junct", "patch", "ends",
              "build s", "sign bad", "samples");
  int bad_total = 0;
  for (const auto& f : files) {
    hf::SurfaceMesh s;
    try {
      s = hf::read_surface(f.string());
    } catch (const std::exception& e) {
      std::printf("%-36s read failed: %s\n", f.filename().c_str(), e.what());
      continue;
    }
    const double cell = bounding_box(s).diagonal() / 40.0;
    auto t0 = Clock::now();
    hf::FeatureReport rep;
    hf::FeatureGraph g = hf::find_features(s, {}, &rep);
    auto dom = hf::make_surface_domain(s, g, {cell / 4, 1.5 * cell});
    const double t = seconds_since(t0);
    int bad = 0, samples = 0;
    for (const hf::Vec3& p : random_points(dom->bounds(), 2 * cell, 2000, 7)) {
      const double d = dom->signed_distance(p);
      if (std::abs(d) <= 2 * cell / 4) continue;
      ++samples;
      bad += (d < 0) != dom->inside(p);
    }
    bad_total += bad;
    std::printf("%-36s %8zu %7zu %6zu %6d %6d %8.3f %9d %8d\n", f.filename().c_str(), s.triangles.size(),
                g.curves.size(), g.junctions.size(), g.patch_count, rep.isolated_end_points, t, bad, samples);
  }
  std::printf("sign disagreements in total: %d\n", bad_total);
  return 0;
}

// One row of --rule, in a forked child so that peak RSS is this row's alone.
void rule_row(int major, int minor, int cells_along, double voxels_per_cell) {
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid != 0) {
    int status = 0;
    waitpid(pid, &status, 0);
    return;
  }
  const hf::SurfaceMesh torus = hf::shapes::torus({0, 0, 0}, 30.0, 10.0, major, minor);
  hf::PipelineOptions o;
  o.grid.cells_along_longest = cells_along;
  const double h = hf::resolve_cell_size(o.grid, bounding_box(torus));
  const double rule_vpc = hf::distance_field_voxels_per_cell(o, torus, h);
  const double base_cpu = cpu_seconds(), base_rss = peak_rss_mb();
  auto t0 = Clock::now();
  const hf::FeatureGraph g = hf::find_features(torus, {});
  const double t_features = seconds_since(t0), c_features = cpu_seconds() - base_cpu;
  t0 = Clock::now();
  const hf::DomainOptions dopt{h / voxels_per_cell, (o.band_cells + o.grid.gap_cells) * h};
  std::size_t voxels = 0;
  {
    hf::DistanceField f(torus, {dopt.voxel_size_world, dopt.band_width_world});
    voxels = f.active_voxel_count();
  }
  const double t_sdf = seconds_since(t0), c_sdf = cpu_seconds() - base_cpu - c_features;
  t0 = Clock::now();
  auto dom = hf::make_surface_domain(torus, g, dopt);
  const double t_domain = seconds_since(t0), c_domain = cpu_seconds() - base_cpu - c_features - c_sdf;
  std::printf("%8zu %6d %7.3f %4g%s %9zu %7.2f/%-6.2f %7.2f/%-6.2f %7.2f/%-6.2f %7.0f %7.0f\n", torus.triangles.size(),
              cells_along, h, voxels_per_cell, voxels_per_cell == rule_vpc ? "*" : " ", voxels, t_features, c_features,
              t_sdf, c_sdf, t_domain, c_domain, base_rss, peak_rss_mb());
  std::fflush(stdout);
  _exit(0);
}

int rule_sweep(const std::vector<int>& cells_along) {
  std::printf("tori R30 r10; band (band_cells + gap_cells) cells; * = the pipeline's choice; s = wall/cpu seconds\n");
  std::printf("%8s %6s %7s %5s %9s %14s %14s %14s %7s %7s\n", "tris", "cells", "cell", "vpc", "voxels",
              "features s", "SDF alone s", "domain s", "MB in", "MB peak");
  for (const auto& [major, minor] : std::vector<std::pair<int, int>>{{250, 200}, {400, 250}, {500, 500}, {1000, 500}})
    for (int c : cells_along)
      for (double vpc : {4.0, 2.0}) rule_row(major, minor, c, vpc);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--rule") {
    std::vector<int> cells;
    for (int i = 2; i < argc; ++i) cells.push_back(std::atoi(argv[i]));
    if (cells.empty()) cells = {24, 80};
    return rule_sweep(cells);
  }
  if (argc > 1 && std::string(argv[1]) == "--models")
    return sweep_models(argc > 2 ? argv[2] : std::string(HEXFORGE_SHARED_DIR) + "/bench/models");
  const int major = argc > 2 ? std::atoi(argv[1]) : 1000;
  const int minor = argc > 2 ? std::atoi(argv[2]) : 500;
  std::printf("hexforge bench: distance field and closest points (%u hardware threads)\n\n",
              std::thread::hardware_concurrency());
  {
    // A 80 x 60 x 20 plate with a 72-segment through hole: flat patches, straight and round curves.
    std::vector<hf::shapes::Point2> hole;
    for (int i = 0; i < 72; ++i)
      hole.push_back({40 + 15 * std::cos(2 * M_PI * i / 72), 30 + 15 * std::sin(2 * M_PI * i / 72)});
    hf::SurfaceMesh plate = hf::shapes::extrusion({{0, 0}, {80, 0}, {80, 60}, {0, 60}}, {hole}, 0.0, 20.0);
    bench("plate with hole", plate, 1.0, 3.0);
  }
  auto t0 = Clock::now();
  hf::SurfaceMesh torus = hf::shapes::torus({0, 0, 0}, 30.0, 10.0, major, minor);
  row("generate torus", seconds_since(t0));
  bench("torus R30 r10", torus, 1.0, 3.0);
  bench("torus R30 r10", torus, 1.0, 1.5);
  std::printf("peak RSS: %.0f MiB\n", peak_rss_mb());
  return 0;
}
