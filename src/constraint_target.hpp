#pragma once
// Y_k of the paper's equation (1): the point a constrained node is pulled to, recomputed from the
// node's current position X_k. One place maps a node role to the domain query it needs.
#include "geometry/domain.hpp"
#include "src/hex_mesh.hpp"

namespace hf {

inline Vec3 constraint_target(const Domain& domain, const Vec3& x, const NodeConstraint& c) {
  switch (c.role) {
    case NodeRole::Junction: return domain.junction_position(c.id);
    case NodeRole::Curve: return domain.closest_on_curve(x, c.id);
    case NodeRole::Surface: return c.id >= 0 ? domain.closest_on_patch(x, c.id) : domain.closest_on_surface(x);
    case NodeRole::Interior: break;
  }
  return x;
}

}  // namespace hf
