#pragma once
// Test stand-ins for the envelope stage: an analytic Domain for a prism (a simple polygon in the
// xy plane, counter-clockwise, extruded from z0 to z1: a box, an L-shaped block with a concave
// edge), and the characteristic-node labelling (roles and edge paths) of a block mesh whose
// boundary is such a prism, as the features stage would set it.
//
// Numbering (m polygon vertices):
//   patch    side k (edge k -> k+1) = k, top = m, bottom = m + 1
//   curve    vertical at vertex k = k, top edge k = m + k, bottom edge k = 2m + k
//   junction bottom vertex k = k, top vertex k = m + k
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "geometry/domain.hpp"
#include "src/hex_mesh.hpp"

namespace hf::test {

class EnvelopePrismDomain : public Domain {
 public:
  using Point2 = std::array<double, 2>;
  EnvelopePrismDomain(std::vector<Point2> polygon, double z0, double z1) : poly_(std::move(polygon)), z0_(z0), z1_(z1) {}
  // The axis-aligned box [lo, hi].
  static EnvelopePrismDomain box(const Vec3& lo, const Vec3& hi) {
    return EnvelopePrismDomain({{lo.x(), lo.y()}, {hi.x(), lo.y()}, {hi.x(), hi.y()}, {lo.x(), hi.y()}}, lo.z(), hi.z());
  }
  // L-shaped block: [0, 2a] x [0, a] united with [0, a] x [0, 2a], z in [0, a], grown by d on every side
  // (the concave corner moves to (a + d, a + d)).
  static EnvelopePrismDomain l_shape(double a, double d) {
    return EnvelopePrismDomain(
        {{-d, -d}, {2 * a + d, -d}, {2 * a + d, a + d}, {a + d, a + d}, {a + d, 2 * a + d}, {-d, 2 * a + d}}, -d, a + d);
  }

  int vertices() const { return static_cast<int>(poly_.size()); }
  // The two end points of curve c.
  std::array<Vec3, 2> curve_ends(int c) const {
    const int m = vertices(), k = c % m;
    const Point2 &p = poly_[k], &q = poly_[(k + 1) % m];
    if (c < m) return {Vec3(p[0], p[1], z0_), Vec3(p[0], p[1], z1_)};
    const double z = c < 2 * m ? z1_ : z0_;
    return {Vec3(p[0], p[1], z), Vec3(q[0], q[1], z)};
  }

  double signed_distance(const Vec3& p) const override {
    const double d = (closest_on_surface(p) - p).norm();
    return inside(p) ? -d : d;
  }
  double distance_error_world() const override { return 0.0; }
  double band_width_world() const override { return 1e30; }
  // Stand-in only (not used by the envelope stage): the box straddles the surface if its corners
  // disagree about inside, or the surface point closest to its centre lies in it.
  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    int in = 0;
    for (int c = 0; c < 8; ++c) in += inside(Vec3(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z()));
    const Vec3 s = closest_on_surface(0.5 * (lo + hi));
    return (in != 0 && in != 8) || ((s.array() >= lo.array()).all() && (s.array() <= hi.array()).all());
  }
  bool inside(const Vec3& p) const override { return p.z() > z0_ && p.z() < z1_ && in_polygon(p.x(), p.y()); }

