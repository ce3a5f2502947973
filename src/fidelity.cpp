#include "src/fidelity.hpp"

#include <algorithm>
#include <map>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "geometry/triangle_index.hpp"
#include "src/common/errors.hpp"
#include "src/mesh_io.hpp"
#include "src/quality.hpp"

namespace hf {
namespace {

// Uniform double in [0, 1) from the top 53 bits: the same numbers on every standard library
// (std::uniform_real_distribution is not specified bit for bit).
double unit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

struct Samples {
  std::vector<Vec3> random;    // area-weighted
  std::vector<int> random_triangle;  // triangle of each random sample
  std::vector<Vec3> vertices;  // every vertex used by a triangle
};

Samples sample_surface(const SurfaceMesh& s, int count, std::uint64_t seed) {
  Samples out;
  std::vector<double> cumulative;
  cumulative.reserve(s.triangles.size());
  double total = 0.0;
  for (const Triangle& t : s.triangles) {
    total += 0.5 * (s.vertices[t[1]] - s.vertices[t[0]]).cross(s.vertices[t[2]] - s.vertices[t[0]]).norm();
    cumulative.push_back(total);
  }
  std::vector<char> used(s.vertices.size(), 0);
  for (const Triangle& t : s.triangles)
    for (int v : t) used[v] = 1;
  for (std::size_t v = 0; v < s.vertices.size(); ++v)
    if (used[v]) out.vertices.push_back(s.vertices[v]);
  if (total <= 0.0) return out;
  std::mt19937_64 rng(seed);
  out.random.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const double pick = unit(rng) * total;
    const std::size_t k = std::min<std::size_t>(
        std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin(), s.triangles.size() - 1);
    const Triangle& t = s.triangles[k];
    // Uniform on the triangle: sqrt warp of the first coordinate.
    const double r1 = std::sqrt(unit(rng)), r2 = unit(rng);
    out.random.push_back((1 - r1) * s.vertices[t[0]] + r1 * (1 - r2) * s.vertices[t[1]] +
                         r1 * r2 * s.vertices[t[2]]);
    out.random_triangle.push_back(static_cast<int>(k));
  }
  return out;
}

// Pattern search in barycentric coordinates of triangle t, starting at p, for the point of the
// triangle farthest from `to`: random samples underestimate a maximum, this pins it down.
double refine_max(const SurfaceMesh& s, int t, const Vec3& p, const TriangleIndex& to) {
  const Vec3& a = s.vertices[s.triangles[t][0]];
  const Vec3& b = s.vertices[s.triangles[t][1]];
  const Vec3& c = s.vertices[s.triangles[t][2]];
  // Barycentric (u, v) of p: p = a + u (b - a) + v (c - a), by least squares.
  Eigen::Matrix<double, 3, 2> e;
  e.col(0) = b - a;
  e.col(1) = c - a;
  Eigen::Vector2d uv = (e.transpose() * e).ldlt().solve(e.transpose() * (p - a));
  auto clamp_uv = [](Eigen::Vector2d x) {
    x = x.cwiseMax(0.0);
    const double sum = x.sum();
    return sum > 1.0 ? Eigen::Vector2d(x / sum) : x;
  };
  uv = clamp_uv(uv);
  double best = to.distance(a + e * uv);
  const Eigen::Vector2d dirs[6] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, -1}, {-1, 1}};
  for (double step = 0.125; step > 1e-9; step *= 0.5) {
    for (bool improved = true; improved;) {
      improved = false;
      for (const Eigen::Vector2d& d : dirs) {
        const Eigen::Vector2d q = clamp_uv(uv + step * d);
        const double dq = to.distance(a + e * q);
        if (dq > best) best = dq, uv = q, improved = true;
      }
    }
  }
  return best;
}

struct OneSided {
  double max = 0.0;
  double mean = 0.0;
  int samples = 0;
};

constexpr int kRefinedSamples = 32;

