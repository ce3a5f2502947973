#pragma once
// Checks that a triangle surface can bound a solid: finite, non-degenerate, closed, edge- and
// vertex-manifold, consistently oriented, free of self-intersections; and its topology (shells,
// genus, volumes, nesting of cavities) for comparison with the primitive mesh.
//
// Definitions (edges are undirected vertex-id pairs; triangles with an invalid or repeated vertex
// id take part in no edge, shell or geometric test):
//   open_boundary_edges      edges used by exactly one triangle
//   non_manifold_edges       edges used by three or more triangles
//   non_manifold_vertices    vertices whose triangles form more than one fan (edge-connected
//                            group of triangles around the vertex)
//   inconsistent_orientation directed half-edges (a -> b) used by two or more triangles
//   duplicate_triangles      triangles with the same vertex set as an earlier one (count = copies)
//   degenerate_triangles     (near) zero area: a repeated vertex id, exactly collinear corners, or
//                            area <= CheckOptions::degenerate_area_relative * (box diagonal)^2
//   self_intersections       pairs of triangles meeting other than in a shared vertex or edge
//                            (shared-edge neighbours count when coplanar and overlapping)
//   inverted_orientation     closed shells facing the wrong way for their nesting depth
// A shell is an edge-connected component of triangles.
#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/surface_mesh.hpp"

namespace hf {

enum class Severity { info, warning, error };
const char* to_string(Severity severity);

enum class DefectKind {
  empty_mesh,                // no triangles
  invalid_vertex_ids,        // a triangle references a vertex that does not exist
  non_finite_coordinates,    // a vertex with NaN or infinite coordinates
  degenerate_triangles,      // zero area
  duplicate_triangles,       // same three vertices as another triangle
  open_boundary_edges,       // edge in one triangle: the surface has holes
  non_manifold_edges,        // edge in three or more triangles
  non_manifold_vertices,     // vertex where separate fans touch
  inconsistent_orientation,  // neighbours traverse their shared edge the same way
  self_intersections,        // triangles crossing each other
  inverted_orientation,      // a closed shell inside out (fixed by check_surface when possible)
  unused_vertices,           // vertex in no triangle
};
// The kind's name, e.g. "open_boundary_edges".
const char* to_string(DefectKind kind);
// Inverse of to_string. Throws OptionError listing the valid names.
DefectKind parse_defect_kind(std::string_view name);
// The severity a kind always has: unused_vertices is a warning, inverted_orientation info, the rest errors.
Severity severity_of(DefectKind kind);

// One place where a defect occurs.
struct DefectPlace {
  std::vector<int> triangles;     // triangle ids involved (one, a pair, or all triangles at an edge)
  int vertex = -1;                // vertex id, for vertex defects; -1 otherwise
  std::array<int, 2> edge{-1, -1};  // vertex ids (lower first), for edge defects; -1 otherwise
  Vec3 point = Vec3::Zero();      // the vertex, the edge midpoint or the first triangle's centroid
};

struct SurfaceDefect {
  DefectKind kind = DefectKind::empty_mesh;
  Severity severity = Severity::error;
  std::size_t count = 0;             // how many (edges, vertices, triangles, pairs or shells)
  // The first CheckOptions::max_places, ordered by triangle id (triangle and pair defects), lower
  // vertex id (edge defects) or vertex id (vertex defects).
  std::vector<DefectPlace> places;
};

struct ShellTopology {
  int first_triangle = -1;         // lowest triangle id in the shell
  int triangles = 0;
  int vertices = 0;
  int edges = 0;
  int euler_characteristic = 0;    // vertices - edges + triangles
  // Every edge in exactly two triangles of the shell, traversed once in each direction.
  bool closed = false;
  int genus = -1;                  // (2 - euler_characteristic) / 2 if closed, else -1
  double signed_volume = 0.0;      // enclosed volume, > 0 when facing outward; 0 unless closed
  int nesting_depth = 0;           // how many closed shells enclose this one (closed shells only)
  int parent = -1;                 // innermost enclosing closed shell, -1 if none
  bool cavity = false;             // closed and nested an odd number of times: bounds a void
  Box3 bounds;
};

struct SurfaceTopology {
  std::vector<ShellTopology> shells;  // ordered by first_triangle
  std::vector<int> shell_of_triangle; // per triangle; -1 for triangles in no shell (invalid ids)
  int bodies = 0;                     // closed shells at even nesting depth
  int cavities = 0;                   // closed shells at odd nesting depth
  int open_shells = 0;                // shells that are not closed
  int genus_sum = 0;                  // over closed shells
};

struct CheckOptions {
  bool self_intersections = true;  // run the self-intersection test (the slowest check)
  int max_places = 5;              // places listed per defect (>= 0)
  // A triangle whose area is at most this times the squared bounding-box diagonal is degenerate
  // (its normal is noise). 0 flags only exactly zero areas. Must be >= 0.
  double degenerate_area_relative = 1e-12;
};

struct SurfaceReport {
  std::string source;                  // SurfaceMesh::source
  std::size_t vertex_count = 0;
  std::size_t triangle_count = 0;
  std::vector<SurfaceDefect> defects;  // kinds with count > 0, in DefectKind order
  bool self_intersections_checked = false;
  int shells_flipped = 0;              // inverted closed shells check_surface turned around
  SurfaceTopology topology;            // after any flip

  bool ok() const;  // no defect of severity error
  const SurfaceDefect* find(DefectKind kind) const;  // nullptr if absent
  std::size_t count(DefectKind kind) const;          // 0 if absent
  const SurfaceDefect* first_error() const;          // nullptr if ok()
  std::string text() const;                          // human report: counts, places, topology
};

// In place: checks the surface and only fixes closed shells facing the wrong way for their nesting
// (outer shells inward, cavities outward), by flipping all their triangles; the report says so.
// Flipping is skipped when the surface has any error (nesting is then unreliable).
SurfaceReport check_surface(SurfaceMesh& surface, const CheckOptions& opts = {});

// Shells and their invariants, from the surface as it is (no fixing).
SurfaceTopology surface_topology(const SurfaceMesh& surface);

// Every pair {i, j} (i < j, sorted) of triangles that intersect other than in a shared vertex or
// edge. Degenerate, non-finite and duplicate-of-each-other triangles are left out (reported by
// check_surface as such). Box-intersection filter plus exact predicates.
std::vector<std::array<int, 2>> self_intersecting_pairs(const SurfaceMesh& surface);

// Throws InputError naming `file`, the first error defect, its count and first places, with a hint.
void require_valid_surface(const SurfaceReport& report, const std::string& file);

}  // namespace hf
