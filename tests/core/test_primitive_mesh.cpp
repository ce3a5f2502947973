#include <gtest/gtest.h>

#include <cmath>

#include "geometry/features.hpp"
#include "geometry/shapes.hpp"
#include "geometry/surface_domain.hpp"
#include "src/characteristic_paths.hpp"
#include "src/common/errors.hpp"
#include "src/mesh_topology.hpp"
#include "src/primitive_mesh.hpp"
#include "support/analytic_domain.hpp"
#include "support/grid_mesh.hpp"

using namespace hf;

namespace {

double hex_volume_sign(const HexMesh& m, const Hex& h) {
  const Vec3& p0 = m.positions[h[0]];
  return (m.positions[h[1]] - p0).cross(m.positions[h[3]] - p0).dot(m.positions[h[4]] - p0);
}

// Every hex: positive volume, axis-aligned cube of edge h; constraints interior; layer primitive;
// boundary a closed 2-manifold.
void expect_valid_primitive(const PrimitiveMesh& p) {
  const HexMesh& m = p.mesh;
  const double h = p.grid.cell_size_world;
  ASSERT_EQ(m.constraints.size(), m.positions.size());
  ASSERT_EQ(m.layer.size(), m.hexes.size());
  for (const auto& c : m.constraints) EXPECT_EQ(c.role, NodeRole::Interior);
  for (auto l : m.layer) EXPECT_EQ(l, HexLayer::Primitive);
  for (const Hex& hx : m.hexes) {
    EXPECT_NEAR(hex_volume_sign(m, hx), h * h * h, 1e-9 * h * h * h);
    EXPECT_NEAR((m.positions[hx[6]] - m.positions[hx[0]]).norm(), std::sqrt(3.0) * h, 1e-9 * h);
  }
  const TopologyReport t = check_topology(m);
  EXPECT_TRUE(t.closed_manifold()) << t.describe();
  EXPECT_EQ(t.euler_characteristic, p.report.boundary_euler_characteristic);
  EXPECT_EQ(p.report.cells_by_distance_field + p.report.cells_tested_exactly, p.report.cells_total);
  EXPECT_EQ(p.report.cells_kept, m.hex_count());
}

// Every hex not added by the repair lies inside the domain with the gap kept.
void expect_cells_inside(const PrimitiveMesh& p, const Domain& d, double gap_world) {
  for (const Hex& hx : p.mesh.hexes) {
    const Vec3 lo = p.mesh.positions[hx[0]] - Vec3::Constant(gap_world);
    const Vec3 hi = p.mesh.positions[hx[6]] + Vec3::Constant(gap_world);
    EXPECT_FALSE(d.box_intersects_surface(lo, hi));
    EXPECT_TRUE(d.inside(0.5 * (lo + hi)));
  }
}

Eigen::Matrix3d rotation_30_30() {
  return (Eigen::AngleAxisd(M_PI / 6, Vec3::UnitX()) * Eigen::AngleAxisd(M_PI / 6, Vec3::UnitY())).toRotationMatrix();
}

}  // namespace

TEST(PrimitiveMesh, CellSizePrecedence) {
  Box3 b;
  b.extend(Vec3(0, 0, 0));
  b.extend(Vec3(4, 2, 1));
  GridOptions o;
  EXPECT_DOUBLE_EQ(resolve_cell_size(o, b), 4.0 / 24.0);
  o.target_hex_count = 1000;
  EXPECT_NEAR(resolve_cell_size(o, b), 0.2, 1e-12);  // 8 / 1000 = 0.2^3
  o.cells_along_longest = 10;
  EXPECT_DOUBLE_EQ(resolve_cell_size(o, b), 0.4);
  o.cell_size_world = 0.3;
  EXPECT_DOUBLE_EQ(resolve_cell_size(o, b), 0.3);
}