OneSided one_sided(const SurfaceMesh& from_surface, const Samples& from, const TriangleIndex& to) {
  OneSided r;
  double sum = 0.0;
  std::vector<std::pair<double, int>> ranked;
  ranked.reserve(from.random.size());
  for (std::size_t i = 0; i < from.random.size(); ++i) {
    const double d = to.distance(from.random[i]);
    r.max = std::max(r.max, d);
    sum += d;
    ranked.emplace_back(-d, static_cast<int>(i));
  }
  for (const Vec3& p : from.vertices) r.max = std::max(r.max, to.distance(p));
  const std::size_t top = std::min<std::size_t>(kRefinedSamples, ranked.size());
  std::partial_sort(ranked.begin(), ranked.begin() + top, ranked.end());  // ties: smaller index first
  for (std::size_t k = 0; k < top; ++k) {
    const int i = ranked[k].second;
    r.max = std::max(r.max, refine_max(from_surface, from.random_triangle[i], from.random[i], to));
  }
  r.mean = from.random.empty() ? 0.0 : sum / static_cast<double>(from.random.size());
  r.samples = static_cast<int>(from.random.size() + from.vertices.size());
  return r;
}

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

double point_polyline_distance(const Vec3& p, const std::vector<Vec3>& b, bool closed) {
  if (b.size() == 1) return (p - b[0]).norm();
  double best = std::numeric_limits<double>::infinity();
  const std::size_t segments = closed ? b.size() : b.size() - 1;
  for (std::size_t i = 0; i < segments; ++i) best = std::min(best, point_segment_distance(p, b[i], b[(i + 1) % b.size()]));
  return best;
}

}  // namespace

double enclosed_volume(const SurfaceMesh& surface) {
  double v = 0.0;
  for (const Triangle& t : surface.triangles)
    v += surface.vertices[t[0]].dot(surface.vertices[t[1]].cross(surface.vertices[t[2]]));
  return v / 6.0;
}

double polyline_max_distance(const std::vector<Vec3>& a, bool a_closed, const std::vector<Vec3>& b, bool b_closed,
                             double spacing) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::infinity();
  if (!(spacing > 0.0)) throw OptionError("spacing", "must be > 0");
  double worst = 0.0;
  for (const Vec3& p : a) worst = std::max(worst, point_polyline_distance(p, b, b_closed));
  const std::size_t segments = a.size() == 1 ? 0 : (a_closed ? a.size() : a.size() - 1);
  std::vector<double> f;
  for (std::size_t i = 0; i < segments; ++i) {
    const Vec3& p0 = a[i];
    const Vec3& p1 = a[(i + 1) % a.size()];
    const auto at = [&](double t) { return point_polyline_distance((1 - t) * p0 + t * p1, b, b_closed); };
    const int n = static_cast<int>(std::min(1e6, std::max(1.0, std::ceil((p1 - p0).norm() / spacing))));
    f.resize(n + 1);
    for (int k = 0; k <= n; ++k) f[k] = at(static_cast<double>(k) / n);
    // The distance is 1-Lipschitz along the segment: a local maximum of the samples brackets a
    // local maximum of the function, which golden-section search pins down.
    for (int k = 1; k < n; ++k) {
      if (f[k] < f[k - 1] || f[k] < f[k + 1]) continue;
      double lo = static_cast<double>(k - 1) / n, hi = static_cast<double>(k + 1) / n;
      const double g = 0.5 * (std::sqrt(5.0) - 1.0);
      double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1 = at(x1), f2 = at(x2);
      for (int it = 0; it < 60 && hi - lo > 1e-15; ++it) {
        if (f1 < f2) {
          lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo), f2 = at(x2);
        } else {
          hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo), f1 = at(x1);
        }
      }
      worst = std::max({worst, f[k], f1, f2});
    }
    worst = std::max(worst, f[n]);
  }
  return worst;
}

