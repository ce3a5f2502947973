#pragma once
// Procedural closed surfaces for tests and scenarios: exact primitives, and booleans of them
// through CGAL's corefinement (so the test geometry has exact sharp edges).
// Every result is closed, manifold and outward-oriented.
#include <array>
#include <map>
#include <string>
#include <vector>

#include "geometry/surface_mesh.hpp"

namespace hf::shapes {

using Point2 = std::array<double, 2>;

// Axis-aligned box, 12 triangles.
SurfaceMesh box(const Vec3& lo, const Vec3& hi);
// Cylinder from base centre along axis (its length is the height); `segments` facets around,
// one vertex at angle 0 so a symmetry plane through the axis cuts exactly through vertices.
SurfaceMesh cylinder(const Vec3& base_centre, const Vec3& axis, double radius, int segments);
// Sphere by subdivided icosahedron (20 * 4^subdivisions triangles).
SurfaceMesh sphere(const Vec3& centre, double radius, int subdivisions);
// Torus about the z axis through centre.
SurfaceMesh torus(const Vec3& centre, double major_radius, double minor_radius, int major_segments,
                  int minor_segments);
// Prism: a simple polygon (counter-clockwise, in the xy plane) with optional holes (clockwise or
// not: orientation is fixed internally), extruded from z0 to z1.
SurfaceMesh extrusion(const std::vector<Point2>& outer, const std::vector<std::vector<Point2>>& holes, double z0,
                      double z1);
// Solid of revolution about the z axis: profile points (r, z) from a point on the axis (r = 0)
// through points with r > 0 back to a point on the axis; the closed profile must be simple.
// Either orientation; `segments` facets around, one vertex at angle 0 (on +x).
SurfaceMesh revolved(const std::vector<Point2>& profile, int segments);

// Rigid transform: p -> rotation * p + translation.
SurfaceMesh transformed(const SurfaceMesh& s, const Eigen::Matrix3d& rotation, const Vec3& translation);
// Disjoint union of shells (no intersection test): two bodies, or a body and an inverted inner shell.
SurfaceMesh merged(const SurfaceMesh& a, const SurfaceMesh& b);
// Flip every triangle (an inner shell of a cavity).
SurfaceMesh inverted(const SurfaceMesh& s);

// Re-triangulates every maximal edge-connected set of exactly coplanar, equally facing triangles
// by a constrained Delaunay triangulation of its boundary loops. No vertex moves or is added; a
// vertex inside a flat region, or on the straight border between exactly two flat regions, is
// dropped; every other vertex is kept. The surface is the same point set with fewer, better
// triangles. A region that is not a polygon with holes, or whose triangulation would not cover
// exactly its area, keeps its triangles (and its vertices). Throws hf::InputError if the surface
// is not an oriented manifold.
SurfaceMesh retriangulated_flat_regions(const SurfaceMesh& s);

// Exact booleans: CGAL corefinement on an exact kernel; the result's flat regions are
// re-triangulated as above on the exact points (corefinement leaves slivers, and points on tilted
// planes stop being coplanar once rounded), then rounded to double once. Throws hf::InputError for
// an operand that is open, non-manifold, self-intersecting or inside out, or when CGAL fails.
SurfaceMesh boolean_union(const SurfaceMesh& a, const SurfaceMesh& b);
SurfaceMesh boolean_difference(const SurfaceMesh& a, const SurfaceMesh& b);
SurfaceMesh boolean_intersection(const SurfaceMesh& a, const SurfaceMesh& b);
// A chain of booleans applied left to right, all in exact arithmetic, rounded to double once at
// the end (rounding between steps could create tiny self-intersections).
enum class BooleanOp { unite, subtract, intersect };
struct BooleanStep {
  BooleanOp op = BooleanOp::unite;
  SurfaceMesh operand;
};
SurfaceMesh boolean_sequence(const SurfaceMesh& first, const std::vector<BooleanStep>& steps);

// The built-in default case: a quarter of a forged crank shaft (the paper's application):
// main journal, crank web, crank pin, a step (collar), cut by the two symmetry planes x = 0 and y = 0,
// so the part lies in x >= 0, y >= 0. Millimetres.
struct CrankshaftParams {
  double main_journal_radius = 20.0;
  double main_journal_length = 40.0;
  double collar_radius = 26.0;      // the step next to the web
  double collar_length = 6.0;
  double web_thickness = 16.0;
  double web_half_width = 28.0;     // in y
  double pin_radius = 16.0;
  double pin_offset = 34.0;         // crank throw, in z
  double pin_half_length = 14.0;    // from the symmetry plane x = 0 to the web
  int segments = 72;                // facets around pin and journal (multiple of 4); web end and collar get + 4
};
SurfaceMesh crankshaft_quarter(const CrankshaftParams& params = {});
// Layout along x (x >= 0): crank pin (axis y = 0, z = pin_offset) on [0, pin_half_length], web on
// [pin_half_length, + web_thickness] (a slab |y| <= web_half_width, -web_half_width <= z <=
// pin_offset, rounded by a cylinder of radius web_half_width about the pin axis), collar, then
// the main journal (axis = x axis). Requires segments % 4 == 0, main_journal_radius <
// collar_radius < web_half_width, pin_radius < web_half_width, collar_radius <= pin_offset.

// Named generators for scenarios. Every parameter is a number (counts must be integral).
struct ShapeParameter {
  std::string name;
  double default_value = 0.0;
  std::string doc;  // meaning and unit
};
struct ShapeGenerator {
  std::string name;
  std::string doc;
  std::vector<ShapeParameter> parameters;
};
// All generators, sorted by name.
const std::vector<ShapeGenerator>& shape_generators();
// Builds the named shape; missing parameters take their defaults. Unknown name or parameter,
// or a value out of range -> hf::OptionError naming the valid choices.
SurfaceMesh generate_shape(const std::string& name, const std::map<std::string, double>& params = {});

}  // namespace hf::shapes