  Vec3 closest_on_surface(const Vec3& p) const override { return closest_on_patch(p, closest_patch(p)); }
  Vec3 closest_on_patch(const Vec3& p, int patch) const override {
    const int m = vertices();
    if (patch < m) {
      const Point2 c = closest_on_edge(p.x(), p.y(), patch);
      return Vec3(c[0], c[1], std::clamp(p.z(), z0_, z1_));
    }
    const double z = patch == m ? z1_ : z0_;
    if (in_polygon(p.x(), p.y())) return Vec3(p.x(), p.y(), z);
    Point2 best{};
    double best_d = 1e300;
    for (int k = 0; k < m; ++k) {
      const Point2 c = closest_on_edge(p.x(), p.y(), k);
      const double d = std::hypot(c[0] - p.x(), c[1] - p.y());
      if (d < best_d) best = c, best_d = d;
    }
    return Vec3(best[0], best[1], z);
  }
  Vec3 closest_on_curve(const Vec3& p, int curve) const override {
    const auto [a, b] = curve_ends(curve);
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return a + t * (b - a);
  }
  Vec3 junction_position(int j) const override {
    const int m = vertices();
    const Point2& p = poly_[j % m];
    return Vec3(p[0], p[1], j < m ? z0_ : z1_);
  }
  int closest_patch(const Vec3& p) const override {
    int best = 0;
    double best_d = 1e300;
    for (int k = 0; k < patch_count(); ++k) {
      const double d = (closest_on_patch(p, k) - p).norm();
      if (d < best_d) best = k, best_d = d;
    }
    return best;
  }
  int patch_count() const override { return vertices() + 2; }
  int curve_count() const override { return 3 * vertices(); }
  int junction_count() const override { return 2 * vertices(); }
  Box3 bounds() const override {
    Box3 b;
    for (const Point2& p : poly_) b.extend(Vec3(p[0], p[1], z0_)), b.extend(Vec3(p[0], p[1], z1_));
    return b;
  }

 private:
  Point2 closest_on_edge(double x, double y, int k) const {
    const Point2 &a = poly_[k], &b = poly_[(k + 1) % poly_.size()];
    const double dx = b[0] - a[0], dy = b[1] - a[1];
    const double t = std::clamp(((x - a[0]) * dx + (y - a[1]) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
    return {a[0] + t * dx, a[1] + t * dy};
  }
  bool in_polygon(double x, double y) const {
    bool in = false;
    for (size_t i = 0, j = poly_.size() - 1; i < poly_.size(); j = i++) {
      const Point2 &a = poly_[i], &b = poly_[j];
      if ((a[1] > y) != (b[1] > y) && x < (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) + a[0]) in = !in;
    }
    return in;
  }

  std::vector<Point2> poly_;
  double z0_, z1_;
};

// Sets the role of every node of `m` lying on the surface of `shape` (a prism whose surface is the
// block's boundary) and returns one open path per curve, from junction to junction, curve id =
// path index. Interior nodes stay Interior.
inline std::vector<CharacteristicPath> label_prism_block(HexMesh& m, const EnvelopePrismDomain& shape) {
  const double tol = 1e-9 * shape.bounds().diagonal();
  m.constraints.assign(m.positions.size(), {});
  std::vector<CharacteristicPath> paths(shape.curve_count());
  std::vector<std::vector<std::pair<double, int>>> along(shape.curve_count());
  for (int v = 0; v < m.node_count(); ++v) {
    const Vec3& p = m.positions[v];
    NodeConstraint c;
    for (int k = shape.patch_count() - 1; k >= 0; --k)
      if ((shape.closest_on_patch(p, k) - p).norm() < tol) c = {NodeRole::Surface, k};
    for (int k = shape.curve_count() - 1; k >= 0; --k)
      if ((shape.closest_on_curve(p, k) - p).norm() < tol) {
        c = {NodeRole::Curve, k};
        const auto ends = shape.curve_ends(k);
        along[k].push_back({(p - ends[0]).norm(), v});
      }
    for (int k = shape.junction_count() - 1; k >= 0; --k)
      if ((shape.junction_position(k) - p).norm() < tol) c = {NodeRole::Junction, k};
    m.constraints[v] = c;
  }
  for (int k = 0; k < shape.curve_count(); ++k) {
    std::sort(along[k].begin(), along[k].end());
    paths[k].curve = k;
    for (const auto& [t, v] : along[k]) paths[k].nodes.push_back(v);
  }
  return paths;
}

}  // namespace hf::test
