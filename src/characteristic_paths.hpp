#pragma once
// Stage 3 of the method: characteristic nodes. For each characteristic curve, the chain of
// primitive-boundary edges geometrically closest to it (the paper's criterion), found by Dijkstra on
// the boundary edge graph inside a tube around the curve; edge cost = integral along the edge of
// (squared distance to the curve + length_weight * h^2). Junction nodes are chosen first (nearest
// boundary node, distinct per junction); closed curves are split at three anchors and the pieces
// joined. Paths of later curves may not use the nodes and edges of earlier ones, so paths of
// different curves share no edge and meet only at junction nodes. Then the boundary quads are
// flood-filled across non-path edges into regions, each mapped to the patch most of its quads are
// closest to, and checked against the patches (every patch exactly one region).
//
//   CharacteristicNodes c = select_characteristic_nodes(primitive.mesh, domain, surface, features, {});
//   if (!c.report.ok()) ...  // failures are expected outcomes, listed in the report
//
// Roles afterwards (in place, mesh.constraints): Junction (id = junction id) on junction nodes, Curve
// (id = curve id) on the other path nodes (isolated end points included), Surface (id = patch of the
// node's region) on the other boundary nodes, Interior elsewhere.
//
// A curve without a path (shorter than min_curve_length_cells, no chain of free edges, or a chain
// that would end farther than max_path_distance_cells from it) is treated as absent at this
// resolution (PathReport::unresolved): a junction keeps its node only if a curve with a path ends
// there, so no junction node is pinned for a curve the mesh cannot follow; the nodes of a region
// that spans several patches joined by unresolved curves are tied as unresolved_patch says.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/domain.hpp"
#include "geometry/feature_graph.hpp"
#include "geometry/surface_mesh.hpp"
#include "src/hex_mesh.hpp"

