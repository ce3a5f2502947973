// Exact booleans for procedural shapes: CGAL corefinement on an exact kernel, so intersection
// curves (the sharp edges the mesher must follow) are computed exactly, then rounded to double.
// Kept apart from shapes.cpp because the exact kernel is slow to compile.
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#include <algorithm>
#include <string>
#include <vector>

#include "geometry/internal/shapes_cdt.hpp"
#include "geometry/shapes.hpp"
#include "src/common/errors.hpp"

namespace hf::shapes {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using EK = CGAL::Exact_predicates_exact_constructions_kernel;
using ExactMesh = CGAL::Surface_mesh<EK::Point_3>;

std::string describe(const SurfaceMesh& s, const char* role) {
  return std::string(role) + " operand (" + std::to_string(s.vertices.size()) + " vertices, " +
         std::to_string(s.triangles.size()) + " triangles" + (s.source.empty() ? "" : ", from " + s.source) + ")";
}

// The corefinement preconditions (closed, manifold, no self-intersection, bounds a volume) are
// only asserted in debug builds of CGAL; check them so bad input is an error, not a crash.
ExactMesh to_exact(const SurfaceMesh& s, const char* role) {
  ExactMesh m;
  std::vector<ExactMesh::Vertex_index> ids;
  ids.reserve(s.vertices.size());
  for (const Vec3& p : s.vertices) ids.push_back(m.add_vertex(EK::Point_3(p.x(), p.y(), p.z())));
  for (size_t i = 0; i < s.triangles.size(); ++i) {
    const Triangle& t = s.triangles[i];
    for (int v : t)
      if (v < 0 || v >= static_cast<int>(ids.size()))
        throw InputError(s.source, "triangle refers to a missing vertex", describe(s, role) + ", triangle " + std::to_string(i));
    if (m.add_face(ids[t[0]], ids[t[1]], ids[t[2]]) == ExactMesh::null_face())
      throw InputError(s.source, "boolean operand is not an oriented manifold",
                       describe(s, role) + ", triangle " + std::to_string(i));
  }
  if (!CGAL::is_closed(m)) throw InputError(s.source, "boolean operand is not closed", describe(s, role));
  if (PMP::does_self_intersect(m))
    throw InputError(s.source, "boolean operand intersects itself", describe(s, role));
  double signed_volume = 0.0;
  for (const Triangle& t : s.triangles)
    signed_volume += s.vertices[t[0]].dot(s.vertices[t[1]].cross(s.vertices[t[2]])) / 6.0;
  // does_bound_a_volume accepts a single inward shell (the complement of a solid).
  if (!(signed_volume > 0.0) || !PMP::does_bound_a_volume(m))
    throw InputError(s.source, "boolean operand does not bound a volume (inverted or nested shells)",
                     describe(s, role));
  return m;
}

// Corefinement numbers new vertices and faces in the order its box-intersection filter reports
// pairs, and that filter (ID_FROM_BOX_ADDRESS) breaks ties by the boxes' heap addresses, so the same
// input gave different numberings depending on earlier allocations. Renumber by geometry alone:
// vertices by exact (x, y, z), each triangle rotated to start at its lowest id, triangles sorted.
void canonical_order(std::vector<EK::Point_3>& pts, std::vector<Triangle>& tris) {
  std::vector<int> order(pts.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return CGAL::compare_xyz(pts[a], pts[b]) == CGAL::SMALLER; });
  std::vector<int> rank(pts.size());
  std::vector<EK::Point_3> sorted;
  sorted.reserve(pts.size());
  for (size_t r = 0; r < order.size(); ++r) {
    rank[order[r]] = static_cast<int>(r);
    sorted.push_back(pts[order[r]]);
  }
  pts = std::move(sorted);
  for (Triangle& t : tris) {
    for (int& v : t) v = rank[v];
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());  // keeps the orientation
  }
  std::sort(tris.begin(), tris.end());
}

