// Procedural shapes: build time and triangle quality of every registered shape at its defaults,
// and of the crank shaft at finer facet counts. `bench_shapes` prints one table row per case.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "geometry/shapes.hpp"

namespace {

struct Quality {
  double min_angle_degrees = 180.0;
  int below_one_degree = 0;  // triangles whose smallest angle is under 1 degree
  double volume = 0.0;
};

Quality quality(const hf::SurfaceMesh& s) {
  Quality q;
  for (const auto& t : s.triangles) {
    double smallest = 180.0;
    for (int k = 0; k < 3; ++k) {
      const hf::Vec3 a = s.vertices[t[k]], b = s.vertices[t[(k + 1) % 3]], c = s.vertices[t[(k + 2) % 3]];
      const double cosine = std::clamp((b - a).normalized().dot((c - a).normalized()), -1.0, 1.0);
      smallest = std::min(smallest, std::acos(cosine) * 180.0 / 3.14159265358979323846);
    }
    q.min_angle_degrees = std::min(q.min_angle_degrees, smallest);
    if (smallest < 1.0) ++q.below_one_degree;
    q.volume += s.vertices[t[0]].dot(s.vertices[t[1]].cross(s.vertices[t[2]])) / 6.0;
  }
  return q;
}

void row(const std::string& name, const std::map<std::string, double>& params) {
  using clock = std::chrono::steady_clock;
  hf::SurfaceMesh s;
  double best_ms = 1e300;
  for (int run = 0; run < 3; ++run) {
    const auto t0 = clock::now();
    s = hf::shapes::generate_shape(name, params);
    best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(clock::now() - t0).count());
  }
  const Quality q = quality(s);
  std::string label = name;
  for (const auto& [k, v] : params) label += " " + k + "=" + std::to_string(static_cast<long long>(v));
  std::printf("%-34s %8zu %8zu %10.2f %9.3f %6d %14.6g\n", label.c_str(), s.vertices.size(), s.triangles.size(),
              best_ms, q.min_angle_degrees, q.below_one_degree, q.volume);
}

}  // namespace

int main() {
  std::printf("%-34s %8s %8s %10s %9s %6s %14s\n", "shape", "vertices", "tris", "best ms", "min ang", "<1deg",
              "volume");
  for (const auto& g : hf::shapes::shape_generators()) row(g.name, {});
  for (double segments : {144.0, 288.0}) row("crankshaft_quarter", {{"segments", segments}});
  row("sphere", {{"subdivisions", 6}});
  return 0;
}
