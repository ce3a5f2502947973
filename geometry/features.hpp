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

  // Noise curves (see "Noise filter" above): drop the curves that are triangulation noise.
  bool drop_noise_curves = true;
  int noise_max_rounds = 4;
  double noise_isolated_min_length_relative = 0.05;
  double noise_clean_roughness_ratio = 0.1;
  double noise_rough_roughness_ratio = 0.2;
  int noise_closed_min_edges = 6;
  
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
  double median_edge_length_world = 0.0; // the input's typical edge length the filter compared with
};

// Throws hf::OptionError for an angle outside (0, 180) or a negative tolerance, hf::IoError if the
// feature file cannot be read, hf::InputError for a bad feature-file line or an empty surface.
FeatureGraph find_features(const SurfaceMesh& surface, const FeatureOptions& options = {},
                           FeatureReport* report = nullptr);

}  // namespace hf