TEST(PrimitiveMesh, InvalidOptionsNameTheOption) {
  Box3 b;
  b.extend(Vec3(0, 0, 0));
  b.extend(Vec3(1, 1, 1));
  auto option_of = [&](GridOptions o) {
    try {
      resolve_cell_size(o, b);
    } catch (const OptionError& e) {
      return e.option();
    }
    return std::string("none");
  };
  GridOptions o;
  o.cell_size_world = -1;
  EXPECT_EQ(option_of(o), "cell_size_world");
  o = {};
  o.cells_along_longest = -2;
  EXPECT_EQ(option_of(o), "cells_along_longest");
  o = {};
  o.target_hex_count = -5;
  EXPECT_EQ(option_of(o), "target_hex_count");
  o = {};
  o.gap_cells = 5;
  EXPECT_EQ(option_of(o), "gap_cells");
  o = {};
  o.min_component_cells = 0;
  EXPECT_EQ(option_of(o), "min_component_cells");
  o = {};
  o.cell_size_world = 1e-4;  // 10^12 cells
  EXPECT_EQ([&] {
    try {
      resolve_grid(o, b);
    } catch (const OptionError& e) {
      return e.option();
    }
    return std::string("none");
  }(), "cell-size");  // reaches the user: named as the CLI option
  EXPECT_THROW(resolve_cell_size(GridOptions{}, Box3{}), InputError);
}

TEST(PrimitiveMesh, GridIsCentredWithAMarginCell) {
  Box3 b;
  b.extend(Vec3(0, 0, 0));
  b.extend(Vec3(1, 0.5, 0.25));
  const GridSpec g = resolve_grid(GridOptions{}, b);
  const double h = 1.0 / 24;
  EXPECT_EQ(g.dims, (std::array<int, 3>{{26, 14, 8}}));
  EXPECT_NEAR(g.origin.x(), -h, 1e-12);
  EXPECT_NEAR(g.origin.y(), -h, 1e-12);
  EXPECT_NEAR(g.origin.z(), -h, 1e-12);
  GridOptions o;
  o.has_origin = true;
  o.origin = Vec3(0.01, 0.01, 0.01);
  const GridSpec go = resolve_grid(o, b);
  EXPECT_NEAR(go.origin.x(), 0.01 - 2 * h, 1e-12);  // one cell below the box, then the margin
  EXPECT_EQ(go.dims[0], 27);
}

TEST(PrimitiveMesh, BlockManifoldTableMatchesBoundaryCheck) {
  for (int mask = 0; mask < 256; ++mask) {
    const HexMesh m = test::block_mesh(2, 2, 2, 1.0, [&](int i, int j, int k) { return (mask >> (i + 2 * j + 4 * k)) & 1; });
    const bool manifold = m.hexes.empty() || check_topology(m).closed_manifold();
    EXPECT_EQ(block_is_manifold(mask), manifold) << "mask " << mask;
  }
}

TEST(PrimitiveMesh, AlignedUnitCubeKeepsAllCellsOffTheSkin) {
  test::PolyhedronDomain d(test::box_shape(Vec3(0, 0, 0), Vec3(1, 1, 1)));
  const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, GridOptions{});
  expect_valid_primitive(p);
  // h = 1/24, faces on grid planes: the skin layer touches the surface, the next keeps h > h/2.
  EXPECT_EQ(p.mesh.hex_count(), 22 * 22 * 22);
  EXPECT_EQ(p.mesh.node_count(), 23 * 23 * 23);
  EXPECT_EQ(p.report.cells_total, 26L * 26 * 26);
  EXPECT_EQ(p.report.repair_cells_added + p.report.repair_cells_removed, 0);
  EXPECT_EQ(p.report.found.components, 1);
  EXPECT_EQ(p.report.found.cavities, 0);
  EXPECT_EQ(p.report.found.genus, 0);
  EXPECT_EQ(p.report.boundary_euler_characteristic, 2);
  expect_cells_inside(p, d, 0.5 / 24);
  Box3 mb;
  for (const auto& x : p.mesh.positions) mb.extend(x);
  EXPECT_NEAR(mb.lo.x(), 1.0 / 24, 1e-12);
  EXPECT_NEAR(mb.hi.z(), 23.0 / 24, 1e-12);
}

TEST(PrimitiveMesh, GapZeroAndOffsetGridKeepHalfCellSkin) {
  test::PolyhedronDomain d(test::box_shape(Vec3(0, 0, 0), Vec3(2, 1, 1)));
  GridOptions o;
  o.cell_size_world = 0.25;
  o.gap_cells = 0.0;
  o.has_origin = true;
  o.origin = Vec3(0.125, 0.125, 0.125);  // faces cut cells in half
  const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, o);
  expect_valid_primitive(p);
  EXPECT_EQ(p.mesh.hex_count(), 7 * 3 * 3);
}

