#pragma once
// Procedural closed surfaces for tests and scenarios: exact primitives, and booleans of them
// through CGAL's corefinement (so the test geometry has exact sharp edges).
// Every result is closed, manifold and outward-oriented.
#include <array>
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

// Rigid transform: p -> rotation * p + translation.
SurfaceMesh transformed(const SurfaceMesh& s, const Eigen::Matrix3d& rotation, const Vec3& translation);
// Disjoint union of shells (no intersection test): two bodies, or a body and an inverted inner shell.
SurfaceMesh merged(const SurfaceMesh& a, const SurfaceMesh& b);
// Flip every triangle (an inner shell of a cavity).
SurfaceMesh inverted(const SurfaceMesh& s);

// Exact booleans (CGAL corefinement on an exact kernel, result rounded to double).
SurfaceMesh boolean_union(const SurfaceMesh& a, const SurfaceMesh& b);
SurfaceMesh boolean_difference(const SurfaceMesh& a, const SurfaceMesh& b);
SurfaceMesh boolean_intersection(const SurfaceMesh& a, const SurfaceMesh& b);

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
  int segments = 72;                // facets around each cylinder
};
SurfaceMesh crankshaft_quarter(const CrankshaftParams& params = {});

}  // namespace hf::shapes
