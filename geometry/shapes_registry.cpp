// The crank-shaft default case and the registry of named scenario shapes.
#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

#include "geometry/shapes.hpp"
#include "src/common/errors.hpp"
#include "src/common/text.hpp"

namespace hf::shapes {
namespace {

constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const std::string& option, const std::string& message) {
  if (!ok) throw OptionError(option, message);
}

std::vector<Point2> circle_polygon(double cx, double cy, double r, int segments) {
  std::vector<Point2> out;
  for (int i = 0; i < segments; ++i) {
    const double a = 2.0 * kPi * i / segments;
    out.push_back({cx + r * std::cos(a), cy + r * std::sin(a)});
  }
  return out;
}

// Parameter values of one generate_shape call, checked against the generator's declaration.
class Args {
 public:
  Args(const ShapeGenerator& g, const std::map<std::string, double>& given) : shape_(g.name) {
    for (const auto& p : g.parameters) values_[p.name] = p.default_value;
    for (const auto& [key, value] : given) {
      if (!values_.count(key)) {
        std::string valid;
        for (const auto& p : g.parameters) valid += (valid.empty() ? "" : ", ") + p.name;
        throw OptionError(shape_ + "." + key,
                          "unknown parameter of shape " + shape_ + "; valid: " + (valid.empty() ? "(none)" : valid));
      }
      if (!std::isfinite(value)) throw OptionError(shape_ + "." + key, "must be a finite number");
      values_[key] = value;
    }
  }
  double num(const std::string& key) const { return values_.at(key); }
  double positive(const std::string& key) const {
    const double v = num(key);
    require(v > 0.0, shape_ + "." + key, "must be positive, got " + fmt(v));
    return v;
  }
  int count(const std::string& key, int minimum, int multiple_of = 1) const {
    const double v = num(key);
    require(v == std::floor(v) && v >= minimum && v <= 1e6, shape_ + "." + key,
            "must be an integer >= " + std::to_string(minimum) + ", got " + fmt(v));
    const int n = static_cast<int>(v);
    require(n % multiple_of == 0, shape_ + "." + key, "must be a multiple of " + std::to_string(multiple_of));
    return n;
  }
  const std::string& shape() const { return shape_; }