TEST(PrimitiveMesh, ResultDoesNotDependOnThreadCount) {
  test::PolyhedronDomain d(test::transformed_shape(test::box_shape(Vec3(0, 0, 0), Vec3(1, 0.8, 0.6)),
                                                   rotation_30_30(), Vec3(0.1, 0.2, 0.3)));
  GridOptions o;
  o.cells_along_longest = 14;
  o.thread_count = 1;
  const PrimitiveMesh a = build_primitive_mesh(d, {1, 0, 0}, o);
  o.thread_count = 3;
  const PrimitiveMesh b = build_primitive_mesh(d, {1, 0, 0}, o);
  EXPECT_EQ(a.mesh.hexes, b.mesh.hexes);
  EXPECT_EQ(a.mesh.positions, b.mesh.positions);
  EXPECT_EQ(a.report.cells_tested_exactly, b.report.cells_tested_exactly);
}

TEST(PrimitiveMesh, RotatedBoxIsClosedAndInside) {
  test::PolyhedronDomain d(test::transformed_shape(test::box_shape(Vec3(0, 0, 0), Vec3(1, 1, 1)), rotation_30_30(),
                                                   Vec3::Zero()));
  GridOptions o;
  o.cells_along_longest = 16;
  const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, o);
  expect_valid_primitive(p);
  EXPECT_EQ(p.report.boundary_euler_characteristic, 2);
  EXPECT_GT(p.mesh.hex_count(), 100);
  if (p.report.repair_cells_added == 0) expect_cells_inside(p, d, o.gap_cells * p.grid.cell_size_world);
}

TEST(PrimitiveMesh, CylinderLBlockAndPlateWithHole) {
  {
    test::PolyhedronDomain d(test::cylinder_shape(0, 0, 1.0, 0.0, 1.5, 32));
    GridOptions o;
    o.cells_along_longest = 12;
    const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, o);
    expect_valid_primitive(p);
  }
  {
    test::PolyhedronDomain d(test::prism_shape({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, {}, 0, 1));
    GridOptions o;
    o.cell_size_world = 0.125;
    const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, o);
    expect_valid_primitive(p);
    // Faces on grid planes (centred grid, whole number of cells): two 14 x 6 strips, 6 high.
    EXPECT_EQ(p.mesh.hex_count(), (14 * 6 + 6 * 14 - 6 * 6) * 6);
  }
  {
    test::PolyhedronDomain d(
        test::prism_shape({{0, 0}, {2, 0}, {2, 2}, {0, 2}}, {test::regular_polygon(1, 1, 0.4, 24)}, 0, 0.75));
    GridOptions o;
    o.cell_size_world = 0.125;
    const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 1}, o);
    expect_valid_primitive(p);
    EXPECT_EQ(p.report.found.genus, 1);
    EXPECT_EQ(p.report.boundary_euler_characteristic, 0);
  }
}

TEST(PrimitiveMesh, CavityIsCounted) {
  const auto outer = test::box_shape(Vec3(0, 0, 0), Vec3(2, 2, 2));
  const auto inner = test::inverted_shape(test::box_shape(Vec3(0.75, 0.75, 0.75), Vec3(1.25, 1.25, 1.25)));
  test::PolyhedronDomain d(test::merged_shape(outer, inner));
  GridOptions o;
  o.cell_size_world = 0.125;
  const PrimitiveMesh p = build_primitive_mesh(d, {1, 1, 0}, o);
  expect_valid_primitive(p);
  EXPECT_EQ(p.report.found.cavities, 1);
  EXPECT_EQ(p.report.boundary_euler_characteristic, 4);
  EXPECT_EQ(check_topology(p.mesh).boundary_components, 2);
}

