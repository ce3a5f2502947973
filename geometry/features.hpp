#pragma once
// Characteristic curves, junctions and surface patches of a closed triangle surface
// (stage 1 of the method, "mathematical representation of the boundary").
//
//   FeatureGraph g = find_features(surface, FeatureOptions{});
//
// Sharp edges:
//   - a surface edge with exactly two triangles is sharp if the angle between their normals exceeds
//     angle_degrees (convex and concave alike); an edge touching a zero-area triangle is not sharp by
//     angle (its normal is undefined);
//   - an edge with one triangle (open border) or three or more (non-manifold) is always sharp;
//   - then the feature file, line by line, adds and removes sharp edges and forces junctions.
// Curves: sharp edges chained at vertices of sharp degree 2. A vertex of sharp degree >= 3, or one named
// by a `corner` line, is a junction; a vertex of sharp degree 1 that is no junction is an isolated end
// point (start_junction / end_junction = -1). A loop of degree-2 vertices with no junction is a closed
// curve. A `corner` on a vertex no sharp edge touches gives a junction with no curves (a pinned point).
// Patches: triangles flood-filled across edges that are not sharp.
//
// Noise filter (FeatureOptions::drop_noise_curves, on by default). Faceted organic models (scans,
// decimated meshes) have many edges just over the angle: curves of a few edges that are no feature
// but would each need a path of grid edges. After the angle rule and the feature file, each curve is
// judged on what tells a crease from triangulation noise, measured on 16 bench models (see
// bench/results/noise_curves.md):
//   - roughness: the mean dihedral angle of the smooth edges of the triangles beside the curve,
//     relative to the curve's own mean dihedral. A designed crease lies between smooth faces; noise
//     is the tail of a rough surface's angles;
//   - its ends: closed, or ending at junctions (CAD creases, without exception on the CAD models),
//     or with an isolated end (most noise);
//   - its length against the bounding-box diagonal, its edge count and how steady its dihedral
//     angle is along it. How far it exceeds the angle enters through the roughness ratio.
// The rules (thresholds in FeatureOptions): a curve on a rough surface is noise; so is a closed curve
// of very few edges, and an isolated-ended curve unless it is long and clean, steady or many-edged. Curves ending at junctions or closed are otherwise kept, however short (a 0.02
// chamfer, a 90 degree step). The edges of a noise curve become smooth; the graph is chained and
// patched again and judged again until nothing changes (dropping noise dissolves the junctions of
// noise networks), at most noise_max_rounds times. Border, non-manifold and feature-file edges
// are never noise: a feature file's `add` is the user's word. With the filter off the graph is the
// angle rule's and the file's alone.
//
// Determinism: junction ids ascend with their vertex id. Curves are numbered in the order they are
// traced: first from each junction (ascending vertex id) along each unused sharp edge (ascending
// neighbour vertex id), then from isolated end points (ascending), then closed loops, each started at
// its smallest vertex towards its smaller neighbour. Patch ids ascend with their smallest triangle id.
// A curve's patch_left is the patch of the triangle that holds the directed edge vertices[0] ->
// vertices[1] (counter-clockwise seen from outside), so it lies to the left of the curve seen from
// outside; patch_right holds vertices[1] -> vertices[0]; -1 where no triangle is there (open border).
// A curve whose both ends are one junction lists that junction twice in Junction::curves.
//
// ---------------------------------------------------------------------------------------------------
// Feature file format (text, one command a line; `#` starts a comment; blank lines are ignored;
// coordinates in world units, the surface's units):
//
//   add    x1 y1 z1  x2 y2 z2   make sharp the surface-edge path between the vertices nearest the two
//                               points (the shortest path along surface edges; for two adjacent
//                               vertices the edge between them)
//   remove x1 y1 z1  x2 y2 z2   make that path smooth (not sharp)
//   corner x y z                force a junction at the vertex nearest the point
//
// Lines apply in file order after angle detection, so a later line wins over an earlier one.
// Each point must lie within snap_tolerance_relative * (bounding-box diagonal) of its vertex, and the
// two points of a line must snap to different vertices. Every error is an hf::InputError naming the
// file and "line N".
// ---------------------------------------------------------------------------------------------------
#include <string>

#include "geometry/feature_graph.hpp"
#include "geometry/surface_mesh.hpp"

