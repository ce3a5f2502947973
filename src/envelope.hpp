#pragma once
// Stage 4 of the paper: classify the boundary elements of the primitive mesh (Types 0-3) and
// cure the degenerate ones by enveloping (Mode 1, Mode 2, non-isomorphic, double enveloping).
//
// Vocabulary (the paper's): a boundary node lies on a boundary quad; a characteristic node has
// role Curve or Junction; a boundary element has at least one boundary node.
//   Type 0: exactly one boundary face, four boundary nodes, fewer than three characteristic.
//   Type 1: boundary nodes but no boundary face.
//   Type 2: a boundary face and at least five boundary nodes.
//   Type 3: a boundary face with at least three characteristic nodes (wins over Type 2).
//
// Every enveloping operation puts one new hex on each boundary quad (its bottom), with four top
// nodes. Which top nodes neighbouring new hexes share is decided by a set of "exposed" edges of
// the old boundary: around each boundary node the quads of its fan fall into sectors cut by the
// exposed edges; the quads of one sector share one top node. Across an exposed edge the two new
// hexes keep separate top nodes, so both side faces over that edge are boundary faces: a zero-
// width slit whose walls meet at the old edge.
//   Mode 1:          no edge exposed (one new node per boundary node, only top faces exposed).
//   Mode 2:          every edge exposed (each new hex owns its four top nodes).
//   Non-isomorphic:  the characteristic edges exposed, plus end caps (below).
// Roles: a boundary node with no exposed edge hands its role to its single top node and becomes
// Interior (the paper's Mode 1 take-over); a node on an exposed edge stays on the boundary (at the
// bottom of the slit) and keeps its role, and its top nodes get the Surface role of the patch of
// the quads of their sector.
//
// End caps. Where a path ends at a node with no other exposed edge (an isolated end point, or a
// path ending at a junction no other path reaches), the fan has a single cut, so both sides share
// one top node there and the slit closes into a pocket whose bottom node has only two boundary
// faces. Mode 1 on such a node makes two hexes that share two adjacent faces at it, with the same
// three corner edges in opposite orientation: one of them is inverted whatever the positions, so
// no smoother can repair it (and a one-edge path would not be slit at all). We therefore close
// every such end by also exposing the other edges of one quad beside the last path edge (the
// side quad that needs the fewest new exposed edges, ties by the lower boundary-quad index): that
// quad's new hex is split off on that side only, and every slit node then has >= 2 exposed edges.
//
// Double enveloping (envelope() with a Double* scheme):
//   Step 1: Mode 2 or non-isomorphic on the primitive boundary (layer EnvelopeStep1).
//   Step 2: Mode 1 on every boundary quad Step 1 made, slit walls included (layer EnvelopeStep2).
//           Its take-over moves every role one layer out: curve/junction roles to the outer nodes
//           above the primitive path nodes (lining the slit), surface roles to the outer nodes
//           above the Step-1 top nodes, with the patch of the primitive quad they stand over.
//   Step 3: relocate the characteristic (and all other outer) nodes to their starting positions.
// Afterwards only the Step-2 hexes touch the boundary, each with one boundary face whose outer
// nodes are at most the two nodes over a characteristic edge: all Type 0.
//
// Starting geometry. Without a Domain every new node starts at the position of the node it stands
// over (the paper's zero-volume layers; exact counts in tests). With a Domain (Lesson 1: give the
// layers real thickness before fitting) every outer node starts at its constraint target
// (constraint_target()) and every Step-1 node first_layer_fraction of the way from its inner base
// point to its outer node, so both layers start with real thickness:
//   - outer node over a primitive node v (a slit node): target of its role seen from v;
//   - Step-1 node of a sector of a non-slit node v: inner base v, outer node's target seen from
//     where the ray from v along its smoothed outward normal (area-weighted normals of the
//     primitive boundary quads, a few Laplacian sweeps) meets the surface, or from v if it does
//     not within a few edge lengths: closest points seen from the nodes of a staircase cross on
//     concave corners, rays along smoothed normals fan out; then the outer Surface nodes over
//     non-slit nodes take a few Jacobi sweeps of Laplacian relaxation, each projected back onto
//     their patch, before the Step-1 nodes are placed;
//   - Step-1 node of a sector of a slit node v: both ends shift into the sector (the mean of the
//     directions from v to the centres of the sector's quads) by slit_offset_fraction of the mean
//     edge length at v: inner base v + shift, outer target seen from (v's outer node) + shift.
// So the primitive path node stays, the outer node over it goes onto the curve, and each side's
// Step-1 and outer nodes go toward their own patch: the two walls of a slit start apart on convex
// and concave creases alike (on a concave crease, targets seen from v itself would land both sides
// on the curve), and a Step-1 node does not sit on the line from the slit node to its outer node
// (a flat wall corner). The Mode1 scheme puts its new nodes at their targets seen from v.
// Measured (bench_envelope, gap 0.5 cell): every new hex starts with all corner Jacobians positive
// on boxes and on an L-shaped block; Verdict min scaled Jacobian 0.35 (box) and 0.18 (L).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/domain.hpp"
#include "src/hex_mesh.hpp"
#include "src/mesh_topology.hpp"

