// The distance field's automatic resolution (PipelineOptions::voxels_per_cell = 0): 4 voxels per
// cell unless the surface has more than 200,000 triangles or the field at 4 would hold more than
// 4 million active voxels (estimated from the surface area), then 2; an explicit value always wins.
// And what the coarse field may change: nothing in the primitive mesh of simple shapes.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "geometry/features.hpp"
#include "geometry/shapes.hpp"
#include "geometry/surface_domain.hpp"
#include "src/common/errors.hpp"
#include "src/pipeline/options.hpp"
#include "src/pipeline/pipeline.hpp"

namespace hf {
namespace {

// n copies of one small right triangle (legs 1e-3): a triangle count with a negligible area.
SurfaceMesh many_small_triangles(int n) {
  SurfaceMesh s;
  s.vertices = {Vec3(0, 0, 0), Vec3(1e-3, 0, 0), Vec3(0, 1e-3, 0)};
  s.triangles.assign(static_cast<size_t>(n), Triangle{0, 1, 2});
  return s;
}

TEST(VoxelRule, AutomaticByTriangleCount) {
  const PipelineOptions o;
  EXPECT_EQ(o.voxels_per_cell, 0.0);  // the default is the automatic rule
  EXPECT_EQ(distance_field_voxels_per_cell(o, many_small_triangles(12), 1.0), 4.0);
  EXPECT_EQ(distance_field_voxels_per_cell(o, many_small_triangles(200000), 1.0), 4.0);
  EXPECT_EQ(distance_field_voxels_per_cell(o, many_small_triangles(200001), 1.0), 2.0);
}

TEST(VoxelRule, AutomaticByEstimatedVoxels) {
  // Unit cube, area 6; default band 4 + gap 0.5 cells = 18 voxels at 4 per cell, 20 with the two
  // the field adds: 2 * 20 * 6 * (4 / h)^2 voxels = 3,932,160 at h = 1/32 and 4,181,760 at h = 1/33.
  const SurfaceMesh cube = shapes::box({0, 0, 0}, {1, 1, 1});
  PipelineOptions o;
  EXPECT_EQ(distance_field_voxels_per_cell(o, cube, 1.0 / 24), 4.0);
  EXPECT_EQ(distance_field_voxels_per_cell(o, cube, 1.0 / 32), 4.0);
  EXPECT_EQ(distance_field_voxels_per_cell(o, cube, 1.0 / 33), 2.0);
  EXPECT_EQ(distance_field_voxels_per_cell(o, cube, 1.0 / 80), 2.0);
  // A narrower band (2 + 0.5 cells: 12 voxels a side) keeps 4 at 1/33: 2,613,600 voxels.
  o.band_cells = 2.0;
  EXPECT_EQ(distance_field_voxels_per_cell(o, cube, 1.0 / 33), 4.0);
  // Scaling the cube and the cell together changes nothing.
  o.band_cells = 4.0;
  const SurfaceMesh big = shapes::box({0, 0, 0}, {100, 100, 100});
  EXPECT_EQ(distance_field_voxels_per_cell(o, big, 100.0 / 32), 4.0);
  EXPECT_EQ(distance_field_voxels_per_cell(o, big, 100.0 / 33), 2.0);
}

TEST(VoxelRule, ExplicitValueWins) {
  PipelineOptions o;
  set_pipeline_option(o, "voxels-per-cell", "8");
  const SurfaceMesh cube = shapes::box({0, 0, 0}, {1, 1, 1});
  EXPECT_EQ(distance_field_voxels_per_cell(o, cube, 1.0 / 80), 8.0);
  EXPECT_EQ(distance_field_voxels_per_cell(o, many_small_triangles(200001), 1.0), 8.0);
  o.voxels_per_cell = 1.0;
  EXPECT_EQ(distance_field_voxels_per_cell(o, cube, 1.0 / 24), 1.0);
}

TEST(VoxelRule, ResolveOptionsAcceptsAutomaticRejectsBelowOne) {
  PipelineOptions o;
  EXPECT_EQ(resolve_options(o).voxels_per_cell, 0.0);
  o.voxels_per_cell = 0.5;
  try {
    resolve_options(o);
    FAIL() << "0.5 voxels per cell accepted";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.option(), "voxels-per-cell");
  }
  o.voxels_per_cell = -1.0;
  EXPECT_THROW(resolve_options(o), OptionError);
}

// The primitive mesh at 2 and at 4 voxels per cell, as run_pipeline sets up the domain.
PrimitiveMesh primitive_at(const SurfaceMesh& s, const ExpectedTopology& expected, int cells_along,
                           double voxels_per_cell) {
  const PipelineOptions o;
  const FeatureGraph g = find_features(s, o.features);
  GridOptions grid = o.grid;
  grid.cells_along_longest = cells_along;
  const double h = resolve_cell_size(grid, bounding_box(s));
  grid.cell_size_world = h;
  const auto domain = make_surface_domain(s, g, {h / voxels_per_cell, (o.band_cells + o.grid.gap_cells) * h});
  return build_primitive_mesh(*domain, expected, grid);
}

void expect_same_primitive(const SurfaceMesh& s, const ExpectedTopology& expected, int cells_along) {
  const PrimitiveMesh fine = primitive_at(s, expected, cells_along, 4.0);
  const PrimitiveMesh coarse = primitive_at(s, expected, cells_along, 2.0);
  ASSERT_GT(fine.report.cells_kept, 0);
  EXPECT_EQ(coarse.report.cells_kept, fine.report.cells_kept);
  ASSERT_EQ(coarse.mesh.hexes.size(), fine.mesh.hexes.size());
  EXPECT_EQ(coarse.mesh.hexes, fine.mesh.hexes);
  ASSERT_EQ(coarse.mesh.positions.size(), fine.mesh.positions.size());
  for (size_t v = 0; v < fine.mesh.positions.size(); ++v)
    ASSERT_EQ(coarse.mesh.positions[v], fine.mesh.positions[v]) << "node " << v;
  // The coarser field leaves more cells to the exact test: that is its only cost.
  EXPECT_GE(coarse.report.cells_tested_exactly, fine.report.cells_tested_exactly);
}

TEST(VoxelRule, PrimitiveMeshOfSimpleShapesIsTheSameAtTwoAndFourVoxelsPerCell) {
  {
    SCOPED_TRACE("torus");
    ExpectedTopology genus1;
    genus1.genus = 1;
    expect_same_primitive(shapes::torus({0, 0, 0}, 3.0, 1.2, 48, 24), genus1, 16);
  }
  {
    SCOPED_TRACE("plate with a hole");
    std::vector<shapes::Point2> hole;
    for (int i = 0; i < 24; ++i)
      hole.push_back({4 + 1.5 * std::cos(2 * M_PI * i / 24), 3 + 1.5 * std::sin(2 * M_PI * i / 24)});
    ExpectedTopology genus1;
    genus1.genus = 1;
    expect_same_primitive(shapes::extrusion({{0, 0}, {8, 0}, {8, 6}, {0, 6}}, {hole}, 0.0, 2.0), genus1, 16);
  }
  {
    SCOPED_TRACE("sphere");
    expect_same_primitive(shapes::sphere({0.1, 0.2, 0.3}, 1.0, 3), ExpectedTopology{}, 12);
  }
}

}  // namespace
}  // namespace hf
