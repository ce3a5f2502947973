#pragma once
// Test stand-ins for the smoothing stage: an analytic box hf::Domain (patches = 6 faces, curves =
// 12 edges, junctions = 8 corners) and procedural hex meshes whose node constraints refer to it:
// a block whose boundary lies on the box, and a block wrapped in one pillow layer that starts flat.
//
// Numbering (all ids follow from the box, not from any mesh):
//   junction j = bx + 2 by + 4 bz, bit b = 0 at the low side of that axis, 1 at the high side;
//   curve 4 a + b0 + 2 b1 runs along axis a, with b0, b1 the sides of axes (a+1)%3, (a+2)%3;
//   patch 2 a + s is the face normal to axis a on side s (0 = low, 1 = high).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "geometry/domain.hpp"
#include "src/hex_mesh.hpp"
#include "src/mesh_topology.hpp"
#include "tests/support/grid_mesh.hpp"

namespace hf::test {

class SmoothingBoxDomain final : public Domain {
 public:
  SmoothingBoxDomain(const Vec3& lo, const Vec3& hi) : lo_(lo), hi_(hi) {}

  double signed_distance(const Vec3& p) const override {
    const Vec3 q = (p - centre()).cwiseAbs() - half();
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  }
  double distance_error_world() const override { return 0.0; }
  double band_width_world() const override { return std::numeric_limits<double>::infinity(); }

  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    for (int a = 0; a < 3; ++a)
      if (hi[a] < lo_[a] || lo[a] > hi_[a]) return false;  // disjoint from the solid
    for (int a = 0; a < 3; ++a)
      if (lo[a] <= lo_[a] || hi[a] >= hi_[a]) return true;  // reaches a face
    return false;                                           // strictly inside
  }
  bool inside(const Vec3& p) const override { return signed_distance(p) < 0.0; }

  Vec3 closest_on_surface(const Vec3& p) const override { return closest_on_patch(p, closest_patch(p)); }
  Vec3 closest_on_patch(const Vec3& p, int patch) const override {
    const int a = patch / 2;
    Vec3 q = p.cwiseMax(lo_).cwiseMin(hi_);
    q[a] = patch % 2 ? hi_[a] : lo_[a];
    return q;
  }
  Vec3 closest_on_curve(const Vec3& p, int curve) const override {
    const int a = curve / 4, b0 = curve % 2, b1 = (curve / 2) % 2;
    Vec3 q;
    q[a] = std::clamp(p[a], lo_[a], hi_[a]);
    q[(a + 1) % 3] = b0 ? hi_[(a + 1) % 3] : lo_[(a + 1) % 3];
    q[(a + 2) % 3] = b1 ? hi_[(a + 2) % 3] : lo_[(a + 2) % 3];
    return q;
  }
  Vec3 junction_position(int j) const override {
    return {j & 1 ? hi_.x() : lo_.x(), j & 2 ? hi_.y() : lo_.y(), j & 4 ? hi_.z() : lo_.z()};
  }
  int closest_patch(const Vec3& p) const override {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (int f = 0; f < 6; ++f) {
      const double d = (closest_on_patch(p, f) - p).squaredNorm();
      if (d < best_d) best_d = d, best = f;
    }
    return best;
  }
  int patch_count() const override { return 6; }
  int curve_count() const override { return 12; }
  int junction_count() const override { return 8; }
  Box3 bounds() const override {
    Box3 b;
    b.lo = lo_;
    b.hi = hi_;
    return b;
  }

  // Constraint of a lattice point (i, j, k) of an n[0] x n[1] x n[2] lattice spanning the box.
  static NodeConstraint lattice_constraint(const std::array<int, 3>& ijk, const std::array<int, 3>& n) {
    int on = 0;
    std::array<int, 3> side{-1, -1, -1};
    for (int a = 0; a < 3; ++a)
      if (ijk[a] == 0 || ijk[a] == n[a]) side[a] = ijk[a] == 0 ? 0 : 1, ++on;
    if (on == 3) return {NodeRole::Junction, side[0] + 2 * side[1] + 4 * side[2]};
    if (on == 2) {
      const int a = side[0] < 0 ? 0 : side[1] < 0 ? 1 : 2;
      return {NodeRole::Curve, 4 * a + side[(a + 1) % 3] + 2 * side[(a + 2) % 3]};
    }
    if (on == 1) {
      const int a = side[0] >= 0 ? 0 : side[1] >= 0 ? 1 : 2;
      return {NodeRole::Surface, 2 * a + side[a]};
    }
    return {};
  }

 private:
  Vec3 centre() const { return 0.5 * (lo_ + hi_); }
  Vec3 half() const { return 0.5 * (hi_ - lo_); }
  Vec3 lo_, hi_;
};

