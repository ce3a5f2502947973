#pragma once
// Reading and writing triangle surfaces: STL (ASCII and binary), Wavefront OBJ, OFF, PLY.
// A polygon of n corners becomes n - 2 triangles in place of the face (see PolygonTriangulation).
// The result keeps the file's vertex order (after welding) and face order, so triangle ids in a
// check report point back into the file.
//
// Errors: every malformed input (unreadable, truncated, garbage, unknown extension, index out of
// range) throws hf::InputError naming the file, what is wrong and where ("line N",
// "byte offset N", "face N"). Writing failures throw hf::IoError.
#include <cstddef>
#include <string>
#include <string_view>

#include "geometry/surface_mesh.hpp"

namespace hf {

enum class SurfaceFormat { stl, obj, off, ply };

// "stl", "obj", "off", "ply".
const char* to_string(SurfaceFormat format);
// The format for a file name, from its extension (case-insensitive). Throws InputError naming the
// valid extensions.
SurfaceFormat surface_format_of(const std::string& path);

// How faces with more than three corners become triangles.
enum class PolygonTriangulation {
  fan,               // a fan from the first corner, always (folds over itself on concave faces)
  ear_clip_concave,  // a fan when the face is convex in its plane, ear clipping when it is not
};
// "fan", "ear_clip_concave".
const char* to_string(PolygonTriangulation method);
// Inverse of to_string. Throws OptionError listing the valid names.
PolygonTriangulation parse_polygon_triangulation(std::string_view name);

struct ReadOptions {
  // Merge vertices within this distance (world units) of an earlier kept vertex, in every format.
  // 0 merges nothing, except that STL always merges bit-identical coordinates (it has no shared
  // vertices). Must be finite and >= 0.
  double weld_tolerance_world = 0.0;
  // Triangulation of polygon faces (OBJ, OFF, PLY, and ASCII STL loops of more than 3 vertices).
  PolygonTriangulation polygons = PolygonTriangulation::ear_clip_concave;
};

// Reads a surface file, the format chosen by extension. Sets SurfaceMesh::source to `path`.
SurfaceMesh read_surface(const std::string& path, const ReadOptions& opts = {});

// Parses bytes already in memory as `format`; `name` stands for the file in error messages.
SurfaceMesh parse_surface(std::string_view bytes, SurfaceFormat format, const std::string& name,
                          const ReadOptions& opts = {});

// Writes .stl (binary, float32), .obj, .off or .ply (ASCII, doubles printed to round-trip exactly),
// chosen by extension. Atomic: writes a temporary file next to `path`, then renames it.
void write_surface(const std::string& path, const SurfaceMesh& surface);

// In place: merges every vertex within `tolerance_world` of an earlier kept vertex into the earliest
// such one (grid hashing, deterministic), renumbers triangles and drops the merged vertices.
// Triangles that collapse are kept (a check reports them as degenerate). Non-finite vertices are
// never merged. Returns the number of vertices removed. tolerance_world == 0 merges only
// bit-identical coordinates.
std::size_t weld_vertices(SurfaceMesh& surface, double tolerance_world);

}  // namespace hf
