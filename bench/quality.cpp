// Quality / fidelity / mesh I/O benchmark on a jittered n^3 block (deterministic jitter).
// Usage: bench_quality [n=40] [out_dir=""]: with out_dir the meshes stay there (for hexcheck).
// Prints time per step, file sizes and the peak resident memory.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "geometry/shapes.hpp"
#include "src/fidelity.hpp"
#include "src/mesh_io.hpp"
#include "src/quality.hpp"
#include "tests/support/grid_mesh.hpp"

namespace {

double peak_rss_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  return 0.0;
}

template <class F>
double time_ms(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hf;
  const int n = argc > 1 ? std::atoi(argv[1]) : 40;
  const bool keep = argc > 2;
  const std::filesystem::path dir =
      keep ? std::filesystem::path(argv[2]) : std::filesystem::temp_directory_path() / "hexforge_bench_quality";
  std::filesystem::create_directories(dir);

  HexMesh m = test::block_mesh(n, n, n, 1.0);
  std::mt19937_64 rng(7);
  for (Vec3& p : m.positions)
    for (int a = 0; a < 3; ++a)
      if (p[a] > 0 && p[a] < n) p[a] += (static_cast<double>(rng() >> 11) * 0x1.0p-53 - 0.5) * 0.5;
  std::printf("block %d^3: %d hexes, %d nodes\n", n, m.hex_count(), m.node_count());

  QualitySummary q;
  std::printf("%-28s %10.1f ms\n", "summarize_quality", time_ms([&] { q = summarize_quality(m); }));
  for (QualityMetric metric : kAllQualityMetrics) {
    const MetricStats& s = q.stats(metric);
    std::printf("  %-16s min %.6f  p01 %.6f  mean %.6f  max %.6f  undefined %d\n", quality_metric_name(metric), s.min,
                s.p01, s.mean, s.max, s.undefined_count);
  }
  std::printf("  non-positive scaled Jacobian: %d; scaled Jacobian bins (<0, 0.2, 0.4, 0.6, 0.8, >=0.8):",
              q.nonpositive_scaled_jacobian);
  for (int c : q.scaled_jacobian.bin_counts) std::printf(" %d", c);
  std::printf("\n");

  for (const char* ext : {"vtu", "msh", "inp", "k", "exo"}) {
    const std::string path = (dir / (std::string("block.") + ext)).string();
    if (!mesh_format_available(mesh_format_from_path(path))) continue;
    const double ms = time_ms([&] { write_mesh(path, m); });
    std::printf("%-28s %10.1f ms  %8.1f MB\n", (std::string("write ") + ext).c_str(), ms,
                std::filesystem::file_size(path) / 1e6);
  }
  for (const char* ext : {"vtu", "inp"}) {
    const std::string path = (dir / (std::string("block.") + ext)).string();
    HexMesh r;
    const double ms = time_ms([&] { r = read_hex_mesh(path); });
    std::printf("%-28s %10.1f ms  (%d hexes)\n", (std::string("read ") + ext).c_str(), ms, r.hex_count());
  }
  SurfaceMesh boundary;
  const double boundary_ms = time_ms([&] { boundary = hex_mesh_boundary_surface(m); });
  std::printf("%-28s %10.1f ms  (%zu triangles)\n", "hex_mesh_boundary_surface", boundary_ms,
              boundary.triangles.size());

  // Against the block's own box, then against a sphere through the block's face centres.
  const SurfaceMesh box = shapes::box(Vec3::Zero(), Vec3::Constant(n));
  const SurfaceMesh sphere = shapes::sphere(Vec3::Constant(0.5 * n), 0.5 * n, 4);
  for (const auto& [name, surface] : {std::pair<const char*, const SurfaceMesh*>{"box", &box}, {"sphere", &sphere}}) {
    FidelityReport f;
    const double ms = time_ms([&] { f = measure_fidelity(m, *surface, {}, {}); });
    std::printf("%-28s %10.1f ms  hausdorff %.6g (rel %.6g)  one-sided max %.6g / %.6g  means %.6g / %.6g  "
                "volume diff %.6g\n",
                (std::string("measure_fidelity vs ") + name).c_str(), ms, f.hausdorff, f.hausdorff_relative,
                f.mesh_to_surface_max, f.surface_to_mesh_max, f.mesh_to_surface_mean, f.surface_to_mesh_mean,
                f.volume_difference_relative);
  }
  if (keep) {  // the sphere as OFF, for hexcheck --surface
    std::ofstream off(dir / "sphere.off");
    off.precision(17);
    off << "OFF\n" << sphere.vertices.size() << ' ' << sphere.triangles.size() << " 0\n";
    for (const Vec3& v : sphere.vertices) off << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const Triangle& t : sphere.triangles) off << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  }
  std::printf("peak resident memory %.1f MB\n", peak_rss_mb());
  if (!keep) std::filesystem::remove_all(dir);
  return 0;
}
