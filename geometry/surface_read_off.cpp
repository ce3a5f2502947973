// OFF (Geomview): optional [ST][C][N]OFF header, counts "nv nf [ne]" on the header line or the
// next, '#' comments anywhere, one vertex / face per line with any extra columns (normals,
// colours, texture coordinates) ignored, polygons fan-triangulated.
#include <limits>
#include <string>

#include "geometry/surface_io_detail.hpp"

namespace hf::detail {

namespace {

// "OFF", "COFF", "NOFF", "CNOFF", "STOFF", ... Dimension prefixes ("4OFF", "nOFF") are rejected by the caller.
bool is_off_keyword(std::string_view t) {
  if (t.size() < 3 || t.substr(t.size() - 3) != "OFF") return false;
  for (char c : t.substr(0, t.size() - 3))
    if (c != 'S' && c != 'T' && c != 'C' && c != 'N' && c != '4' && c != 'n') return false;
  return true;
}

}  // namespace

SurfaceMesh parse_off(std::string_view bytes, const std::string& name, PolygonLog& polygons) {
  SurfaceMesh s;
  LineScanner sc(bytes, name, /*hash_comments=*/true);
  auto next_content_line = [&](const char* what) {
    do {
      if (!sc.next_line()) fail(name, std::string("file ends before ") + what, sc.where(), "the file is truncated");
    } while (sc.line_blank());
  };

  next_content_line("the OFF header");
  std::string_view first = sc.token();
  long long counts[3] = {0, 0, 0};
  int have = 0;
  if (is_off_keyword(first)) {
    if (first.find('4') != std::string_view::npos || first.find('n') != std::string_view::npos)
      fail(name, "'" + std::string(first) + "' is not a 3-D OFF surface", sc.where(),
           "only 3-D OFF (header OFF/COFF/NOFF/...) is supported");
  } else {
    long long v = 0;
    if (!to_int64(first, v))
      fail(name, "expected an OFF header, found '" + std::string(first.substr(0, 40)) + "'", sc.where(),
           "check that the file is an OFF file");
    counts[have++] = v;  // header keyword omitted: the counts line comes first
  }
  // Counts may share the header line, or follow on the next line(s).
  for (;;) {
    for (std::string_view t = sc.token(); !t.empty(); t = sc.token()) {
      if (have == 0 && t == "BINARY")
        fail(name, "binary OFF is not supported", sc.where(), "convert it to ASCII OFF, PLY or STL");
      long long v = 0;
      if (!to_int64(t, v)) fail(name, "expected a vertex or face count, found '" + std::string(t.substr(0, 40)) + "'", sc.where());
      if (have < 3) counts[have++] = v;
    }
    if (have >= 2) break;
    next_content_line("the vertex and face counts");
  }
  const long long nv = counts[0], nf = counts[1];
  // Each vertex line takes at least 6 bytes ("0 0 0\n"), each face line at least 8.
  if (nv < 0 || nf < 0 || nv > std::numeric_limits<int>::max() || nv > static_cast<long long>(bytes.size()) / 6 + 1 ||
      nf > static_cast<long long>(bytes.size()) / 8 + 1)
    fail(name, "impossible counts " + std::to_string(nv) + " vertices, " + std::to_string(nf) + " faces", sc.where(),
         "the counts line is corrupt or the file is truncated");

  s.vertices.reserve(static_cast<std::size_t>(nv));
  for (long long i = 0; i < nv; ++i) {
    next_content_line("all vertices are read");
    double x = sc.number("vertex x");
    double y = sc.number("vertex y");
    double z = sc.number("vertex z");
    s.vertices.emplace_back(x, y, z);
  }
  s.triangles.reserve(static_cast<std::size_t>(nf));
  std::vector<int> poly;
  for (long long f = 0; f < nf; ++f) {
    next_content_line("all faces are read");
    long long k = sc.integer("face vertex count");
    if (k < 3 || k > nv)
      fail(name, "face " + std::to_string(f) + " has " + std::to_string(k) + " vertices", sc.where(),
           k < 3 ? "faces need at least 3 vertices" : "the face line is corrupt");
    poly.clear();
    for (long long j = 0; j < k; ++j) {
      long long id = sc.integer("face vertex index");
      if (id < 0 || id >= nv)
        fail(name,
             "face " + std::to_string(f) + " references vertex " + std::to_string(id) + " (the file has " +
                 std::to_string(nv) + ")",
             sc.where());
      poly.push_back(static_cast<int>(id));
    }
    add_polygon(poly.data(), poly.size(), s.triangles, polygons);  // trailing colour columns are ignored
  }
  return s;
}

}  // namespace hf::detail
