#pragma once
// Stage 2 on an adaptive grid: the primitive mesh cut from a refined (conforming, graded) box grid
// by the same rules as on the uniform grid (src/primitive_mesh.hpp): a cell is kept iff it lies
// entirely inside the domain and gap_cells of its own size away from the surface; the kept cells are
// repaired until their boundary is a closed 2-manifold (a cell is added only if entirely inside, or
// removed), specks are dropped, and the topology (components, cavities, genus) is compared with the
// input's.
//
//   RefinedGrid g = refine_grid(grid, refinement, wants);
//   std::vector<RefinePlace> places;
//   PrimitiveMesh p = build_adaptive_primitive_mesh(domain, expected, g, grid_options, progress, &places);
//
// On a topology mismatch it throws hf::TopologyError like the uniform builder, and first fills
// *places with where a finer cell would help (the cells holding material but no kept cell near
// them), so that the pipeline can refine there and retry.
#include <array>
#include <vector>

#include "geometry/domain.hpp"
#include "src/common/progress.hpp"
#include "src/primitive_mesh.hpp"
#include "src/refinement.hpp"

namespace hf {

// A point (world units) and the cell size (world units) it should get.
struct RefinePlace {
  Vec3 point = Vec3::Zero();
  double cell_size_world = 0.0;
};

// `grid.mesh` must be conforming (refine_grid's result). options: gap_cells, min_component_cells and
// thread_count are read; the resolution fields are not (the grid is given). The result's
// cell_size_world holds each kept hex's size; report.cells_total counts the refined grid's hexes.
PrimitiveMesh build_adaptive_primitive_mesh(const Domain& domain, const ExpectedTopology& expected,
                                            const RefinedGrid& grid, const GridOptions& options,
                                            const ProgressFn& progress = {}, std::vector<RefinePlace>* places = nullptr);

}  // namespace hf
