#pragma once
// The all-hex mesh every stage from the primitive mesh on reads and writes, and the one place
// that draws the hex corner numbering. Conversion to a file format's node order happens in io.
//
//          7---------6          z
//         /|        /|          |  y
//        4---------5 |          | /
//        | |       | |          |/
//        | 3-------|-2          +----- x
//        |/        |/
//        0---------1
//
// VTK_HEXAHEDRON order: 0-1-2-3 is the bottom face, counter-clockwise seen from above (+z);
// node i+4 lies above node i. A hex in this order with positive volume has a right-handed
// frame (1-0, 3-0, 4-0) at corner 0.
#include <array>
#include <cstdint>
#include <vector>

#include "src/common/vec3.hpp"

namespace hf {

using Hex = std::array<int, 8>;
using Quad = std::array<int, 4>;

// Faces with outward normals (right-hand rule), local corner ids.
inline constexpr std::array<std::array<int, 4>, 6> kHexFaces = {{
    {0, 3, 2, 1},  // -z (bottom)
    {4, 5, 6, 7},  // +z (top)
    {0, 1, 5, 4},  // -y
    {1, 2, 6, 5},  // +x
    {2, 3, 7, 6},  // +y
    {3, 0, 4, 7},  // -x
}};

inline constexpr std::array<std::array<int, 2>, 12> kHexEdges = {{
    {0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6}, {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7},
}};

// For each corner, its three edge neighbours in the order that makes a right-handed frame
// (Verdict's corner Jacobian convention).
inline constexpr std::array<std::array<int, 3>, 8> kCornerNeighbours = {{
    {1, 3, 4}, {2, 0, 5}, {3, 1, 6}, {0, 2, 7}, {7, 5, 0}, {4, 6, 1}, {5, 7, 2}, {6, 4, 3},
}};

// What a node is tied to: its degrees of freedom are the enum's value (Mesquite's numbering).
enum class NodeRole : std::uint8_t { Junction = 0, Curve = 1, Surface = 2, Interior = 3 };

struct NodeConstraint {
  NodeRole role = NodeRole::Interior;
  int id = -1;  // junction id, curve id or patch id; -1 for interior nodes
  bool operator==(const NodeConstraint& o) const { return role == o.role && id == o.id; }
};

// Which stage made a hex: the primitive mesh or the k-th enveloping layer.
enum class HexLayer : std::uint8_t { Primitive = 0, EnvelopeStep1 = 1, EnvelopeStep2 = 2 };

struct HexMesh {
  std::vector<Vec3> positions;
  std::vector<Hex> hexes;
  std::vector<NodeConstraint> constraints;  // one per node (empty = all interior)
  std::vector<HexLayer> layer;              // one per hex (empty = all primitive)

  int node_count() const { return static_cast<int>(positions.size()); }
  int hex_count() const { return static_cast<int>(hexes.size()); }
};

// A chain of primitive-boundary edges standing for one characteristic curve.
struct CharacteristicPath {
  int curve = -1;
  std::vector<int> nodes;  // mesh node ids in order; closed paths do not repeat the first node
  bool closed = false;
};

}  // namespace hf
