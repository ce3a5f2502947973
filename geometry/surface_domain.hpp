#pragma once
// The analysis domain of a closed triangle surface: hf::Domain (geometry/domain.hpp) answered by
//   - signed_distance: an OpenVDB narrow-band level set (geometry/distance_field.hpp): within
//     distance_error_world() (sqrt(3)/2 voxel) of the true signed distance where that is at most
//     band_width_world() in magnitude; farther away the sign is right and the magnitude is at least
//     band_width_world() - distance_error_world();
//   - box_intersects_surface, inside: exact predicates on a CGAL AABB tree of all triangles
//     (inside: ray parity, retrying another ray on a degenerate hit; a point on the surface counts
//     as inside);
//   - closest_on_surface / closest_on_patch / closest_on_curve: exact closest points (double
//     arithmetic) from bounding-volume hierarchies over all triangles, each patch's triangles, and
//     each curve's polyline segments (geometry/internal/closest_bvh.hpp; 2.2x faster than CGAL's
//     AABB_tree::closest_point, which visits children in fixed order through filtered predicates);
//   - closest_patch: patch of the closest triangle; among triangles that meet at the closest point's
//     edge or vertex and lie equally close (1e-10 of the bounding-box diagonal), the lowest patch id.
// Every query is const and thread-safe. Ids out of range throw hf::InvariantError.
#include <memory>

#include "geometry/domain.hpp"
#include "geometry/feature_graph.hpp"
#include "geometry/surface_mesh.hpp"

namespace hf {

struct DomainOptions {
  // Voxel edge of the distance field, world units (> 0); e.g. grid cell size / 4.
  double voxel_size_world = 0.25;
  // Half-width of the accurate band of the distance field, world units (> 0); e.g. 3 cells.
  double band_width_world = 1.0;
};

// `features` must come from find_features on this same surface (checked: sizes and ids).
// Throws hf::OptionError for bad options, hf::InputError for an empty surface, hf::InvariantError for
// a feature graph that does not fit the surface.
std::unique_ptr<Domain> make_surface_domain(const SurfaceMesh& surface, const FeatureGraph& features,
                                            const DomainOptions& options = {});

}  // namespace hf
