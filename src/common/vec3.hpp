#pragma once
// Plain 3-vectors for every stage. Eigen::Vector3d is 24 bytes and not vectorised-aligned,
// so it lives safely in std::vector without aligned allocators.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

namespace hf {

using Vec3 = Eigen::Vector3d;

// Axis-aligned box in world units.
struct Box3 {
  Vec3 lo{Vec3::Constant(1e300)};
  Vec3 hi{Vec3::Constant(-1e300)};
  void extend(const Vec3& p) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
  bool empty() const { return lo.x() > hi.x(); }
  Vec3 size() const { return hi - lo; }
  Vec3 centre() const { return 0.5 * (lo + hi); }
  double diagonal() const { return empty() ? 0.0 : size().norm(); }
};

}  // namespace hf
