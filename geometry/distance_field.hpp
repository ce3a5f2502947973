#pragma once
// Signed distance to a closed triangle surface, sampled from an OpenVDB narrow-band level set
// (OpenVDB behind a pimpl). Built once; every query is const and thread-safe.
//
// Accuracy: voxel values are exact distances to the triangles at voxel centres; a query is the
// trilinear interpolation of the 8 voxels around it. Signed distance is 1-Lipschitz, so the error is at
// most sqrt(3)/2 voxel (error_world()) wherever |distance| <= band_width_world(). Farther away the
// sign is still right (the interior is flood-filled with negative background) and the magnitude is
// at least band_width_world() - error_world().
//
// Cavities and nested bodies are right: OpenVDB alone floods the sign from outside, which would make
// a cavity negative, so the shells (vertex-connected triangle sets) are grouped by how many other
// shells contain them and the level sets composed (depth 0 minus depth 1, union depth 2, ...).
// The surface must be closed with non-crossing shells (what the input check guarantees).
#include <cstddef>
#include <memory>

#include "geometry/surface_mesh.hpp"

namespace hf {

struct DistanceFieldOptions {
  // Edge length of a voxel, world units (> 0). The lead ties it to the grid: e.g. cell size / 4.
  double voxel_size_world = 0.25;
  // Distance from the surface, each side, within which values are accurate, world units (> 0).
  double band_width_world = 1.0;
};

class DistanceField {
 public:
  // Throws hf::OptionError for a non-positive voxel size or band, or a voxel too small for the part
  // (more than 2^30 voxels along it: "cell-size"), hf::InputError for an empty surface. Works at any
  // scale and any distance from the origin: OpenVDB sees index coordinates relative to the surface's
  // bounding-box centre, in voxels.
  DistanceField(const SurfaceMesh& surface, const DistanceFieldOptions& options);
  ~DistanceField();
  DistanceField(DistanceField&&) noexcept;
  DistanceField& operator=(DistanceField&&) noexcept;

  // Negative inside, world units.
  double signed_distance(const Vec3& p) const;

  double voxel_size_world() const;
  double band_width_world() const;  // as requested; the stored band is one voxel wider
  double error_world() const;       // sqrt(3)/2 voxel
  std::size_t active_voxel_count() const;
  std::size_t memory_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hf
