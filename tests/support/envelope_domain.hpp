#pragma once
// Test stand-ins for the envelope stage: an analytic box Domain, and the characteristic-node
// labelling (roles and the 12 edge paths) of a block mesh as the features stage would set it.
//
// Numbering, shared by the domain and the labelling:
//   patch    2 * axis + side                       (side 1 = the high face)
//   curve    4 * axis + side_b + 2 * side_c        (axis: the curve's direction; b < c the other axes)
//   junction side_x + 2 * side_y + 4 * side_z
#include <algorithm>
#include <cmath>
#include <vector>

#include "geometry/domain.hpp"
#include "src/hex_mesh.hpp"

namespace hf::test {

class EnvelopeBoxDomain : public Domain {
 public:
  EnvelopeBoxDomain(const Vec3& lo, const Vec3& hi) : lo_(lo), hi_(hi) {}

  double signed_distance(const Vec3& p) const override {
    const Vec3 c = 0.5 * (lo_ + hi_), e = 0.5 * (hi_ - lo_);
    const Vec3 d = (p - c).cwiseAbs() - e;
    return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
  }
  double distance_error_world() const override { return 0.0; }
  double band_width_world() const override { return 1e30; }
  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    const bool touches = (lo.array() <= hi_.array()).all() && (hi.array() >= lo_.array()).all();
    const bool strictly_inside = (lo.array() > lo_.array()).all() && (hi.array() < hi_.array()).all();
    return touches && !strictly_inside;
  }
  bool inside(const Vec3& p) const override { return (p.array() > lo_.array()).all() && (p.array() < hi_.array()).all(); }

  Vec3 closest_on_surface(const Vec3& p) const override { return closest_on_patch(p, closest_patch(p)); }
  Vec3 closest_on_patch(const Vec3& p, int patch) const override {
    Vec3 q = p.cwiseMax(lo_).cwiseMin(hi_);
    const int a = patch / 2;
    q[a] = patch % 2 ? hi_[a] : lo_[a];
    return q;
  }
  Vec3 closest_on_curve(const Vec3& p, int curve) const override {
    const int a = curve / 4, b = (a + 1) % 3 < (a + 2) % 3 ? (a + 1) % 3 : (a + 2) % 3, c = 3 - a - b;
    Vec3 q;
    q[a] = std::clamp(p[a], lo_[a], hi_[a]);
    q[b] = curve & 1 ? hi_[b] : lo_[b];
    q[c] = curve & 2 ? hi_[c] : lo_[c];
    return q;
  }
  Vec3 junction_position(int j) const override {
    return Vec3(j & 1 ? hi_.x() : lo_.x(), j & 2 ? hi_.y() : lo_.y(), j & 4 ? hi_.z() : lo_.z());
  }
  int closest_patch(const Vec3& p) const override {
    int best = 0;
    double best_d = 1e300;
    for (int k = 0; k < 6; ++k) {
      const double d = (closest_on_patch(p, k) - p).norm();
      if (d < best_d) best = k, best_d = d;
    }
    return best;
  }
  int patch_count() const override { return 6; }
  int curve_count() const override { return 12; }
  int junction_count() const override { return 8; }
  Box3 bounds() const override {
    Box3 b;
    b.extend(lo_);
    b.extend(hi_);
    return b;
  }

 private:
  Vec3 lo_, hi_;
};

// Sets the roles of the nodes on the surface of the block [lo, hi] (a block_mesh) and returns its
// 12 edge paths, each from junction to junction in increasing coordinate, curve id = path index.
inline std::vector<CharacteristicPath> label_box_block(HexMesh& m, const Vec3& lo, const Vec3& hi) {
  const double tol = 1e-9 * (hi - lo).norm();
  m.constraints.assign(m.positions.size(), {});
  std::vector<CharacteristicPath> paths(12);
  for (int c = 0; c < 12; ++c) paths[c].curve = c;
  for (int v = 0; v < m.node_count(); ++v) {
    const Vec3& p = m.positions[v];
    int side[3], on = 0;
    for (int a = 0; a < 3; ++a) {
      side[a] = std::abs(p[a] - lo[a]) < tol ? 0 : std::abs(p[a] - hi[a]) < tol ? 1 : -1;
      on += side[a] >= 0;
    }
    if (on == 3) {
      m.constraints[v] = {NodeRole::Junction, side[0] + 2 * side[1] + 4 * side[2]};
    } else if (on == 2) {
      const int a = side[0] < 0 ? 0 : side[1] < 0 ? 1 : 2;
      const int b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;
      m.constraints[v] = {NodeRole::Curve, 4 * a + side[b] + 2 * side[c]};
    } else if (on == 1) {
      const int a = side[0] >= 0 ? 0 : side[1] >= 0 ? 1 : 2;
      m.constraints[v] = {NodeRole::Surface, 2 * a + side[a]};
    }
    if (on >= 2)
      for (int a = 0; a < 3; ++a) {
        // The node lies on the curve along axis a when its other two coordinates are on the box.
        const int b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;
        if (side[b] >= 0 && side[c] >= 0) paths[4 * a + side[b] + 2 * side[c]].nodes.push_back(v);
      }
  }
  for (int c = 0; c < 12; ++c) {
    const int a = c / 4;
    std::sort(paths[c].nodes.begin(), paths[c].nodes.end(),
              [&](int x, int y) { return m.positions[x][a] < m.positions[y][a]; });
  }
  return paths;
}

}  // namespace hf::test