 private:
  std::string shape_;
  std::map<std::string, double> values_;
};

struct Entry {
  ShapeGenerator info;
  std::function<SurfaceMesh(const Args&)> build;
};

SurfaceMesh make_crank(const Args& a) {
  CrankshaftParams p;
  p.main_journal_radius = a.positive("main_journal_radius");
  p.main_journal_length = a.positive("main_journal_length");
  p.collar_radius = a.positive("collar_radius");
  p.collar_length = a.positive("collar_length");
  p.web_thickness = a.positive("web_thickness");
  p.web_half_width = a.positive("web_half_width");
  p.pin_radius = a.positive("pin_radius");
  p.pin_offset = a.positive("pin_offset");
  p.pin_half_length = a.positive("pin_half_length");
  p.segments = a.count("segments", 8, 4);
  return crankshaft_quarter(p);
}

const std::vector<Entry>& entries() {
  static const std::vector<Entry> all = [] {
    std::vector<Entry> e;
    e.push_back({{"box", "axis-aligned box [0, size_x] x [0, size_y] x [0, size_z]",
                  {{"size_x", 1.0, "edge along x, world units"},
                   {"size_y", 1.0, "edge along y, world units"},
                   {"size_z", 1.0, "edge along z, world units"}}},
                 [](const Args& a) {
                   return box(Vec3::Zero(), Vec3(a.positive("size_x"), a.positive("size_y"), a.positive("size_z")));
                 }});
    e.push_back({{"l_block", "L-shaped prism: [0, size_x] x [0, size_y] minus the corner notch at (size_x, size_y), "
                             "extruded over [0, size_z] (one concave edge)",
                  {{"size_x", 2.0, "outer extent along x, world units"},
                   {"size_y", 2.0, "outer extent along y, world units"},
                   {"size_z", 1.0, "thickness along z, world units"},
                   {"notch_x", 1.0, "notch extent along x, world units (< size_x)"},
                   {"notch_y", 1.0, "notch extent along y, world units (< size_y)"}}},
                 [](const Args& a) {
                   const double sx = a.positive("size_x"), sy = a.positive("size_y"), nx = a.positive("notch_x"),
                                ny = a.positive("notch_y");
                   require(nx < sx, "l_block.notch_x", "must be smaller than size_x");
                   require(ny < sy, "l_block.notch_y", "must be smaller than size_y");
                   return extrusion({{0, 0}, {sx, 0}, {sx, sy - ny}, {sx - nx, sy - ny}, {sx - nx, sy}, {0, sy}}, {},
                                    0.0, a.positive("size_z"));
                 }});
    e.push_back({{"cylinder", "cylinder along z, base centre at the origin",
                  {{"radius", 1.0, "world units"},
                   {"height", 2.0, "world units"},
                   {"segments", 32, "facets around (integer >= 3)"}}},
                 [](const Args& a) {
                   return cylinder(Vec3::Zero(), Vec3(0, 0, a.positive("height")), a.positive("radius"),
                                   a.count("segments", 3));
                 }});
    e.push_back({{"stepped_shaft", "two or three coaxial cylinders stacked along z from z = 0 (a surface of "
                                   "revolution: sharp circular steps)",
                  {{"radius1", 1.0, "first section radius, world units"},
                   {"length1", 2.0, "first section length, world units"},
                   {"radius2", 0.6, "second section radius, world units (differs from radius1)"},
                   {"length2", 2.0, "second section length, world units"},
                   {"radius3", 0.0, "third section radius, world units; 0 = only two sections"},
                   {"length3", 1.0, "third section length, world units (ignored when radius3 = 0)"},
                   {"segments", 32, "facets around (integer >= 3)"}}},
                 [](const Args& a) {
                   const double r1 = a.positive("radius1"), l1 = a.positive("length1"), r2 = a.positive("radius2"),
                                l2 = a.positive("length2"), r3 = a.num("radius3");
                   require(r2 != r1, "stepped_shaft.radius2", "must differ from radius1 (else there is no step)");
                   require(r3 >= 0.0, "stepped_shaft.radius3", "must be >= 0");
                   std::vector<Point2> profile = {{0, 0}, {r1, 0}, {r1, l1}, {r2, l1}, {r2, l1 + l2}};
                   double top = l1 + l2;
                   if (r3 > 0.0) {
                     require(r3 != r2, "stepped_shaft.radius3", "must differ from radius2 (or be 0)");
                     top += a.positive("length3");
                     profile.push_back({r3, l1 + l2});
                     profile.push_back({r3, top});
                   }
                   profile.push_back({0, top});
                   return revolved(profile, a.count("segments", 3));
                 }});
    e.push_back({{"plate_with_holes", "plate [0, size_x] x [0, size_y] x [0, thickness] with `holes` round "
                                      "through-holes evenly spaced along x on the mid line (genus = holes)",
                  {{"size_x", 10.0, "world units"},
                   {"size_y", 4.0, "world units"},
                   {"thickness", 1.0, "world units"},
                   {"holes", 2, "number of holes (integer >= 0)"},
                   {"hole_radius", 1.0, "world units"},
                   {"segments", 32, "facets around each hole (integer >= 3)"}}},
                 [](const Args& a) {
                   const double sx = a.positive("size_x"), sy = a.positive("size_y"), r = a.positive("hole_radius");
                   const int holes = a.count("holes", 0), seg = a.count("segments", 3);
                   const double pitch = sx / std::max(holes, 1);
                   require(holes == 0 || (2.0 * r < pitch && 2.0 * r < sy), "plate_with_holes.hole_radius",
                           "holes must fit: 2 * hole_radius < size_x / holes and < size_y");
                   std::vector<std::vector<Point2>> loops;
                   for (int i = 0; i < holes; ++i) loops.push_back(circle_polygon((i + 0.5) * pitch, 0.5 * sy, r, seg));
                   // Outer edges split to about the hole facet length, so the cap has no long slivers.
                   const double step = 2.0 * kPi * r / seg;
                   std::vector<Point2> outer;
                   const Point2 corners[4] = {{0, 0}, {sx, 0}, {sx, sy}, {0, sy}};
                   for (int c = 0; c < 4; ++c) {
                     const Point2 &p0 = corners[c], &p1 = corners[(c + 1) % 4];
                     const double len = std::hypot(p1[0] - p0[0], p1[1] - p0[1]);
                     const int pieces = std::max(1, static_cast<int>(std::ceil(len / step)));
                     for (int k = 0; k < pieces; ++k)
                       outer.push_back({p0[0] + (p1[0] - p0[0]) * k / pieces, p0[1] + (p1[1] - p0[1]) * k / pieces});
                   }
                   return extrusion(outer, loops, 0.0, a.positive("thickness"));
                 }});
    e.push_back({{"t_slot_block", "block [0, width] x [0, height] x [0, length] with a T-shaped slot open at "
                                  "y = height, running along z (many concave edges)",
                  {{"width", 6.0, "block extent along x, world units"},
                   {"height", 4.0, "block extent along y, world units"},
                   {"length", 6.0, "block and slot extent along z, world units"},
                   {"neck_width", 1.5, "slot opening width, world units"},
                   {"neck_depth", 1.0, "slot opening depth from the top, world units"},
                   {"head_width", 3.5, "wide part of the slot, world units (> neck_width, < width)"},
                   {"head_height", 1.2, "wide part height, world units"}}},
                 [](const Args& a) {
                   const double w = a.positive("width"), h = a.positive("height"), nw = a.positive("neck_width"),
                                nd = a.positive("neck_depth"), hw = a.positive("head_width"),
                                hh = a.positive("head_height");
                   require(nw < hw, "t_slot_block.neck_width", "must be smaller than head_width");
                   require(hw < w, "t_slot_block.head_width", "must be smaller than width");
                   require(nd + hh < h, "t_slot_block.head_height", "neck_depth + head_height must be below height");
                   const double c = 0.5 * w, yb = h - nd - hh, yn = h - nd;
                   return extrusion({{0, 0},
                                     {w, 0},
                                     {w, h},
                                     {c + nw / 2, h},
                                     {c + nw / 2, yn},
                                     {c + hw / 2, yn},
                                     {c + hw / 2, yb},
                                     {c - hw / 2, yb},
                                     {c - hw / 2, yn},
                                     {c - nw / 2, yn},
                                     {c - nw / 2, h},
                                     {0, h}},
                                    {}, 0.0, a.positive("length"));
                 }});
    e.push_back({{"sphere", "icosphere centred at the origin (no sharp edges)",
                  {{"radius", 1.0, "world units"},
                   {"subdivisions", 3, "icosahedron refinements, 20 * 4^n triangles (integer 0..8)"}}},
                 [](const Args& a) {
                   return sphere(Vec3::Zero(), a.positive("radius"), a.count("subdivisions", 0));
                 }});
    e.push_back({{"torus", "torus about the z axis through the origin (genus 1, no sharp edges)",
                  {{"major_radius", 2.0, "centre of the tube to the axis, world units"},
                   {"minor_radius", 0.75, "tube radius, world units (< major_radius)"},
                   {"major_segments", 48, "facets around the axis (integer >= 3)"},
                   {"minor_segments", 24, "facets around the tube (integer >= 3)"}}},
                 [](const Args& a) {
                   return torus(Vec3::Zero(), a.positive("major_radius"), a.positive("minor_radius"),
                                a.count("major_segments", 3), a.count("minor_segments", 3));
                 }});
    e.push_back({{"two_bodies", "two disjoint cubes side by side along x (two shells)",
                  {{"size", 1.0, "cube edge, world units"}, {"gap", 0.5, "distance between the cubes, world units"}}},
                 [](const Args& a) {
                   const double s = a.positive("size"), g = a.positive("gap");
                   return merged(box(Vec3::Zero(), Vec3(s, s, s)), box(Vec3(s + g, 0, 0), Vec3(2 * s + g, s, s)));
                 }});
    e.push_back({{"cavity_box", "cube [0, size]^3 with a closed inner void at its centre: a sphere, or a cube "
                                "when cavity_box = 1 (two shells, the inner one inverted)",
                  {{"size", 4.0, "outer cube edge, world units"},
                   {"cavity_radius", 1.0, "sphere radius, or half the edge of the cubic void, world units"},
                   {"cavity_box", 0, "0 = spherical void, 1 = cubic void"},
                   {"subdivisions", 3, "icosphere refinements of a spherical void (integer 0..8)"}}},
                 [](const Args& a) {
                   const double s = a.positive("size"), r = a.positive("cavity_radius");
                   const int kind = a.count("cavity_box", 0);
                   require(kind <= 1, "cavity_box.cavity_box", "must be 0 (sphere) or 1 (cube)");
                   require(r < 0.5 * s, "cavity_box.cavity_radius", "must be smaller than size / 2");
                   const Vec3 c = Vec3::Constant(0.5 * s);
                   const SurfaceMesh inner = kind == 0 ? sphere(c, r, a.count("subdivisions", 0))
                                                       : box(c - Vec3::Constant(r), c + Vec3::Constant(r));
                   return merged(box(Vec3::Zero(), Vec3(s, s, s)), inverted(inner));
                 }});
    const CrankshaftParams d;
    e.push_back({{"crankshaft_quarter", "the default case: a quarter of a forged crank shaft in x >= 0, y >= 0 "
                                        "(millimetres; see CrankshaftParams)",
                  {{"main_journal_radius", d.main_journal_radius, "mm"},
                   {"main_journal_length", d.main_journal_length, "mm"},
                   {"collar_radius", d.collar_radius, "the step next to the web, mm"},
                   {"collar_length", d.collar_length, "mm"},
                   {"web_thickness", d.web_thickness, "along x, mm"},
                   {"web_half_width", d.web_half_width, "in y, and the radius of the rounded end, mm"},
                   {"pin_radius", d.pin_radius, "mm"},
                   {"pin_offset", d.pin_offset, "crank throw in z, mm"},
                   {"pin_half_length", d.pin_half_length, "from the symmetry plane x = 0 to the web, mm"},
                   {"segments", static_cast<double>(d.segments), "facets around each cylinder (multiple of 4)"}}},
                 make_crank});
    e.push_back({{"rotated_box", "box [0, size_x] x [0, size_y] x [0, size_z] rotated about z, then about x, "
                                 "around the origin (faces not aligned with the grid)",
                  {{"size_x", 2.0, "world units"},
                   {"size_y", 1.0, "world units"},
                   {"size_z", 1.0, "world units"},
                   {"angle_z_degrees", 30.0, "first rotation, about z"},
                   {"angle_x_degrees", 20.0, "second rotation, about x"}}},
                 [](const Args& a) {
                   const double to_rad = kPi / 180.0;
                   const Eigen::Matrix3d r =
                       (Eigen::AngleAxisd(a.num("angle_x_degrees") * to_rad, Vec3::UnitX()) *
                        Eigen::AngleAxisd(a.num("angle_z_degrees") * to_rad, Vec3::UnitZ()))
                           .toRotationMatrix();
                   return transformed(
                       box(Vec3::Zero(), Vec3(a.positive("size_x"), a.positive("size_y"), a.positive("size_z"))), r,
                       Vec3::Zero());
                 }});
    std::sort(e.begin(), e.end(), [](const Entry& x, const Entry& y) { return x.info.name < y.info.name; });
    return e;
  }();
  return all;
}

}  // namespace

