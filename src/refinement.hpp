#pragma once
// Adaptive resolution, step 2: the box grid refined locally into a conforming all-hex mesh.
//
// Scheme: 3-refinement (each refined cell becomes 3 x 3 x 3 cells) driven by marked grid nodes, with
// the transition templates of Schneiders and of Ito, Shih and Soni (2009). Every cell of a level whose
// nodes are marked takes one of five forms, by which of its 8 corners are marked:
//
//   none         the cell itself (a cube)
//   one corner   corner template,  4 hexes  (the corner's cube of a third, and three frusta)
//   one edge     edge template,   11 hexes  (the corner template's cross-section swept along the edge)
//   one face     face template,   22 hexes  (the edge template's face pattern swept across the face)
//   all eight    27 cubes of the next level (themselves marked, or not, at that level)
//
// Any other marking is closed over by marking more nodes (the smallest edge, face or cell holding the
// marks) until every cell has one of these. A cell face then shows one of four patterns (plain, a
// corner, an edge, 3 x 3) decided by its own four marks alone, so the two cells on either side of a
// face always cut it the same way: no hanging node. Why 3-refinement and not Sculpt's 2-refinement:
// the templates are plain sub-divisions of one cell (no dilation of the marked region over several
// layers), every template node sits on a sixth of its cell, so nodes are exact integer lattice
// points, and the cells stay boxes or frusta with planar faces (minimum scaled Jacobian before any
// smoothing: 0.58 corner, 0.41 edge, 0.32 face; tests/core/test_refinement.cpp). The price is a
// factor 3 per level instead of 2 in size.
//
// Grading: a node marked at level L+1 needs every level-L cell around it refined, so a transition
// cell never borders a cell two levels finer, and marks are settled from the finest level down.
//
//   RefinedGrid g = refine_grid(grid, options, [&](int level, const Vec3& lo, const Vec3& hi) {
//     return sizing.min_size_in_box(lo, hi) < cell_size_at(level);   // refine this cube?
//   });
//
// Determinism: the mesh depends only on the grid, the options and the answers of wants_refinement.
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "src/hex_mesh.hpp"
#include "src/primitive_mesh.hpp"

namespace hf {

struct RefinementOptions {
  // Refinement levels below the box grid's cells, in [0, 6]: a level-L cell is h / 3^L wide.
  int max_levels = 3;
  // Refined cubes (all levels) beyond which refine_grid stops refining further and says so in the
  // report (the coarser levels are still complete and conforming), >= 1.
  long max_cells = 2000000;
};

// Which form a hex of the refined grid has (RefinedGrid::kind).
enum class RefinedCellKind : std::uint8_t { Cube = 0, Corner = 1, Edge = 2, Face = 3 };

struct RefinementReport {
  std::vector<long> cubes_per_level;        // plain cubes (not refined further) at each level
  std::vector<long> transitions_per_level;  // hexes of corner / edge / face templates at each level
  std::vector<long> refined_per_level;      // cells split into 27 at each level
  long marked_nodes = 0;                    // after closure, all levels
  long closure_marks_added = 0;             // marks the closure added to what the sizing asked
  bool stopped_at_max_cells = false;        // max_cells reached: some cells are coarser than asked
  double min_scaled_jacobian = 1.0;         // over every hex of the refined grid
  double seconds = 0.0;
};

struct RefinedGrid {
  // Every cell of the box, conforming: each interior face is shared by exactly two hexes, each face
  // on the box by one. Corners in src/hex_mesh.hpp's order, positive volume. All constraints
  // Interior, all layers Primitive.
  HexMesh mesh;
  std::vector<std::int8_t> level;           // per hex: its level (a transition hex: its cell's level)
  std::vector<RefinedCellKind> kind;        // per hex
  std::vector<double> cell_size_world;      // per hex: the edge of its level's cubes, h / 3^level
  GridSpec grid;                            // the level-0 box grid
  int levels_used = 0;                      // deepest level that holds a hex, + 1
  RefinementReport report;
};

// Should the cube of `level` spanning [lo, hi] (world units) be split into 27? Called for every cube of
// every level up to max_levels - 1 whose parent was asked to split; level 0 covers the whole grid.
using RefinementPredicate = std::function<bool(int level, const Vec3& lo, const Vec3& hi)>;

// Throws hf::OptionError for invalid options or a grid whose finest lattice would not fit in 21 bits
// an axis.
RefinedGrid refine_grid(const GridSpec& grid, const RefinementOptions& options, const RefinementPredicate& wants);

// The hexes of one template in a cell spanning [0, 6]^3, corners as integer sixths, for the marked
// corner set `mask` (bit i = corner i of src/hex_mesh.hpp). Empty when the mask needs closing;
// one hex (the cell) for mask 0; the 27 cubes for mask 255. Exposed for the template tests.
std::vector<std::array<std::array<int, 3>, 8>> refinement_template(int mask);

// The smallest allowed marking that holds `mask`: itself when allowed (0, one corner, an edge's two, a
// face's four, all eight), else the smallest edge, face or whole cell containing it.
int close_marking(int mask);

}  // namespace hf