TEST(PrimitiveMesh, EdgeContactIsRepairedByAddingAnInsideCell) {
  // Kept by classification (h = 1, gap 1/2): cells (1,1,k) and (2,2,k), k = 1, 2, touching along
  // the edge x = y = 2. Cell (1,2,k) lies inside but within the gap; (2,1,k) is outside.
  test::PolyhedronDomain d(test::prism_shape({{0.4, 0.4},
                                              {2.6, 0.4},
                                              {2.6, 1.4},
                                              {3.6, 1.4},
                                              {3.6, 3.6},
                                              {1.4, 3.6},
                                              {1.4, 3.1},
                                              {0.9, 3.1},
                                              {0.9, 2.6},
                                              {0.4, 2.6}},
                                             {}, 0.4, 3.6));
  GridOptions o;
  o.cell_size_world = 1.0;
  o.has_origin = true;
  o.min_component_cells = 1;
  const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, o);
  EXPECT_EQ(p.report.cells_kept_by_classification, 4);
  EXPECT_GT(p.report.non_manifold_vertices_found, 0);
  EXPECT_EQ(p.report.repair_cells_added, 2);
  EXPECT_EQ(p.report.repair_cells_removed, 0);
  EXPECT_EQ(p.mesh.hex_count(), 6);
  expect_valid_primitive(p);
  // The added cells are (1,2,1) and (1,2,2): x in [1, 2], y in [2, 3].
  int added = 0;
  for (const Hex& hx : p.mesh.hexes) {
    const Vec3 lo = p.mesh.positions[hx[0]];
    if (std::abs(lo.x() - 1) < 1e-12 && std::abs(lo.y() - 2) < 1e-12) ++added;
  }
  EXPECT_EQ(added, 2);
}

TEST(PrimitiveMesh, VertexContactIsRepairedByRemoval) {
  // Two cubes overlapping around (3, 3, 3): with h = 1 and no gap the kept cells are [1,3]^3 and
  // [3,5]^3, which touch at the vertex (3, 3, 3) only; no cell of that block is inside to bridge
  // them, so the repair removes one of the two cells at the contact.
  test::BoxUnionDomain d({test::make_box(Vec3(0.5, 0.5, 0.5), Vec3(3.2, 3.2, 3.2)),
                          test::make_box(Vec3(2.8, 2.8, 2.8), Vec3(5.5, 5.5, 5.5))});
  GridOptions o;
  o.cell_size_world = 1.0;
  o.has_origin = true;
  o.gap_cells = 0.0;
  o.min_component_cells = 1;
  const PrimitiveMesh p = build_primitive_mesh(d, {-1, -1, -1}, o);
  EXPECT_EQ(p.report.cells_kept_by_classification, 16);
  EXPECT_EQ(p.report.non_manifold_vertices_found, 1);
  EXPECT_EQ(p.report.repair_cells_added, 0);
  EXPECT_EQ(p.report.repair_cells_removed, 1);
  EXPECT_EQ(p.mesh.hex_count(), 15);
  EXPECT_EQ(p.report.found.components, 2);
  expect_valid_primitive(p);
  // With the domain's topology (one part) asked for, the split is a TopologyError naming a piece.
  try {
    build_primitive_mesh(d, {1, 0, 0}, o);
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    EXPECT_NE(e.where().find("piece of 7 cell(s)"), std::string::npos) << e.what();
  }
}

TEST(PrimitiveMesh, SpecksAreDroppedAndReported) {
  const auto big = test::box_shape(Vec3(0, 0, 0), Vec3(2, 2, 2));
  const auto small = test::box_shape(Vec3(2.5, 0, 0), Vec3(2.95, 0.3, 0.3));
  test::PolyhedronDomain d(test::merged_shape(big, small));
  GridOptions o;
  o.cell_size_world = 0.125;
  o.gap_cells = 0.0;
  const PrimitiveMesh p = build_primitive_mesh(d, {-1, 0, 0}, o);
  EXPECT_EQ(p.report.specks_dropped, 1);
  EXPECT_GT(p.report.speck_cells_dropped, 0);
  EXPECT_LT(p.report.speck_cells_dropped, 8);
  EXPECT_EQ(p.report.found.components, 1);
  expect_valid_primitive(p);
  // Asking for both components: the lost one is a TopologyError naming the speck.
  try {
    build_primitive_mesh(d, {2, 0, 0}, o);
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("components 1 (domain: 2)"), std::string::npos) << e.what();
    EXPECT_NE(e.where().find("speck"), std::string::npos) << e.what();
  }
}

