// Surface stage benchmark: a ~1M-triangle closed torus written as binary STL, then read, checked
// without and with the self-intersection test, then the rest of the boundary description as the
// pipeline runs it: find_features and make_surface_domain (distance field + trees) with the pipeline's
// cell size, voxel rule and band. Prints wall and CPU times and peak RSS.
// Usage: bench_surface_stage [major_segments minor_segments [cells_along [voxels_per_cell]]]
//   default 1000 500 (1,000,000 triangles), the pipeline's default grid (0) and voxel rule (0).
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "geometry/features.hpp"
#include "geometry/surface_check.hpp"
#include "geometry/surface_domain.hpp"
#include "geometry/surface_io.hpp"
#include "src/pipeline/pipeline.hpp"

namespace {

// Torus about z, outward-oriented, 2 * nu * nv triangles.
hf::SurfaceMesh torus(double R, double r, int nu, int nv) {
  hf::SurfaceMesh s;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      s.vertices.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return s;
}

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // Linux reports kilobytes
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// User + system CPU seconds of the process: on a loaded machine this is steadier than wall time.
double cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

}  // namespace

int main(int argc, char** argv) {
  int nu = argc > 2 ? std::atoi(argv[1]) : 1000;
  int nv = argc > 2 ? std::atoi(argv[2]) : 500;
  hf::PipelineOptions options;
  options.grid.cells_along_longest = argc > 3 ? std::atoi(argv[3]) : 0;
  options.voxels_per_cell = argc > 4 ? std::atof(argv[4]) : 0.0;
  const std::string path =
      (std::filesystem::temp_directory_path() / ("hexforge_bench_torus_" + std::to_string(::getpid()) + ".stl")).string();
  {
    hf::SurfaceMesh t = torus(10.0, 3.0, nu, nv);
    hf::write_surface(path, t);
  }
  std::printf("surface stage benchmark: torus %d x %d, %d triangles, file %s (%.1f MB)\n", nu, nv, 2 * nu * nv,
              path.c_str(), std::filesystem::file_size(path) / 1e6);

  auto t0 = Clock::now();
  double c0 = cpu_seconds();
  hf::SurfaceMesh s = hf::read_surface(path);
  double t_read = seconds_since(t0), c_read = cpu_seconds() - c0;

  hf::CheckOptions fast;
  fast.self_intersections = false;
  t0 = Clock::now();
  c0 = cpu_seconds();
  hf::SurfaceReport r1 = hf::check_surface(s, fast);
  double t_check = seconds_since(t0), c_check = cpu_seconds() - c0;

  t0 = Clock::now();
  c0 = cpu_seconds();
  hf::SurfaceReport r2 = hf::check_surface(s);
  double t_check_si = seconds_since(t0), c_check_si = cpu_seconds() - c0;

  t0 = Clock::now();
  c0 = cpu_seconds();
  const hf::FeatureGraph g = hf::find_features(s, options.features);
  double t_features = seconds_since(t0), c_features = cpu_seconds() - c0;

  // As run_pipeline sets up the domain.
  const double h = hf::resolve_cell_size(options.grid, bounding_box(s));
  const double vpc = hf::distance_field_voxels_per_cell(options, s, h);
  const hf::DomainOptions dopt{h / vpc, (options.band_cells + options.grid.gap_cells) * h};
  t0 = Clock::now();
  c0 = cpu_seconds();
  const auto domain = hf::make_surface_domain(s, g, dopt);
  double t_domain = seconds_since(t0), c_domain = cpu_seconds() - c0;

  std::filesystem::remove(path);
  std::printf("cell %.4g (%s), %g voxels per cell (%s), band %.4g\n", h,
              options.grid.cells_along_longest > 0 ? "given cells along" : "pipeline default", vpc,
              options.voxels_per_cell > 0 ? "given" : "pipeline rule", dopt.band_width_world);
  std::printf("%-40s %10s %10s\n", "step", "wall s", "cpu s");
  std::printf("%-40s %10.3f %10.3f\n", "read binary STL (exact weld)", t_read, c_read);
  std::printf("%-40s %10.3f %10.3f\n", "check, no self-intersections", t_check, c_check);
  std::printf("%-40s %10.3f %10.3f\n", "check, with self-intersections", t_check_si, c_check_si);
  std::printf("%-40s %10.3f %10.3f\n", "read + full check", t_read + t_check_si, c_read + c_check_si);
  std::printf("%-40s %10.3f %10.3f  %zu curves, %d patches\n", "find_features", t_features, c_features, g.curves.size(),
              g.patch_count);
  std::printf("%-40s %10.3f %10.3f\n", "make_surface_domain (SDF + trees)", t_domain, c_domain);
  std::printf("%-40s %10.3f %10.3f\n", "stage total (read, full check, features, domain)",
              t_read + t_check_si + t_features + t_domain, c_read + c_check_si + c_features + c_domain);
  std::printf("vertices %zu, triangles %zu, ok %s, shells %zu, genus sum %d, self-intersections %zu\n",
              s.vertices.size(), s.triangles.size(), r2.ok() ? "yes" : "no", r2.topology.shells.size(),
              r2.topology.genus_sum, r2.count(hf::DefectKind::self_intersections));
  std::printf("peak RSS %.0f MB\n", peak_rss_mb());
  return r1.ok() && r2.ok() ? 0 : 1;
}
