#pragma once
// Boundary extraction and the topological invariants every stage checks:
// faces shared by at most two hexes, no duplicate hexes, a closed 2-manifold boundary,
// its Euler characteristic.
#include <string>
#include <vector>

#include "src/hex_mesh.hpp"

namespace hf {

struct BoundaryQuad {
  Quad nodes;  // outward-oriented (counter-clockwise seen from outside the mesh)
  int hex = -1;
  int face = -1;  // local face id into kHexFaces
};

// Faces that belong to exactly one hex, oriented outward.
std::vector<BoundaryQuad> boundary_quads(const HexMesh& mesh);

struct TopologyReport {
  int faces_in_more_than_two_hexes = 0;
  int duplicate_hexes = 0;
  int hexes_with_repeated_nodes = 0;
  int boundary_quads = 0;
  int boundary_nodes = 0;
  int boundary_edges = 0;
  int non_manifold_boundary_edges = 0;   // boundary edges not in exactly two boundary quads
  int non_manifold_boundary_vertices = 0;  // vertex whose quad fan is not a single cycle
  int boundary_components = 0;
  int euler_characteristic = 0;  // V - E + F of the boundary surface
  bool closed_manifold() const {
    return faces_in_more_than_two_hexes == 0 && duplicate_hexes == 0 && hexes_with_repeated_nodes == 0 &&
           non_manifold_boundary_edges == 0 && non_manifold_boundary_vertices == 0;
  }
  std::string describe() const;  // one line, for reports and InvariantError messages
};

TopologyReport check_topology(const HexMesh& mesh);
// Same report, and boundary_quads(mesh) into *quads: one pass over the faces instead of two.
TopologyReport check_topology(const HexMesh& mesh, std::vector<BoundaryQuad>* quads);

// Throws InvariantError naming the stage if check_topology() finds the boundary broken.
void require_closed_manifold(const HexMesh& mesh, const std::string& stage);

}  // namespace hf