// Flat regions are re-triangulated on the exact points (corefinement leaves slivers, and points
// on tilted planes stop being coplanar once rounded), then every point is rounded once.
SurfaceMesh to_double(ExactMesh& m) {
  if (!CGAL::is_triangle_mesh(m)) PMP::triangulate_faces(m);
  std::vector<EK::Point_3> pts;
  std::vector<Triangle> tris;
  auto index = m.add_property_map<ExactMesh::Vertex_index, int>("v:hf_index", -1).first;
  for (auto v : m.vertices()) {
    index[v] = static_cast<int>(pts.size());
    pts.push_back(m.point(v));
  }
  for (auto f : m.faces()) {
    Triangle t{};
    int k = 0;
    for (auto v : CGAL::vertices_around_face(m.halfedge(f), m)) t[k++] = index[v];
    tris.push_back(t);
  }
  canonical_order(pts, tris);
  if (!internal::retriangulate_flat_regions<EK>(pts, tris))
    throw InvariantError("boolean result is not an oriented manifold");
  internal::drop_unused_vertices(pts, tris);
  SurfaceMesh out;
  for (const auto& p : pts) {
    // Convert the exact value, not the lazy kernel's interval midpoint, so a point that is a
    // double in exact arithmetic (every vertex on a symmetry plane) stays exactly that double.
    const auto& e = CGAL::exact(p);
    out.vertices.emplace_back(CGAL::to_double(e.x()), CGAL::to_double(e.y()), CGAL::to_double(e.z()));
  }
  out.triangles = std::move(tris);
  return out;
}

const char* op_name(BooleanOp op) {
  switch (op) {
    case BooleanOp::unite: return "union";
    case BooleanOp::subtract: return "difference";
    case BooleanOp::intersect: return "intersection";
  }
  return "?";
}

// result = a op b; a and b are corefined in place (CGAL's contract).
ExactMesh apply(ExactMesh& a, ExactMesh& b, BooleanOp op, const std::string& where) {
  ExactMesh result;
  bool ok = false;
  switch (op) {
    case BooleanOp::unite: ok = PMP::corefine_and_compute_union(a, b, result); break;
    case BooleanOp::subtract: ok = PMP::corefine_and_compute_difference(a, b, result); break;
    case BooleanOp::intersect: ok = PMP::corefine_and_compute_intersection(a, b, result); break;
  }
  if (!ok)
    throw InputError("", std::string("CGAL corefinement could not compute the ") + op_name(op) +
                             " (the result would be non-manifold)",
                     where, "move the operands so they do not touch along a single edge or vertex");
  if (result.number_of_faces() == 0)
    throw InputError("", std::string("boolean ") + op_name(op) + " is empty", where);
  return result;
}

SurfaceMesh run(const SurfaceMesh& a, const SurfaceMesh& b, BooleanOp op) {
  ExactMesh ma = to_exact(a, "first");
  ExactMesh mb = to_exact(b, "second");
  ExactMesh result = apply(ma, mb, op, describe(a, "first") + " and " + describe(b, "second"));
  return to_double(result);
}

}  // namespace

SurfaceMesh boolean_union(const SurfaceMesh& a, const SurfaceMesh& b) { return run(a, b, BooleanOp::unite); }
SurfaceMesh boolean_difference(const SurfaceMesh& a, const SurfaceMesh& b) { return run(a, b, BooleanOp::subtract); }
SurfaceMesh boolean_intersection(const SurfaceMesh& a, const SurfaceMesh& b) {
  return run(a, b, BooleanOp::intersect);
}

SurfaceMesh boolean_sequence(const SurfaceMesh& first, const std::vector<BooleanStep>& steps) {
  ExactMesh current = to_exact(first, "first");
  for (size_t i = 0; i < steps.size(); ++i) {
    const std::string role = "step " + std::to_string(i + 1);
    ExactMesh operand = to_exact(steps[i].operand, role.c_str());
    current = apply(current, operand, steps[i].op, role + " (" + op_name(steps[i].op) + ") of " +
                                                       std::to_string(steps.size()) + ", " +
                                                       describe(steps[i].operand, "its"));
  }
  return to_double(current);
}

}  // namespace hf::shapes