SurfaceMesh crankshaft_quarter(const CrankshaftParams& p) {
  const char* o = "crankshaft_quarter";
  for (auto [name, v] : {std::pair{"main_journal_radius", p.main_journal_radius},
                         {"main_journal_length", p.main_journal_length}, {"collar_radius", p.collar_radius},
                         {"collar_length", p.collar_length}, {"web_thickness", p.web_thickness},
                         {"web_half_width", p.web_half_width}, {"pin_radius", p.pin_radius},
                         {"pin_offset", p.pin_offset}, {"pin_half_length", p.pin_half_length}})
    require(v > 0.0 && std::isfinite(v), std::string(o) + "." + name, "must be positive");
  require(p.segments >= 8 && p.segments % 4 == 0, "crankshaft_quarter.segments",
          "must be a multiple of 4 and >= 8 (so the symmetry plane y = 0 cuts through vertices)");
  require(p.main_journal_radius < p.collar_radius, "crankshaft_quarter.collar_radius",
          "must exceed main_journal_radius (the collar is a step up)");
  require(p.collar_radius < p.web_half_width, "crankshaft_quarter.collar_radius", "must be smaller than web_half_width");
  require(p.collar_radius <= p.pin_offset, "crankshaft_quarter.collar_radius", "must not exceed pin_offset");
  require(p.pin_radius < p.web_half_width, "crankshaft_quarter.pin_radius", "must be smaller than web_half_width");

  const double x_web = p.pin_half_length, t = p.web_thickness, w = p.web_half_width;
  const double x_collar_end = x_web + t + p.collar_length;
  const double x_end = x_collar_end + p.main_journal_length;
  const Vec3 pin_axis_point(0.0, 0.0, p.pin_offset);
  const int n = p.segments;
  // Pieces overlap in volume (the pin starts at x < 0 and ends inside the web, collar and journal
  // start inside the web at different x) so no two caps are coplanar inside the part.
  // Concentric cylinders (pin and rounded web end, journal and collar) get n and n + 4 facets:
  // gcd(n, n + 4) = 4, so their fan rays coincide only at the exact multiples of 90 degrees.
  // Equal counts would put a fan ray of the outer cap within rounding of every inner ring vertex,
  // and corefinement would create vertices an ulp apart (degenerate triangles after rounding).
  const double pin_start = -0.25 * p.pin_half_length;
  std::vector<BooleanStep> steps;
  steps.push_back({BooleanOp::unite, box(Vec3(x_web, -w, -w), Vec3(x_web + t, w, p.pin_offset))});
  steps.push_back({BooleanOp::unite, cylinder(Vec3(x_web, 0, p.pin_offset), Vec3(t, 0, 0), w, n + 4)});
  steps.push_back({BooleanOp::unite, cylinder(Vec3(x_web + 0.35 * t, 0, 0),
                                              Vec3(x_collar_end - x_web - 0.35 * t, 0, 0), p.collar_radius, n + 4)});
  steps.push_back({BooleanOp::unite, cylinder(Vec3(x_web + 0.2 * t, 0, 0), Vec3(x_end - x_web - 0.2 * t, 0, 0),
                                              p.main_journal_radius, n)});
  // Keep the quadrant x >= 0, y >= 0.
  const double big = 2.0 * (w + p.pin_offset + x_end);
  steps.push_back({BooleanOp::intersect, box(Vec3(0, 0, -big), Vec3(big, big, big))});
  const SurfaceMesh pin =
      cylinder(pin_axis_point + Vec3(pin_start, 0, 0), Vec3(x_web + 0.5 * t - pin_start, 0, 0), p.pin_radius, n);
  return boolean_sequence(pin, steps);
}

const std::vector<ShapeGenerator>& shape_generators() {
  static const std::vector<ShapeGenerator> all = [] {
    std::vector<ShapeGenerator> g;
    for (const auto& e : entries()) g.push_back(e.info);
    return g;
  }();
  return all;
}

SurfaceMesh generate_shape(const std::string& name, const std::map<std::string, double>& params) {
  for (const auto& e : entries())
    if (e.info.name == name) {
      return e.build(Args(e.info, params));
    }
  std::string valid;
  for (const auto& e : entries()) valid += (valid.empty() ? "" : ", ") + e.info.name;
  throw OptionError("shape", "unknown shape '" + name + "'; valid: " + valid);
}

}  // namespace hf::shapes