// A ball: one patch (the sphere), no curves, no junctions. Curved, so it checks that the targets
// follow the nodes and that the projection's Jacobian is right off the flat case.
class SmoothingSphereDomain final : public Domain {
 public:
  SmoothingSphereDomain(const Vec3& centre, double radius) : c_(centre), r_(radius) {}
  double signed_distance(const Vec3& p) const override { return (p - c_).norm() - r_; }
  double distance_error_world() const override { return 0.0; }
  double band_width_world() const override { return std::numeric_limits<double>::infinity(); }
  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    const double nearest = (c_.cwiseMax(lo).cwiseMin(hi) - c_).norm();
    const double farthest = (c_ - lo).cwiseAbs().cwiseMax((c_ - hi).cwiseAbs()).norm();
    return nearest <= r_ && r_ <= farthest;
  }
  bool inside(const Vec3& p) const override { return signed_distance(p) < 0.0; }
  Vec3 closest_on_surface(const Vec3& p) const override {
    const Vec3 d = p - c_;
    const double n = d.norm();
    return n > 0.0 ? Vec3(c_ + r_ / n * d) : Vec3(c_ + Vec3(r_, 0, 0));
  }
  Vec3 closest_on_patch(const Vec3& p, int) const override { return closest_on_surface(p); }
  Vec3 closest_on_curve(const Vec3& p, int) const override { return p; }
  Vec3 junction_position(int) const override { return c_; }
  int closest_patch(const Vec3&) const override { return 0; }
  int patch_count() const override { return 1; }
  int curve_count() const override { return 0; }
  int junction_count() const override { return 0; }
  Box3 bounds() const override {
    Box3 b;
    b.lo = c_ - Vec3::Constant(r_);
    b.hi = c_ + Vec3::Constant(r_);
    return b;
  }

 private:
  Vec3 c_;
  double r_;
};

// An nx x ny x nz block of cells of size h on [0, n h]; boundary nodes constrained to the box
// of the same extent (use SmoothingBoxDomain({0,0,0}, {nx h, ny h, nz h})).
inline HexMesh smoothing_block(int nx, int ny, int nz, double h = 1.0) {
  HexMesh m = block_mesh(nx, ny, nz, h);
  for (int v = 0; v < m.node_count(); ++v) {
    const Vec3 p = m.positions[v] / h;
    const std::array<int, 3> ijk{static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())),
                                 static_cast<int>(std::lround(p.z()))};
    m.constraints[v] = SmoothingBoxDomain::lattice_constraint(ijk, {nx, ny, nz});
  }
  return m;
}

// An n x n x n block of cells of size h on [0, n h], wrapped in one layer of pillow hexes (one on
// each boundary quad), whose new nodes start at the old boundary nodes (zero thickness). The new
// nodes are constrained to the box [-h, (n + 1) h]^3: a new node above an old block corner is a
// junction, above an old block edge a curve node, above an old face a surface node. The old nodes
// become interior. n^3 + 6 n^2 hexes; the pillow hexes are flat at the start.
inline HexMesh pillowed_block(int n, double h = 1.0) {
  HexMesh m = block_mesh(n, n, n, h);
  const int old_count = m.node_count();
  std::vector<int> new_of(old_count, -1);
  const auto quads = boundary_quads(m);
  for (const auto& q : quads)
    for (int v : q.nodes)
      if (new_of[v] < 0) {
        new_of[v] = m.node_count();
        m.positions.push_back(m.positions[v]);
        const Vec3 p = m.positions[v] / h;
        const std::array<int, 3> ijk{static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())),
                                     static_cast<int>(std::lround(p.z()))};
        m.constraints.push_back(SmoothingBoxDomain::lattice_constraint(ijk, {n, n, n}));
      }
  // Outward quads are counter-clockwise seen from outside, i.e. from where the new layer grows:
  // they are the bottom faces (0-1-2-3) of hexes whose tops are the new nodes.
  for (const auto& q : quads) {
    m.hexes.push_back({q.nodes[0], q.nodes[1], q.nodes[2], q.nodes[3], new_of[q.nodes[0]], new_of[q.nodes[1]],
                       new_of[q.nodes[2]], new_of[q.nodes[3]]});
    m.layer.push_back(HexLayer::EnvelopeStep1);
  }
  return m;
}

inline SmoothingBoxDomain pillowed_block_domain(int n, double h = 1.0) {
  return SmoothingBoxDomain(Vec3::Constant(-h), Vec3::Constant((n + 1) * h));
}

// Moves every node by a uniform random offset in [-amplitude, amplitude]^3 (fixed seed).
inline void jitter_nodes(HexMesh& m, double amplitude, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  for (auto& p : m.positions) {
    const double dx = u(rng), dy = u(rng), dz = u(rng);
    p += Vec3(dx, dy, dz);
  }
}

}  // namespace hf::test
