#pragma once
// The smoother's frame: positions relative to the domain's bounding-box centre, divided by its
// longest side, so the part is about one unit across and centred at the origin whatever its units
// and place. Ceres' stopping tests are absolute (gradient_tolerance) or relative to |x|
// (parameter_tolerance: a part 10^6 from the origin stopped at once), so in world units the same
// part in mm and in m was smoothed differently; in this frame it is the same problem to rounding.
#include <algorithm>

#include "geometry/domain.hpp"

namespace hf::smoothing_detail {

struct Frame {
  Vec3 centre = Vec3::Zero();
  double size = 1.0;  // world units per frame unit
  Vec3 to_frame(const Vec3& world) const { return (world - centre) / size; }
  Vec3 to_world(const Vec3& local) const { return centre + size * local; }
};

inline Frame frame_of(const Domain& domain) {
  const Box3 b = domain.bounds();
  Frame f;
  if (b.empty() || !b.lo.allFinite() || !b.hi.allFinite()) return f;
  const double longest = b.size().maxCoeff();
  f.centre = b.centre();
  f.size = longest > 0.0 ? longest : 1.0;
  return f;
}

// `inner` seen in frame `f`: every query maps its point to world units, asks, and maps the answer back.
class FramedDomain final : public Domain {
 public:
  FramedDomain(const Domain& inner, const Frame& f) : d_(inner), f_(f) {}
  double signed_distance(const Vec3& p) const override { return d_.signed_distance(f_.to_world(p)) / f_.size; }
  double distance_error_world() const override { return d_.distance_error_world() / f_.size; }
  double band_width_world() const override { return d_.band_width_world() / f_.size; }
  bool box_intersects_surface(const Vec3& lo, const Vec3& hi) const override {
    return d_.box_intersects_surface(f_.to_world(lo), f_.to_world(hi));
  }
  bool inside(const Vec3& p) const override { return d_.inside(f_.to_world(p)); }
  Vec3 closest_on_surface(const Vec3& p) const override { return f_.to_frame(d_.closest_on_surface(f_.to_world(p))); }
  Vec3 closest_on_patch(const Vec3& p, int patch) const override {
    return f_.to_frame(d_.closest_on_patch(f_.to_world(p), patch));
  }
  Vec3 closest_on_curve(const Vec3& p, int curve) const override {
    return f_.to_frame(d_.closest_on_curve(f_.to_world(p), curve));
  }
  Vec3 junction_position(int junction) const override { return f_.to_frame(d_.junction_position(junction)); }
  int closest_patch(const Vec3& p) const override { return d_.closest_patch(f_.to_world(p)); }
  int patch_count() const override { return d_.patch_count(); }
  int curve_count() const override { return d_.curve_count(); }
  int junction_count() const override { return d_.junction_count(); }
  Box3 bounds() const override {
    const Box3 b = d_.bounds();
    Box3 out;
    out.extend(f_.to_frame(b.lo));
    out.extend(f_.to_frame(b.hi));
    return out;
  }

 private:
  const Domain& d_;
  Frame f_;
};

}  // namespace hf::smoothing_detail
