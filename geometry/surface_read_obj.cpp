// Wavefront OBJ: "v" and "f" statements; every other known statement is ignored, an unknown one
// is an error (that is how a file of some other format is caught).
#include <algorithm>
#include <limits>
#include <string>

#include "geometry/surface_io_detail.hpp"

namespace hf::detail {

namespace {

bool ignored_statement(std::string_view k) {
  static const char* const kIgnored[] = {
      "vt",   "vn",       "vp",       "g",     "o",     "s",      "usemtl", "mtllib",    "l",         "p",
      "cstype", "deg",    "bmat",     "step",  "curv",  "curv2",  "surf",   "parm",      "trim",      "hole",
      "scrv", "sp",       "end",      "con",   "mg",    "bevel",  "c_interp", "d_interp", "lod",      "maplib",
      "usemap", "shadow_obj", "trace_obj", "call", "csh", "ctech", "stech"};
  for (const char* w : kIgnored)
    if (k == w) return true;
  return false;
}

}  // namespace

SurfaceMesh parse_obj(std::string_view bytes, const std::string& name, PolygonLog& polygons) {
  SurfaceMesh s;
  LineScanner sc(bytes, name, /*hash_comments=*/true);
  std::vector<int> poly;
  long long max_index = -1;  // forward references are legal; range is checked at the end
  std::size_t max_index_line = 0;
  std::size_t face_no = 0;
  while (sc.next_line()) {
    std::string_view key = sc.token();
    if (key.empty()) continue;
    if (key == "v") {
      double x = sc.number("vertex x");
      double y = sc.number("vertex y");
      double z = sc.number("vertex z");
      s.vertices.emplace_back(x, y, z);  // optional w or colour columns are ignored
    } else if (key == "f" || key == "fo") {
      poly.clear();
      for (std::string_view tok = sc.token(); !tok.empty(); tok = sc.token()) {
        // "i", "i/t", "i//n", "i/t/n": only the position index matters.
        std::string_view first = tok.substr(0, tok.find('/'));
        long long idx = 0;
        if (!to_int64(first, idx))
          fail(name, "bad face entry '" + std::string(tok.substr(0, 40)) + "'", sc.where());
        long long resolved;
        if (idx > 0) {
          resolved = idx - 1;
        } else if (idx < 0) {
          resolved = static_cast<long long>(s.vertices.size()) + idx;  // relative to vertices so far
          if (resolved < 0)
            fail(name, "relative vertex index " + std::to_string(idx) + " reaches before the first vertex",
                 sc.where());
        } else {
          fail(name, "vertex index 0 (OBJ indices start at 1)", sc.where());
        }
        if (resolved > max_index) {
          max_index = resolved;
          max_index_line = sc.line_no();
        }
        if (resolved > std::numeric_limits<int>::max()) fail(name, "vertex index too large", sc.where());
        poly.push_back(static_cast<int>(resolved));
      }
      if (poly.size() < 3)
        fail(name, "face " + std::to_string(face_no) + " has " + std::to_string(poly.size()) + " vertices (need 3)",
             sc.where());
      add_polygon(poly.data(), poly.size(), s.triangles, polygons);
      ++face_no;
    } else if (!ignored_statement(key)) {
      fail(name, "unknown OBJ statement '" + std::string(key.substr(0, 40)) + "'", sc.where(),
           "check that the file is a Wavefront OBJ surface");
    }
  }
  if (max_index >= static_cast<long long>(s.vertices.size()))
    fail(name,
         "vertex index " + std::to_string(max_index + 1) + " out of range (the file has " +
             std::to_string(s.vertices.size()) + " vertices)",
         at_line(max_index_line));
  return s;
}

}  // namespace hf::detail
