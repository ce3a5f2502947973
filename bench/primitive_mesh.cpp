// Primitive mesh and characteristic-path benchmark: grid classification, repair, topology, hex
// building and path selection times, and the memory each stage adds, at given grid sizes.
// Usage: bench_primitive_mesh [shape=crankshaft|box|cylinder] [grid cells ...=100000 1000000]
//                             [--voxel-cells=0.25] [--threads=0]
// Each size runs in a forked child so that its peak memory is its own. Memory per cell is the peak
// resident memory during the stage minus the resident memory before it, over the grid cells.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "geometry/features.hpp"
#include "geometry/shapes.hpp"
#include "geometry/surface_domain.hpp"
#include "src/characteristic_paths.hpp"
#include "src/common/errors.hpp"
#include "src/primitive_mesh.hpp"

namespace {

double status_mb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(key);
  while (std::getline(in, line))
    if (line.compare(0, n, key) == 0) return std::atof(line.c_str() + n) / 1024.0;
  return 0.0;
}

// Linux: writing 5 to clear_refs resets VmHWM to the current resident size.
void reset_peak() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

hf::SurfaceMesh make_shape(const std::string& name) {
  if (name == "crankshaft") return hf::shapes::crankshaft_quarter();
  if (name == "box") return hf::shapes::box(hf::Vec3(0, 0, 0), hf::Vec3(100, 60, 40));
  if (name == "cylinder") return hf::shapes::cylinder(hf::Vec3(0, 0, 0), hf::Vec3(0, 0, 80), 30.0, 96);
  std::fprintf(stderr, "unknown shape '%s' (valid: crankshaft, box, cylinder)\n", name.c_str());
  std::exit(2);
}

int run_case(const std::string& shape, long cells, double voxel_cells, int threads) {
  using namespace hf;
  const SurfaceMesh surface = make_shape(shape);
  auto t0 = std::chrono::steady_clock::now();
  const FeatureGraph features = find_features(surface);
  const double t_features = seconds_since(t0);
  GridOptions grid;
  grid.target_hex_count = cells;
  grid.thread_count = threads;
  const double h = resolve_cell_size(grid, bounding_box(surface));
  DomainOptions dopt;
  dopt.voxel_size_world = voxel_cells * h;
  dopt.band_width_world = 3.0 * h;
  t0 = std::chrono::steady_clock::now();
  const std::unique_ptr<Domain> domain = make_surface_domain(surface, features, dopt);
  const double t_domain = seconds_since(t0);

  reset_peak();
  const double rss0 = status_mb("VmRSS:");
  t0 = std::chrono::steady_clock::now();
  PrimitiveMesh p;
  try {
    p = build_primitive_mesh(*domain, {1, 0, 0}, grid);
  } catch (const Error& e) {
    std::printf("%-10s %9ld  failed: %s\n", shape.c_str(), cells, e.what());
    return 1;
  }
  const double t_primitive = seconds_since(t0);
  const double peak1 = status_mb("VmHWM:");

  reset_peak();
  const double rss1 = status_mb("VmRSS:");
  t0 = std::chrono::steady_clock::now();
  const CharacteristicNodes c = select_characteristic_nodes(p.mesh, *domain, surface, features);
  const double t_paths = seconds_since(t0);
  const double peak2 = status_mb("VmHWM:");

  const auto& r = p.report;
  double worst = 0.0;
  for (const auto& cr : c.report.curves)
    worst = std::max(worst, std::max(cr.hausdorff_path_to_curve_world, cr.hausdorff_curve_to_path_world));
  const double mb = 1024.0 * 1024.0;
  std::printf("%-10s %9ld %9ld %8ld %8.4f | %6.2f %6.2f | %6.2f %6.2f %6.2f %6.2f %6.2f %6.0f | %6.2f %6.0f %4zu %3zu %5.2f\n",
              shape.c_str(), cells, r.cells_total, r.cells_kept, h, t_features, t_domain, r.classify_seconds,
              r.repair_seconds, r.topology_seconds, r.mesh_seconds, t_primitive, (peak1 - rss0) * mb / r.cells_total,
              t_paths, (peak2 - rss1) * mb / r.cells_total, c.paths.size(), c.report.failures.size(), worst / h);
  std::printf("%-10s %9s   exact tests %ld of %ld, repairs +%ld -%ld in %d rounds, specks %d, threads %d\n", "", "",
              r.cells_tested_exactly, r.cells_total, r.repair_cells_added, r.repair_cells_removed, r.repair_rounds,
              r.specks_dropped, threads);
  for (const auto& f : c.report.failures) std::printf("%-10s %9s   path failure: %s\n", "", "", f.message.c_str());
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string shape = "crankshaft";
  std::vector<long> sizes;
  double voxel_cells = 0.25;
  int threads = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--voxel-cells=", 0) == 0) {
      voxel_cells = std::atof(a.c_str() + 14);
    } else if (a.rfind("--threads=", 0) == 0) {
      threads = std::atoi(a.c_str() + 10);
    } else if (!a.empty() && (a[0] < '0' || a[0] > '9')) {
      shape = a;
    } else {
      sizes.push_back(std::atol(a.c_str()));
    }
  }
  if (sizes.empty()) sizes = {100000, 1000000};
  std::printf("distance field: voxel %.2f cells, band 3 cells; memory = peak added during the stage, bytes per grid cell\n",
              voxel_cells);
  std::printf("%-10s %9s %9s %8s %8s | %6s %6s | %6s %6s %6s %6s %6s %6s | %6s %6s %4s %3s %5s\n", "shape", "target",
              "cells", "kept", "h", "feat s", "dom s", "class", "repair", "topo", "mesh", "prim s", "B/cell", "path s",
              "B/cell", "crvs", "bad", "H/h");
  std::fflush(stdout);
  int status_all = 0;
  for (long cells : sizes) {
    const pid_t pid = fork();
    if (pid == 0) std::_Exit(run_case(shape, cells, voxel_cells, threads));
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) status_all = 1;
  }
  return status_all;
}
