#pragma once
// Internals shared by the surface check files (not part of the public API).
#include <vector>

#include "geometry/surface_mesh.hpp"

namespace hf::detail {

// Per triangle: 1 if it can take part in geometric tests (valid distinct ids, finite, exactly
// non-collinear corners). If `degenerate` is given it is set to 1 for zero-area triangles
// (repeated id, or finite corners that are exactly collinear).
std::vector<char> geometric_triangle_mask(const SurfaceMesh& s, std::vector<char>* degenerate);

}  // namespace hf::detail