TEST(PrimitiveMesh, PlateThinnerThanACellIsATopologyError) {
  test::PolyhedronDomain d(test::box_shape(Vec3(0, 0, 0), Vec3(1, 1, 0.03)));
  GridOptions o;  // h = 1/24 ~ 0.042 > 0.03
  try {
    build_primitive_mesh(d, {1, 0, 0}, o);
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("components 0 (domain: 1)"), std::string::npos) << what;
    EXPECT_NE(e.hint().find("--cell-size "), std::string::npos) << what;  // the CLI option, not the field
    const double suggested = std::stod(e.hint().substr(e.hint().find("--cell-size ") + 12));
    EXPECT_LT(suggested, 1.0 / 24);
    EXPECT_GT(suggested, 0.0);
    // The suggestion works.
    o.cell_size_world = suggested;
    const PrimitiveMesh p = build_primitive_mesh(d, {1, 0, 0}, o);
    expect_valid_primitive(p);
  }
}

TEST(PrimitiveMesh, ThinWallOpeningACavityIsReportedWhere) {
  // A cavity 0.04 below the top face: with h = 0.125 the wall vanishes and the cavity opens.
  const auto outer = test::box_shape(Vec3(0, 0, 0), Vec3(2, 2, 2));
  const auto inner = test::inverted_shape(test::box_shape(Vec3(0.5, 0.5, 0.5), Vec3(1.5, 1.5, 1.96)));
  test::PolyhedronDomain d(test::merged_shape(outer, inner));
  GridOptions o;
  o.cell_size_world = 0.125;
  try {
    build_primitive_mesh(d, {1, 1, 0}, o);
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("cavities 0 (domain: 1)"), std::string::npos) << e.what();
    EXPECT_NE(e.where().find("thin part (0.625, 0.625, 1.875) .. (1.375, 1.375, 2.125)"), std::string::npos)
        << e.what();
  }
}

// Through the real stage-1 chain (hf::shapes + find_features + make_surface_domain).
TEST(PrimitiveMeshReal, TorusGenusAndSphere) {
  GridOptions o;
  DomainOptions d;
  {
    const SurfaceMesh torus = shapes::torus(Vec3(0, 0, 0), 2.0, 0.8, 48, 24);
    const FeatureGraph g = find_features(torus);
    const double h = resolve_cell_size(o, bounding_box(torus));
    d.voxel_size_world = h / 2;
    d.band_width_world = 3 * h;
    const auto domain = make_surface_domain(torus, g, d);
    const PrimitiveMesh p = build_primitive_mesh(*domain, {1, 0, 1}, o);
    expect_valid_primitive(p);
    EXPECT_EQ(p.report.found.genus, 1);
    EXPECT_EQ(p.report.boundary_euler_characteristic, 0);
    try {
      build_primitive_mesh(*domain, {1, 0, 0}, o);
      FAIL() << "expected TopologyError";
    } catch (const TopologyError& e) {
      EXPECT_NE(std::string(e.what()).find("genus 1 (domain: 0)"), std::string::npos) << e.what();
    }
  }
  {
    const SurfaceMesh sphere = shapes::sphere(Vec3(0, 0, 0), 1.0, 3);
    const FeatureGraph g = find_features(sphere);
    const double h = resolve_cell_size(o, bounding_box(sphere));
    d.voxel_size_world = h / 2;
    d.band_width_world = 3 * h;
    const auto domain = make_surface_domain(sphere, g, d);
    PrimitiveMesh p = build_primitive_mesh(*domain, {1, 0, 0}, o);
    expect_valid_primitive(p);
    // No curves: one region, every boundary node on patch 0.
    const CharacteristicNodes c = select_characteristic_nodes(p.mesh, *domain, sphere, g);
    EXPECT_TRUE(c.paths.empty());
    EXPECT_TRUE(c.report.ok());
    EXPECT_EQ(c.report.regions, 1);
    int surface = 0;
    for (const auto& k : p.mesh.constraints)
      if (k.role == NodeRole::Surface) {
        ++surface;
        EXPECT_EQ(k.id, 0);
      }
    EXPECT_EQ(surface, c.report.boundary_nodes);
  }
}
