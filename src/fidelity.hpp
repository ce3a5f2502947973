#pragma once
// How closely a hex mesh follows the input boundary: two-sided Hausdorff and mean distances
// between the mesh boundary and the input surface, the distance between each characteristic
// curve and its chain of mesh edges, and the volume difference. Lengths are in world units;
// *_relative values are divided by the input surface's bounding-box diagonal.
//
// Surface distances: each side is sampled with area-weighted random points (deterministic for a
// seed) plus all its vertices, and each sample's exact distance to the other side is taken
// (hf::TriangleIndex). Maxima use every sample, and the 32 farthest random samples are refined by
// a pattern search inside their triangle (random points alone underestimate a maximum); means use
// the area-weighted random samples only, so they estimate the area average of the distance.
// Curve distances: both polylines are sampled at their vertices and at evenly spaced points on
// every segment; each sample's exact distance to the other polyline is taken, and every local
// maximum of the samples is refined by golden-section search (exact for the polylines here:
// the distance along a segment is piecewise smooth and the spacing brackets each maximum).
#include <cstdint>
#include <vector>

#include "geometry/feature_graph.hpp"
#include "geometry/surface_mesh.hpp"
#include "src/hex_mesh.hpp"

namespace hf {

struct FidelityOptions {
  int surface_samples = 20000;        // area-weighted random points on each of the two surfaces (>= 0)
  std::uint64_t seed = 1;             // seed of the sampling (the same seed gives the same report)
  double curve_sample_spacing_relative = 1e-3;  // curve sample spacing / input bbox diagonal (> 0)
};

struct CurveFidelity {
  int curve = -1;                    // index into FeatureGraph::curves
  bool has_path = false;             // false: no CharacteristicPath for the curve (not captured)
  double curve_to_path_max = 0.0;    // largest distance from the curve to the mesh edge chain
  double path_to_curve_max = 0.0;    // largest distance from the mesh edge chain to the curve
  double max_distance = 0.0;         // the larger of the two (Hausdorff distance of the polylines)
  double max_distance_relative = 0.0;
};

struct FidelityReport {
  double bbox_diagonal = 0.0;          // of the input surface
  int mesh_samples = 0;                // boundary samples on the mesh (random + vertices)
  int surface_samples = 0;             // samples on the input surface (random + vertices)
  double mesh_to_surface_max = 0.0;    // one-sided: mesh boundary -> input surface
  double mesh_to_surface_mean = 0.0;
  double surface_to_mesh_max = 0.0;    // one-sided: input surface -> mesh boundary
  double surface_to_mesh_mean = 0.0;
  double hausdorff = 0.0;              // max of the two one-sided maxima
  double hausdorff_relative = 0.0;
  double mean_distance = 0.0;          // average of the two one-sided means
  double mean_distance_relative = 0.0;
  double mesh_volume = 0.0;            // sum of the exact hex volumes
  bool surface_closed = true;          // every surface edge has exactly two triangles
  double surface_volume = 0.0;         // signed volume enclosed by the input surface (NaN if open)
  double volume_difference_relative = 0.0;  // (mesh_volume - surface_volume) / |surface_volume| (NaN if open)
  std::vector<CurveFidelity> curves;   // one per FeatureGraph curve, in order
  int curves_without_path = 0;
  double curve_max_distance_relative = 0.0;  // worst max_distance_relative over curves with a path
};

// Throws InputError if the surface or the mesh boundary has no triangles, OptionError for a
// negative sample count or a non-positive spacing, InvariantError if a path names a curve or node that does not exist.
// `features` and `paths` may be empty (then no curve is measured).
FidelityReport measure_fidelity(const HexMesh& mesh, const SurfaceMesh& surface, const FeatureGraph& features,
                                const std::vector<CharacteristicPath>& paths, const FidelityOptions& options = {});

// Signed volume enclosed by a closed, outward-oriented triangle surface (divergence theorem).
double enclosed_volume(const SurfaceMesh& surface);

// Largest distance from polyline `a` to polyline `b` (one-sided Hausdorff distance), sampled
// every `spacing_world` along `a` and refined as above. A closed polyline wraps from its last
// point to its first. Infinity if either is empty; OptionError if spacing_world <= 0.
double polyline_max_distance(const std::vector<Vec3>& a, bool a_closed, const std::vector<Vec3>& b, bool b_closed,
                             double spacing_world);

}  // namespace hf