namespace hf {

// ---- Classification ---------------------------------------------------------------------------

enum class ElementType : std::uint8_t { Internal, Type0, Type1, Type2, Type3 };

struct TypeCounts {
  int internal = 0;  // no boundary node
  int type0 = 0;
  int type1 = 0;
  int type2 = 0;
  int type3 = 0;
  int boundary() const { return type0 + type1 + type2 + type3; }
  int total() const { return internal + boundary(); }
  bool operator==(const TypeCounts& o) const {
    return internal == o.internal && type0 == o.type0 && type1 == o.type1 && type2 == o.type2 && type3 == o.type3;
  }
  std::string describe() const;  // "internal 1, type0 6, type1 0, type2 12, type3 8"
};

// The type of every hex, in hex order.
std::vector<ElementType> boundary_element_types(const HexMesh& mesh);
TypeCounts count_types(const std::vector<ElementType>& types);
// count_types(boundary_element_types(mesh)).
TypeCounts classify_boundary_elements(const HexMesh& mesh);

// ---- Single enveloping operations (topology; new nodes at the position they stand over) -------

struct EnvelopeLayer {
  HexMesh mesh;                           // input hexes first (same ids), then one new hex per boundary quad
  std::vector<CharacteristicPath> paths;  // renumbered where a role moved to a top node
  std::vector<int> stands_over;           // per node: the input node it was made above (input nodes: themselves)
  int exposed_edges = 0;                  // input boundary edges with a slit over them
  int capped_path_ends = 0;               // isolated path ends closed by an end cap
};

// New hexes get `layer`; input nodes keep their ids, new nodes follow in boundary_quads() order.
// Each throws InvariantError if the input boundary is not a closed 2-manifold or a path is not a
// chain of boundary edges.
EnvelopeLayer envelope_mode1(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths,
                             HexLayer layer = HexLayer::EnvelopeStep1);
EnvelopeLayer envelope_mode2(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths,
                             HexLayer layer = HexLayer::EnvelopeStep1);
EnvelopeLayer envelope_nonisomorphic(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths,
                                     HexLayer layer = HexLayer::EnvelopeStep1);

// Consecutive path nodes (closed paths wrap) that are not an edge of a boundary quad, plus path
// nodes that are not boundary nodes: 0 when every path is a chain of boundary edges.
int path_defects(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths);

// ---- The stage ----------------------------------------------------------------------------------

enum class EnvelopeScheme : std::uint8_t { None, Mode1, DoubleMode2, DoubleNonIsomorphic };

// "none", "mode1", "double-mode2", "double-nonisomorphic"; OptionError("envelope-scheme") otherwise.
EnvelopeScheme parse_envelope_scheme(std::string_view name);
std::string_view envelope_scheme_name(EnvelopeScheme scheme);

struct EnvelopeOptions {
  // Which enveloping to apply to the primitive mesh.
  EnvelopeScheme scheme = EnvelopeScheme::DoubleNonIsomorphic;
  // Step-1 nodes start this fraction of the way from their base point (0) to their outer node (1); in (0, 1).
  double first_layer_fraction = 0.5;
  // The two sides of a slit start apart by this fraction of the mean primitive edge length at the
  // slit node (each side moves this far into its own sector); in [0, 0.5).
  double slit_offset_fraction = 0.25;
};

// Throws OptionError naming the field if a value is out of range.
void validate(const EnvelopeOptions& options);

struct EnvelopeReport {
  EnvelopeScheme scheme = EnvelopeScheme::None;
  TypeCounts types_primitive;    // before any step
  TypeCounts types_after_step1;  // after Mode 1 (mode1 scheme) or Mode 2 / non-isomorphic
  TypeCounts types_after_step2;  // after Mode 1 on Step 1's boundary (double schemes; else = step 1)
  TypeCounts types_final;        // the returned mesh (after Step 3)
  int hexes_primitive = 0, nodes_primitive = 0;
  int hexes_after_step1 = 0, nodes_after_step1 = 0;
  int hexes_final = 0, nodes_final = 0;
  int boundary_quads_primitive = 0, boundary_quads_final = 0;
  int euler_characteristic = 0;  // of the boundary; every step keeps it (checked)
  TopologyReport topology_final;  // check_topology() of the returned mesh
  int characteristic_edges = 0;  // distinct primitive edges on a path
  int exposed_edges = 0;         // primitive edges slit by Step 1 (characteristic + end caps, or all)
  int capped_path_ends = 0;      // isolated path ends closed by an end cap
  // Boundary hexes of the returned mesh that are not Type 0 (double schemes; empty when cured).
  std::vector<int> non_type0_boundary_hexes;
  bool geometry_placed = false;  // a Domain was given: new nodes moved off the zero-volume start
  int new_hexes = 0;
  int new_hexes_positive_volume = 0;     // exact trilinear volume > 0 (hex_volume)
  int new_hexes_positive_jacobians = 0;  // Verdict Jacobian > 0: every corner (and the centre) positive
  // Verdict scaled Jacobian over the new hexes that have no collapsed edge (those count as not positive above).
  double new_hexes_min_scaled_jacobian = 1.0;
};

struct EnvelopeResult {
  HexMesh mesh;                           // primitive hexes first, then Step-1, then Step-2 hexes
  std::vector<CharacteristicPath> paths;  // on the outer nodes
  EnvelopeReport report;
};

// The whole stage. `domain` may be nullptr (zero-volume layers). After every step it checks the
// invariants and throws InvariantError when one breaks: faces in at most two hexes, no duplicate
// hexes, closed 2-manifold boundary, unchanged Euler characteristic, paths chains of boundary edges.
EnvelopeResult envelope(const HexMesh& primitive, const std::vector<CharacteristicPath>& paths, const Domain* domain,
                        const EnvelopeOptions& options = {});

}  // namespace hf