namespace hf {

struct FeatureOptions {
  // An edge is sharp when the angle between its two face normals exceeds this, in (0, 180).
  // 35 degrees: above 30 so that a coarse 12-segment cylinder (30 degree steps) and typical fillet
  // tessellations stay smooth, below 45 so that a 45 degree chamfer still makes two sharp curves.
  double angle_degrees = 35.0;
  // Optional path of a feature file (format above); empty = none.
  std::string feature_file;
  // How far a feature-file point may be from the vertex it names, relative to the bounding-box
  // diagonal (catches wrong units or a file written for another surface).
  double snap_tolerance_relative = 0.01;

  // Noise curves (see "Noise filter" above): drop the curves judged triangulation noise.
  // false = the angle rule and the feature file alone (every curve kept, as before the filter).
  bool drop_noise_curves = true;
  // Judge-and-re-chain rounds at most (dropping a curve can dissolve a junction and so leave its
  // neighbours isolated-ended). On the 42 bench models at most 4 rounds drop something.
  int noise_max_rounds = 8;
  // Roughness ratio (the mean dihedral of the smooth edges beside a curve / the curve's mean
  // dihedral; 0 = a crease between flat faces) above which a curve is noise whatever else it is.
  // A ratio, so that how far a curve exceeds the angle counts: a 90 degree edge tolerates 18 degrees
  // of roughness around it, a 36 degree one 7. 0.2: every curve of the 8 CAD models of the table is
  // at most 0.16; noise networks on organic models lie above it, and dropping them raises the ratio
  // of what they leave (the dropped edges are smooth now).
  double noise_rough_roughness_ratio = 0.2;
  // A closed curve (no junction) of fewer edges is noise: a smooth rim is tessellated finer than
  // this; 3-edge loops around spikes of a scan are not (38 of them on avax_dancer_25k).
  int noise_closed_min_edges = 6;
  // An open curve with an isolated end (that ends on no junction) is noise unless it is at least
  // this long, relative to the bounding-box diagonal, and shows one of the signs below. Real creases
  // meet other creases or fade out over a long run; noise curves are a few edges (organic models:
  // up to 23 % of the diagonal, but all fail the signs below). Below 5 % the organic models have
  // clean, steady curves indistinguishable from a real faint crease, so length is required.
  double noise_isolated_min_length_relative = 0.05;
  // Sign 1, clean: roughness ratio at most this (organic isolated curves longer than 5 %: >= 0.090).
  double noise_clean_roughness_ratio = 0.08;
  // Sign 2, steady: at least noise_steady_min_edges edges whose dihedral angles have a length-weighted
  // standard deviation of at most this, in degrees (a designed crease keeps its angle; e.g. the
  // 8-edge spline runouts of rot_back_spline: 0.54; organic isolated curves of 4+ edges longer than
  // 5 %: >= 1.77 but one, whose roughness ratio 0.54 drops it anyway).
  double noise_steady_spread_degrees = 1.0;
  int noise_steady_min_edges = 4;
  // Sign 3, many edges: a random excursion over the angle threshold does not last this many
  // consecutive edges (organic isolated curves: at most 17).
  int noise_long_min_edges = 20;
};

// What find_features saw, for the stage report.
struct FeatureReport {
  int sharp_by_angle = 0;       // manifold edges sharper than angle_degrees
  int border_edges = 0;         // edges with one triangle (always sharp)
  int non_manifold_edges = 0;   // edges with three or more triangles (always sharp)
  int degenerate_triangles = 0; // zero-area triangles (their edges are not sharp by angle)
  int edges_added = 0;          // edges made sharp by the feature file (were smooth)
  int edges_removed = 0;        // edges made smooth by the feature file (were sharp)
  int corners_forced = 0;       // `corner` lines
  int isolated_end_points = 0;  // open-curve ends that are no junction
  int closed_curves = 0;
  // Noise filter (zero when it is off).
  int noise_curves_dropped = 0;          // curves judged noise (their edges made smooth)
  double noise_longest_world = 0.0;      // length of the longest of them, world units
  double noise_total_length_world = 0.0; // their summed length, world units
  double median_edge_length_world = 0.0; // the input's median edge length (for scale in reports)
  int noise_rounds = 0;                  // judging rounds that dropped something
};

// Throws hf::OptionError for an angle outside (0, 180) or a negative tolerance, hf::IoError if the
// feature file cannot be read, hf::InputError for a bad feature-file line or an empty surface.
FeatureGraph find_features(const SurfaceMesh& surface, const FeatureOptions& options = {},
                           FeatureReport* report = nullptr);

}  // namespace hf
