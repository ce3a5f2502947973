// Noise-curve filter benchmark: per model, the characteristic curves find_features gives with the
// filter off (the 35 degree rule alone) and on (the default), how many were dropped, the longest and
// the total dropped length. The numbers of bench/results/noise_curves.md come from here.
//
//   bench_noise_curves [--models DIR] [--dump FILE] [--rough-ratio R] [--clean-ratio C]
//                      [--isolated-length L] [--closed-edges N] [--rounds N] [model...]
//
// model: file names under DIR (default HEXFORGE_SHARED_DIR/bench/models); all of the table's models when
// none is given. --dump FILE: one CSV row per curve of the unfiltered graph with what the filter looks
// at (length, dihedral angles along it, its ends, the roughness around it), for choosing thresholds;
// with HF_DUMP_AFTER set, of the filtered graph instead. The other flags override FeatureOptions'
// noise thresholds (for the sensitivity table).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "geometry/features.hpp"
#include "geometry/surface_check.hpp"
#include "src/common/errors.hpp"
#include "src/pipeline/pipeline.hpp"

namespace {

const std::vector<std::string> kDefaultModels = {
    "avax_Bunny.off",  "igl_bunny.off",       "vhacd_horse.off",   "cgal_elephant.off",
    "vhacd_feline.off", "avax_Kitten.off",    "avax_botijo.off",   "avax_dancer_25k.off",
    "cgal_part.off",   "cgal_anchor.off",     "tetg_gear.stl",     "cgal_cross.off",
    "nop_cuboid_torus_with_step.stl", "tri_plate_holes.STL", "sort_flywheel.stl", "jig_bracket-3.stl"};

double angle_degrees(const hf::Vec3& a, const hf::Vec3& b) {
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI;
}

// Per-curve measurements of an unfiltered graph, recomputed here from the surface (throwaway: the
// filter's own numbers live in features.cpp).
void dump_curves(const std::string& model, const hf::SurfaceMesh& s, const hf::FeatureGraph& g,
                 const hf::FeatureGraph& filtered, std::FILE* out) {
  std::map<std::pair<int, int>, char> kept_edges;  // sharp edges of the filtered graph
  for (const auto& c : filtered.curves)
    for (size_t i = 0; i + 1 < c.vertices.size() + (c.closed ? 1 : 0); ++i) {
      int a = c.vertices[i], b = c.vertices[(i + 1) % c.vertices.size()];
      kept_edges[{std::min(a, b), std::max(a, b)}] = 1;
    }
  const int nt = static_cast<int>(s.triangles.size());
  std::map<std::pair<int, int>, std::vector<int>> edge_tris;
  std::vector<hf::Vec3> n(nt);
  for (int t = 0; t < nt; ++t) {
    const auto& tr = s.triangles[t];
    n[t] = (s.vertices[tr[1]] - s.vertices[tr[0]]).cross(s.vertices[tr[2]] - s.vertices[tr[0]]).normalized();
    for (int k = 0; k < 3; ++k) {
      int a = tr[k], b = tr[(k + 1) % 3];
      edge_tris[{std::min(a, b), std::max(a, b)}].push_back(t);
    }
  }
  std::vector<double> lengths;
  for (const auto& [e, ts] : edge_tris) lengths.push_back((s.vertices[e.first] - s.vertices[e.second]).norm());
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  const double median_edge = lengths[lengths.size() / 2];
  const double diag = hf::bounding_box(s).diagonal();
  auto dihedral = [&](int a, int b) {
    const auto& ts = edge_tris.at({std::min(a, b), std::max(a, b)});
    return ts.size() == 2 ? angle_degrees(n[ts[0]], n[ts[1]]) : 180.0;
  };
  std::map<std::pair<int, int>, char> sharp;
  for (const auto& c : g.curves) {
    const size_t m = c.vertices.size();
    for (size_t i = 0; i + 1 < m + (c.closed ? 1 : 0); ++i) {
      int a = c.vertices[i], b = c.vertices[(i + 1) % m];
      sharp[{std::min(a, b), std::max(a, b)}] = 1;
    }
  }
  for (size_t ci = 0; ci < g.curves.size(); ++ci) {
    const auto& c = g.curves[ci];
    const size_t m = c.vertices.size();
    double length = 0, wsum = 0, amin = 180, amax = 0, rough = 0, rough_sum = 0;
    int edges = 0, rough_n = 0;
    double wsum2 = 0;
    for (size_t i = 0; i + 1 < m + (c.closed ? 1 : 0); ++i) {
      int a = c.vertices[i], b = c.vertices[(i + 1) % m];
      double l = (s.vertices[a] - s.vertices[b]).norm(), th = dihedral(a, b);
      length += l;
      wsum += l * th;
      wsum2 += l * th * th;
      amin = std::min(amin, th);
      amax = std::max(amax, th);
      ++edges;
      // Roughness: the largest dihedral of the smooth edges of the triangles beside this edge.
      for (int t : edge_tris.at({std::min(a, b), std::max(a, b)}))
        for (int k = 0; k < 3; ++k) {
          int p = s.triangles[t][k], q = s.triangles[t][(k + 1) % 3];
          std::pair<int, int> key{std::min(p, q), std::max(p, q)};
          if (sharp.count(key)) continue;
          rough = std::max(rough, dihedral(p, q));
          rough_sum += dihedral(p, q);
          ++rough_n;
        }
    }
    const int first_a = c.vertices[0], first_b = c.vertices[1 % m];
    const int kept = kept_edges.count({std::min(first_a, first_b), std::max(first_a, first_b)}) ? 1 : 0;
    int junction_ends = c.closed ? 0 : (c.start_junction >= 0) + (c.end_junction >= 0);
    std::fprintf(out, "%s,%zu,%d,%.6g,%.4g,%.4g,%d,%d,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%d\n", model.c_str(), ci, edges, length,
                 length / median_edge, 100.0 * length / diag, c.closed ? 1 : 0, junction_ends, wsum / length, amin,
                 amax, rough_n ? rough : 0.0, rough_n ? rough_sum / rough_n : 0.0,
                 std::sqrt(std::max(0.0, wsum2 / length - (wsum / length) * (wsum / length))), kept);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = std::string(HEXFORGE_SHARED_DIR) + "/bench/models";
  std::string dump;
  std::vector<std::string> models;
  hf::FeatureOptions filter;  // the defaults unless a flag below says otherwise
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--rough-ratio" && i + 1 < argc)
      filter.noise_rough_roughness_ratio = std::atof(argv[++i]);
    else if (a == "--clean-ratio" && i + 1 < argc)
      filter.noise_clean_roughness_ratio = std::atof(argv[++i]);
    else if (a == "--isolated-length" && i + 1 < argc)
      filter.noise_isolated_min_length_relative = std::atof(argv[++i]);
    else if (a == "--closed-edges" && i + 1 < argc)
      filter.noise_closed_min_edges = std::atoi(argv[++i]);
    else if (a == "--rounds" && i + 1 < argc)
      filter.noise_max_rounds = std::atoi(argv[++i]);
    else if (a == "--models" && i + 1 < argc)
      dir = argv[++i];
    else if (a == "--dump" && i + 1 < argc)
      dump = argv[++i];
    else
      models.push_back(a);
  }
  if (models.empty()) models = kDefaultModels;
  std::FILE* out = nullptr;
  if (!dump.empty()) {
    out = std::fopen(dump.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "cannot write %s\n", dump.c_str());
      return 1;
    }
    std::fprintf(out, "model,curve,edges,length,len_edges,len_pct_diag,closed,junction_ends,mean_deg,min_deg,"
                      "max_deg,rough_max_deg,rough_mean_deg,sd_deg,kept\n");
  }
  std::printf("| model | triangles | curves before | curves after | dropped | longest dropped (%% diag) | "
              "longest dropped (median edges) | total dropped (%% diag) | rounds | ms |\n");
  std::printf("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  for (const std::string& name : models) {
    try {
      hf::SurfaceMesh s = hf::load_domain_surface(dir + "/" + name, {});
      hf::check_surface(s, {});  // as the pipeline: fixes an inward orientation
      hf::FeatureOptions keep;
      keep.drop_noise_curves = false;
      hf::FeatureGraph before = hf::find_features(s, keep);
      auto t0 = std::chrono::steady_clock::now();
      hf::FeatureReport rep;
      hf::FeatureGraph after = hf::find_features(s, filter, &rep);
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (out) dump_curves(name, s, std::getenv("HF_DUMP_AFTER") ? after : before, after, out);
      const double diag = hf::bounding_box(s).diagonal();
      std::printf("| %s | %zu | %zu | %zu | %d | %.3g | %.3g | %.3g | %d | %.0f |\n", name.c_str(), s.triangles.size(),
                  before.curves.size(), after.curves.size(), rep.noise_curves_dropped,
                  100.0 * rep.noise_longest_world / diag, rep.noise_longest_world / rep.median_edge_length_world,
                  100.0 * rep.noise_total_length_world / diag, rep.noise_rounds, ms);
    } catch (const std::exception& e) {
      std::printf("| %s | error: %s |\n", name.c_str(), e.what());
    }
  }
  if (out) std::fclose(out);
  return 0;
}
