#pragma once
// The queries every later stage asks of the analysis domain, behind one plain interface so that
// OpenVDB and CGAL stay inside geometry/ and stages can be tested against analytic shapes.
//
// The concrete implementation (SurfaceDomain, geometry/surface_domain.hpp) answers distance and
// inside/outside from an OpenVDB signed-distance field and closest points exactly from CGAL AABB
// trees (one per patch) and curve polylines.
#include "src/common/vec3.hpp"

namespace hf {

class Domain {
 public:
  virtual ~Domain() = default;

  // Signed distance to the surface, world units, negative inside. Approximate (trilinear on the
  // distance field) to within distance_error_world() inside the narrow band; beyond the band the
  // magnitude is at least band_width_world() and the sign is right.
  virtual double signed_distance(const Vec3& p) const = 0;
  virtual double distance_error_world() const = 0;
  virtual double band_width_world() const = 0;

  // Exact: does the closed box [lo, hi] touch the surface (any triangle intersects it)?
  virtual bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const = 0;
  // Exact point-in-solid for a point not on the surface.
  virtual bool inside(const Vec3& p) const = 0;

  // Exact closest points (they drive the smoothing constraints).
  virtual Vec3 closest_on_surface(const Vec3& p) const = 0;
  virtual Vec3 closest_on_patch(const Vec3& p, int patch) const = 0;
  virtual Vec3 closest_on_curve(const Vec3& p, int curve) const = 0;
  virtual Vec3 junction_position(int junction) const = 0;
  // Surface patch whose triangle is closest to p (ties: lowest id).
  virtual int closest_patch(const Vec3& p) const = 0;

  virtual int patch_count() const = 0;
  virtual int curve_count() const = 0;
  virtual int junction_count() const = 0;
  virtual Box3 bounds() const = 0;
};

}  // namespace hf