FidelityReport measure_fidelity(const HexMesh& mesh, const SurfaceMesh& surface, const FeatureGraph& features,
                                const std::vector<CharacteristicPath>& paths, const FidelityOptions& options) {
  if (options.surface_samples < 0)
    throw OptionError("surface_samples", "must be >= 0, got " + std::to_string(options.surface_samples));
  if (!(options.curve_sample_spacing_relative > 0.0))
    throw OptionError("curve_sample_spacing_relative",
                      "must be > 0, got " + std::to_string(options.curve_sample_spacing_relative));
  if (surface.triangles.empty()) throw InputError(surface.source, "the input surface has no triangles");
  const SurfaceMesh boundary = hex_mesh_boundary_surface(mesh);
  if (boundary.triangles.empty()) throw InputError("", "the hex mesh has no boundary faces (no hexes?)");

  FidelityReport r;
  r.bbox_diagonal = bounding_box(surface).diagonal();
  const double scale = r.bbox_diagonal > 0.0 ? 1.0 / r.bbox_diagonal : 0.0;
  {
    const TriangleIndex surface_index(surface);
    const TriangleIndex boundary_index(boundary);
    // Different seeds per side so the two sample sets are independent.
    const OneSided m2s =
        one_sided(boundary, sample_surface(boundary, options.surface_samples, options.seed), surface_index);
    const OneSided s2m = one_sided(
        surface, sample_surface(surface, options.surface_samples, options.seed ^ 0x9e3779b97f4a7c15ull), boundary_index);
    r.mesh_samples = m2s.samples;
    r.surface_samples = s2m.samples;
    r.mesh_to_surface_max = m2s.max;
    r.mesh_to_surface_mean = m2s.mean;
    r.surface_to_mesh_max = s2m.max;
    r.surface_to_mesh_mean = s2m.mean;
  }
  r.hausdorff = std::max(r.mesh_to_surface_max, r.surface_to_mesh_max);
  r.hausdorff_relative = r.hausdorff * scale;
  r.mean_distance = 0.5 * (r.mesh_to_surface_mean + r.surface_to_mesh_mean);
  r.mean_distance_relative = r.mean_distance * scale;

  for (int h = 0; h < mesh.hex_count(); ++h) r.mesh_volume += hex_volume(hex_corners(mesh, h));
  {
    // An open surface encloses no volume: no difference to report (NaN, "open" in the text).
    std::map<std::pair<int, int>, int> edge_uses;
    for (const Triangle& t : surface.triangles)
      for (int k = 0; k < 3; ++k) ++edge_uses[{std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3])}];
    for (const auto& [edge, uses] : edge_uses) r.surface_closed = r.surface_closed && uses == 2;
  }
  r.surface_volume = r.surface_closed ? enclosed_volume(surface) : std::numeric_limits<double>::quiet_NaN();
  r.volume_difference_relative =
      !r.surface_closed ? std::numeric_limits<double>::quiet_NaN()
      : r.surface_volume != 0.0 ? (r.mesh_volume - r.surface_volume) / std::abs(r.surface_volume) : 0.0;

  std::vector<const CharacteristicPath*> path_of(features.curves.size(), nullptr);
  for (const CharacteristicPath& p : paths) {
    if (p.curve < 0 || p.curve >= static_cast<int>(features.curves.size()))
      throw InvariantError("characteristic path names curve " + std::to_string(p.curve) + " of " +
                           std::to_string(features.curves.size()));
    for (int v : p.nodes)
      if (v < 0 || v >= mesh.node_count())
        throw InvariantError("characteristic path of curve " + std::to_string(p.curve) + " names node " +
                             std::to_string(v) + " of " + std::to_string(mesh.node_count()));
    path_of[p.curve] = &p;
  }
  for (std::size_t c = 0; c < features.curves.size(); ++c) {
    const CharacteristicCurve& curve = features.curves[c];
    CurveFidelity f;
    f.curve = static_cast<int>(c);
    const CharacteristicPath* p = path_of[c];
    if (p == nullptr || p->nodes.empty()) {
      ++r.curves_without_path;
      r.curves.push_back(f);
      continue;
    }
    f.has_path = true;
    std::vector<Vec3> a, b;
    for (int v : curve.vertices) {
      if (v < 0 || v >= static_cast<int>(surface.vertices.size()))
        throw InvariantError("characteristic curve " + std::to_string(c) + " names surface vertex " +
                             std::to_string(v) + " of " + std::to_string(surface.vertices.size()));
      a.push_back(surface.vertices[v]);
    }
    for (int v : p->nodes) b.push_back(mesh.positions[v]);
    const double k = options.curve_sample_spacing_relative * (r.bbox_diagonal > 0.0 ? r.bbox_diagonal : 1.0);
    f.curve_to_path_max = polyline_max_distance(a, curve.closed, b, p->closed, k);
    f.path_to_curve_max = polyline_max_distance(b, p->closed, a, curve.closed, k);
    f.max_distance = std::max(f.curve_to_path_max, f.path_to_curve_max);
    f.max_distance_relative = f.max_distance * scale;
    r.curve_max_distance_relative = std::max(r.curve_max_distance_relative, f.max_distance_relative);
    r.curves.push_back(f);
  }
  return r;
}

}  // namespace hf