namespace hf {

// Which patch the boundary nodes of a region get when unresolved curves cross the region (the region
// then spans the patches those curves separate, and one patch id cannot be right for all its nodes).
enum class UnresolvedPatch : std::uint8_t {
  Region,   // the region's patch for all of them (nodes on the other side are pulled across the curve)
  Closest,  // each node the patch closest to it among the patches joined by unresolved curves
  Any,      // patch -1: each node the closest point of the whole surface
};
// "region", "closest", "any"; OptionError("unresolved-patch") listing them otherwise.
UnresolvedPatch parse_unresolved_patch(std::string_view name);
std::string_view unresolved_patch_name(UnresolvedPatch p);

struct PathOptions {
  // Radius of the search tube around a curve, in cells (h = mean boundary edge length), > 0.
  // Doubled, up to three times, when no path is found inside it.
  double tube_radius_cells = 3.0;
  // Weight of the length term in the edge cost, relative to h^2, >= 0 (breaks ties toward short paths).
  double length_weight = 0.05;
  // Points sampled along an edge for the squared-distance integral (trapezoid rule), in [2, 64].
  int samples_per_edge = 5;
  // Spacing of the samples of the Hausdorff measure, in cells, in (0, 10].
  double hausdorff_spacing_cells = 0.25;
  // Attempts at routing all curves, >= 1: after a failed attempt the curves that failed go first.
  int reroute_passes = 3;
  // A path is dropped (the curve left unresolved, FarFromCurve) when the chain it becomes on the
  // returned mesh (every path node at its target: junction position or closest curve point) would
  // be farther than this from its curve (two-sided Hausdorff), in cells; >= 0, 0 = never drop.
  double max_path_distance_cells = 1.0;
  // Curves shorter than this many cells are not routed (ShorterThanCell: left unresolved, their
  // junctions get no node unless a routed curve ends there); >= 0, 0 = route every curve.
  double min_curve_length_cells = 0.5;
  // What nodes of a region crossed by unresolved curves are tied to (nodes next to a path keep the
  // region's patch in every case).
  // Region by default, as measured: Closest, judged from the primitive mesh a cell inside, pulls
  // outer nodes to the rim of the wrong patch (stepped_shaft min SJ 0.21 -> 0.0005); Any lets them
  // slide across the curves (cgal_spool: 0 -> 6 inverted hexes).
  UnresolvedPatch unresolved_patch = UnresolvedPatch::Region;
  // A junction none of whose curves got a path keeps no node (its node takes the Surface role of
  // its region). false: every junction keeps its node, as before this option existed.
  bool release_unresolved_junctions = true;
};

enum class PathFailureKind {
  NoPath,                   // no chain of free boundary edges links the curve's end nodes
  JunctionWithoutNode,      // no free boundary node left for a junction or end point
  PatchWithoutRegion,       // no boundary region maps to the patch
  PatchWithSeveralRegions,  // two or more regions map to the patch
  RegionOffPatch,           // a region borders a curve that does not touch the region's patch
  QuadEnclosedByCurve,      // a boundary quad has all four edges on the path of one curve
  DoublesBack,              // an open path runs backwards along its curve by more than 1.5 cells
  FarFromCurve,             // the path found would end farther than max_path_distance_cells from its curve
  ShorterThanCell,          // the curve is shorter than min_curve_length_cells: not routed
};
const char* to_string(PathFailureKind kind);
// NoPath, FarFromCurve, ShorterThanCell: the curve gets no path (PathReport::unresolved).
bool leaves_curve_unresolved(PathFailureKind kind);

struct PathFailure {
  PathFailureKind kind = PathFailureKind::NoPath;
  int curve = -1;    // -1 if not about a curve
  int patch = -1;    // -1 if not about a patch
  int junction = -1; // -1 if not about a junction
  std::string message;  // one line, with world coordinates where useful
};

struct CurvePathReport {
  int curve = -1;
  int node_count = 0;                         // 0 if no path was found
  double hausdorff_path_to_curve_world = 0.0;  // max over path samples of the distance to the curve
  double hausdorff_curve_to_path_world = 0.0;  // max over curve samples of the distance to the path
};

// A curve that got no path at this cell size (PathFailureKind::NoPath, FarFromCurve or
// ShorterThanCell): the mesh treats it as absent. Its junctions keep a Junction node only if a curve
// with a path ends there, and the boundary nodes of a region it crosses (not next to a path) are
// tied as PathOptions::unresolved_patch says (default: the region's patch, as before).
struct UnresolvedCurve {
  int curve = -1;
  double length_world = 0.0;        // arc length of the curve
  double end_distance_world = 0.0;  // straight distance between its two end points (closed: 0)
};

struct PatchRegionReport {
  int patch = -1;
  int regions = 0;                    // must be 1
  int quads = 0;                      // boundary quads in those regions
  int quads_closer_to_other_patch = 0;  // of those, quads whose centre is closest to another patch
};

struct PathReport {
  double cell_size_world = 0.0;  // h used for tubes and tolerances
  int boundary_nodes = 0;
  int boundary_quads = 0;
  int regions = 0;
  int routing_passes = 0;        // attempts made (the best one is kept)
  std::vector<CurvePathReport> curves;     // one per curve
  std::vector<PatchRegionReport> patches;  // one per patch
  std::vector<PathFailure> failures;
  std::vector<UnresolvedCurve> unresolved;  // curves without a path, by curve id
  int released_junctions = 0;  // junctions left without a node: no curve with a path ends there
  int repatched_nodes = 0;     // boundary nodes given another patch (or -1) than their region's (see above)
  // A cell size that should resolve the unresolved curves: half the shortest distance between an
  // unresolved curve's end points (a third of its length if closed), at most half the cell size
  // used; 0 when every curve has a path.
  double suggested_cell_size_world = 0.0;
  double seconds = 0.0;
  bool ok() const { return failures.empty(); }
};

struct CharacteristicNodes {
  std::vector<CharacteristicPath> paths;  // one per curve, index = curve id (nodes empty if not found)
  std::vector<int> junction_nodes;        // one per junction: mesh node id, -1 if none could be chosen
  PathReport report;
};

// Sets mesh.constraints in place (resized to one per node); positions and hexes are not touched.
// Throws hf::OptionError for invalid options, hf::InvariantError if the mesh boundary is not a closed
// 2-manifold or the feature graph does not fit the surface.
CharacteristicNodes select_characteristic_nodes(HexMesh& mesh, const Domain& domain, const SurfaceMesh& surface,
                                                const FeatureGraph& features, const PathOptions& options = {});

}  // namespace hf
