#pragma once
// Stage 2 of the method: the primitive mesh. A box grid covers the domain's bounding box; a cell is
// kept iff it lies entirely inside the domain and at least gap_cells * h away from its surface
// (the room the envelope layers will fill). The kept cells are then repaired into a solid whose
// boundary is a closed 2-manifold quad surface, specks are dropped, and the result's topology is
// compared with the input's (a grid coarser than a wall loses the wall: we say so, never silently).
//
//   const double h = resolve_cell_size(options, domain.bounds());   // e.g. to size the distance field
//   PrimitiveMesh p = build_primitive_mesh(domain, expected, options, progress);
//
// Determinism: the result depends only on the domain and the options, never on the thread count.
#include <array>
#include <vector>

#include "geometry/domain.hpp"
#include "src/common/progress.hpp"
#include "src/hex_mesh.hpp"

namespace hf {

// Topology of the input solid, from the surface checker. A negative field is not compared.
struct ExpectedTopology {
  int components = 1;  // connected solid parts
  int cavities = 0;    // closed voids inside the solid (inner shells)
  int genus = 0;       // sum of the genera of all boundary shells (a plate with one hole: 1)
};

struct GridOptions {
  // Edge length of a cell, world units; 0 = derive it from the fields below. Wins when > 0.
  double cell_size_world = 0.0;
  // Cells along the longest side of the bounding box; 0 = not set. Second in precedence.
  int cells_along_longest = 0;
  // Approximate number of grid cells over the bounding box (not kept cells); 0 = not set. Third.
  // With none of the three set: 24 cells along the longest side.
  long target_hex_count = 0;
  // Place a grid corner at `origin` instead of centring the grid on the bounding box.
  bool has_origin = false;
  // A grid corner, world units; read only when has_origin.
  Vec3 origin = Vec3::Zero();
  // Distance kept between the kept cells and the surface, in cells, in [0, 4]: a cell is kept iff
  // the cell enlarged by gap_cells * h on every side does not touch the surface and its centre is
  // inside. Leaves room for the envelope layers.
  double gap_cells = 0.5;
  // Face-connected groups of kept cells smaller than this are dropped (specks), >= 1.
  int min_component_cells = 8;
  // Worker threads for the classification, >= 0; 0 = std::thread::hardware_concurrency().
  int thread_count = 0;
};

// The box grid: cell (i, j, k) spans origin + h * [i, i+1] x [j, j+1] x [k, k+1].
struct GridSpec {
  Vec3 origin = Vec3::Zero();           // world units
  double cell_size_world = 0.0;         // h
  std::array<int, 3> dims{{0, 0, 0}};   // cells along x, y, z
  long cell_count() const { return static_cast<long>(dims[0]) * dims[1] * dims[2]; }
};

struct PrimitiveMeshReport {
  long cells_total = 0;               // grid cells
  long cells_kept = 0;                // hexes in the primitive mesh
  long cells_by_distance_field = 0;   // decided from the distance at the centre alone
  long cells_tested_exactly = 0;      // needed the exact box/surface and inside tests
  long cells_kept_by_classification = 0;  // before repair and speck removal
  int non_manifold_vertices_found = 0;    // grid vertices with an edge or vertex contact, before repair
  long repair_cells_added = 0;        // cells added to mend an edge/vertex contact (entirely inside)
  long repair_cells_removed = 0;      // cells removed to mend one
  int repair_rounds = 0;
  int specks_dropped = 0;             // components below min_component_cells
  long speck_cells_dropped = 0;
  ExpectedTopology expected;          // as given
  ExpectedTopology found;             // of the primitive mesh
  int boundary_euler_characteristic = 0;  // V - E + F of the primitive boundary
  double classify_seconds = 0.0;
  double repair_seconds = 0.0;        // manifold repair and speck removal
  double topology_seconds = 0.0;
  double mesh_seconds = 0.0;          // building the HexMesh
};

struct PrimitiveMesh {
  // Hexes in the corner order of src/hex_mesh.hpp, positive volume; nodes numbered in grid order
  // (x fastest); all constraints Interior, all layers Primitive.
  HexMesh mesh;
  GridSpec grid;
  PrimitiveMeshReport report;
  // Per hex: the edge of its cell's cubes (world units). Empty on a uniform grid, where every hex
  // is grid.cell_size_world wide; set from an adaptive (refined) grid.
  std::vector<double> cell_size_world;
};

// The cell size the options ask for, world units. Throws hf::OptionError for invalid options and
// hf::InputError for empty or degenerate bounds.
double resolve_cell_size(const GridOptions& options, const Box3& bounds);

// The grid build_primitive_mesh uses for these options and bounds (one cell of margin each side).
GridSpec resolve_grid(const GridOptions& options, const Box3& bounds);

// Throws hf::OptionError for invalid options, hf::TopologyError when the primitive mesh's components,
// cavities or genus differ from `expected` (saying where, and suggesting a cell size), and
// hf::InvariantError if the repaired cells are not a closed 2-manifold (a bug).
// `domain` must answer const queries from several threads at once.
PrimitiveMesh build_primitive_mesh(const Domain& domain, const ExpectedTopology& expected,
                                   const GridOptions& options, const ProgressFn& progress = {});

// A suggested cell size for a message: three significant digits, rounded down (never up past what
// works).
double round_down_3(double value);

// The repair's local criterion: is the boundary of the filled cells of a 2x2x2 block a 2-manifold at
// the block's centre vertex (no edge or vertex contact, nor their complements)? Bit
// dx | dy << 1 | dz << 2 of `mask` is the cell at offset (dx, dy, dz). Mask in [0, 255].
bool block_is_manifold(int mask);

}  // namespace hf
