#pragma once
// A closed triangle surface: the boundary description the method starts from.
#include <array>
#include <string>
#include <vector>

#include "src/common/vec3.hpp"

namespace hf {

using Triangle = std::array<int, 3>;  // vertex ids, counter-clockwise seen from outside

struct SurfaceMesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;
  std::string source;  // file it was read from, for error messages ("" if generated)
};

inline Box3 bounding_box(const SurfaceMesh& s) {
  Box3 b;
  for (const auto& v : s.vertices) b.extend(v);
  return b;
}

}  // namespace hf
