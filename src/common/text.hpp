#pragma once
// Numbers and points in messages: 4 significant digits, "(x, y, z)".
#include <iomanip>
#include <sstream>
#include <string>

#include "src/common/vec3.hpp"

namespace hf {

inline std::string fmt(double v) {
  std::ostringstream s;
  s << std::setprecision(4) << v;
  return s.str();
}

inline std::string fmt(const Vec3& v) { return "(" + fmt(v.x()) + ", " + fmt(v.y()) + ", " + fmt(v.z()) + ")"; }

}  // namespace hf
