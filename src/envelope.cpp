#include "src/envelope.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "src/common/errors.hpp"
#include "src/constraint_target.hpp"
#include "src/quality.hpp"

namespace hf {
namespace {

std::uint64_t edge_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

bool is_characteristic(const NodeConstraint& c) { return c.role == NodeRole::Curve || c.role == NodeRole::Junction; }

std::vector<NodeConstraint> constraints_of(const HexMesh& mesh) {
  if (mesh.constraints.empty()) return std::vector<NodeConstraint>(mesh.positions.size());
  if (mesh.constraints.size() != mesh.positions.size())
    throw InvariantError("enveloping input: " + std::to_string(mesh.constraints.size()) + " node constraints for " +
                         std::to_string(mesh.positions.size()) + " nodes");
  return mesh.constraints;
}

std::vector<HexLayer> layers_of(const HexMesh& mesh) {
  if (mesh.layer.size() == mesh.hexes.size()) return mesh.layer;
  return std::vector<HexLayer>(mesh.hexes.size(), HexLayer::Primitive);
}

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

void unite(std::vector<int>& parent, int a, int b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a != b) parent[std::max(a, b)] = std::min(a, b);  // smallest id is the root: deterministic
}

// The boundary surface as a quad graph: edges with their two quads (closed manifold input).
struct BoundaryGraph {
  std::vector<BoundaryQuad> quads;
  std::vector<std::array<int, 2>> edge_nodes;  // per edge: its two nodes (a < b)
  std::vector<std::array<int, 2>> edge_quads;  // per edge: the two quads using it
  std::vector<std::array<int, 4>> quad_edges;  // per quad: edge of side k (nodes k, k+1)
  std::unordered_map<std::uint64_t, int> edge_of;

  int find_edge(int a, int b) const {
    const auto it = edge_of.find(edge_key(a, b));
    return it == edge_of.end() ? -1 : it->second;
  }
  int corner_of(int q, int node) const {
    for (int k = 0; k < 4; ++k)
      if (quads[q].nodes[k] == node) return k;
    return -1;
  }
};

// quads: boundary_quads(mesh).
BoundaryGraph boundary_graph(std::vector<BoundaryQuad> quads) {
  BoundaryGraph g;
  g.quads = std::move(quads);
  g.quad_edges.resize(g.quads.size());
  for (int q = 0; q < static_cast<int>(g.quads.size()); ++q)
    for (int k = 0; k < 4; ++k) {
      const int a = g.quads[q].nodes[k], b = g.quads[q].nodes[(k + 1) % 4];
      auto [it, inserted] = g.edge_of.emplace(edge_key(a, b), static_cast<int>(g.edge_nodes.size()));
      if (inserted) {
        g.edge_nodes.push_back({std::min(a, b), std::max(a, b)});
        g.edge_quads.push_back({q, -1});
      } else {
        g.edge_quads[it->second][1] = q;
      }
      g.quad_edges[q][k] = it->second;
    }
  return g;
}

int path_defects_in(const BoundaryGraph& g, int node_count, const std::vector<CharacteristicPath>& paths) {
  std::vector<char> on_boundary(node_count, 0);
  for (const auto& q : g.quads)
    for (int v : q.nodes) on_boundary[v] = 1;
  int defects = 0;
  for (const auto& p : paths) {
    const int n = static_cast<int>(p.nodes.size());
    for (int i = 0; i < n; ++i) {
      const int v = p.nodes[i];
      if (v < 0 || v >= node_count || !on_boundary[v]) {
        ++defects;
        continue;
      }
      if (i + 1 < n || (p.closed && n > 2)) {
        const int w = p.nodes[(i + 1) % n];
        if (w < 0 || w >= node_count || g.find_edge(v, w) < 0) ++defects;
      }
    }
  }
  return defects;
}

void require_paths_on_boundary(const BoundaryGraph& g, const HexMesh& mesh,
                               const std::vector<CharacteristicPath>& paths, const std::string& stage) {
  const int d = path_defects_in(g, mesh.node_count(), paths);
  if (d > 0)
    throw InvariantError(stage + ": " + std::to_string(d) +
                         " characteristic path node(s) or edge(s) are not on the mesh boundary");
}

enum class Exposure { None, All, Characteristic };

// Calls fn(a, b) for each pair of consecutive path nodes; a closed path (three nodes or more) wraps.
template <class Fn>
void for_each_path_edge(const CharacteristicPath& p, Fn&& fn) {
  const int m = static_cast<int>(p.nodes.size());
  const int edges = p.closed && m > 2 ? m : std::max(m - 1, 0);
  for (int i = 0; i < edges; ++i) fn(p.nodes[i], p.nodes[(i + 1) % m]);
}

// Votes for a patch id: the most frequent non-negative id, ties by the lowest; -1 without votes.
int winning_patch(const std::map<int, int>& votes) {
  int best = -1, best_count = 0;
  for (const auto& [id, count] : votes)
    if (id >= 0 && count > best_count) best = id, best_count = count;
  return best;
}

// The patch of every boundary quad: the vote of its Surface nodes; a quad without any (all four
// characteristic) takes the vote of its region (quads connected across non-characteristic edges).
std::vector<int> quad_patches(const BoundaryGraph& g, const std::vector<NodeConstraint>& c,
                              const std::vector<char>& characteristic_edge) {
  const int nq = static_cast<int>(g.quads.size());
  std::vector<int> region(nq);
  std::iota(region.begin(), region.end(), 0);
  for (int e = 0; e < static_cast<int>(g.edge_nodes.size()); ++e)
    if (!characteristic_edge[e] && g.edge_quads[e][1] >= 0) unite(region, g.edge_quads[e][0], g.edge_quads[e][1]);
  std::map<int, std::map<int, int>> region_votes;
  std::vector<int> patch(nq, -1);
  for (int q = 0; q < nq; ++q) {
    std::map<int, int> votes;
    for (int v : g.quads[q].nodes)
      if (c[v].role == NodeRole::Surface && c[v].id >= 0) ++votes[c[v].id];
    patch[q] = winning_patch(votes);
    auto& rv = region_votes[find_root(region, q)];
    for (const auto& [id, count] : votes) rv[id] += count;
  }
  for (int q = 0; q < nq; ++q)
    if (patch[q] < 0) patch[q] = winning_patch(region_votes[find_root(region, q)]);
  return patch;
}

// One enveloping operation: a new hex on every boundary quad, top nodes shared within the sectors
// that the exposed edges cut around each boundary node (see the header).
// checked: the boundary graph of a mesh whose boundary and paths were just verified; nullptr makes
// this function verify them itself.
EnvelopeLayer slit_envelope(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths, Exposure exposure,
                            HexLayer layer, const std::string& stage, const BoundaryGraph* checked) {
  BoundaryGraph own;
  if (!checked) {
    require_closed_manifold(mesh, stage + " input");
    own = boundary_graph(boundary_quads(mesh));
    require_paths_on_boundary(own, mesh, paths, stage + " input");
  }
  const BoundaryGraph& g = checked ? *checked : own;
  const std::vector<NodeConstraint> input_constraints = constraints_of(mesh);

  const int n = mesh.node_count();
  const int nq = static_cast<int>(g.quads.size());
  const int ne = static_cast<int>(g.edge_nodes.size());

  std::vector<char> characteristic_edge(ne, 0);
  for (const auto& p : paths) for_each_path_edge(p, [&](int a, int b) { characteristic_edge[g.find_edge(a, b)] = 1; });

  EnvelopeLayer out;
  std::vector<char> exposed(ne, exposure == Exposure::All ? 1 : 0);
  if (exposure == Exposure::Characteristic) exposed = characteristic_edge;
  std::vector<int> degree(n, 0);
  for (int e = 0; e < ne; ++e)
    if (exposed[e]) ++degree[g.edge_nodes[e][0]], ++degree[g.edge_nodes[e][1]];

  if (exposure == Exposure::Characteristic) {
    // End caps. A cap never lowers a degree nor makes a new degree-1 node, so one pass suffices,
    // and a node still of degree 1 when its turn comes still has its first exposed edge only.
    std::vector<int> first_exposed(n, -1);
    for (int e = 0; e < ne; ++e)
      if (exposed[e])
        for (int x : g.edge_nodes[e])
          if (first_exposed[x] < 0) first_exposed[x] = e;
    for (int v = 0; v < n; ++v) {
      if (degree[v] != 1) continue;
      const int e = first_exposed[v];
      int best = -1, best_new = 5;
      for (int q : g.edge_quads[e]) {
        int fresh = 0;
        for (int f : g.quad_edges[q]) fresh += exposed[f] ? 0 : 1;
        if (fresh < best_new || (fresh == best_new && q < best)) best = q, best_new = fresh;
      }
      for (int f : g.quad_edges[best])
        if (!exposed[f]) {
          exposed[f] = 1;
          ++degree[g.edge_nodes[f][0]];
          ++degree[g.edge_nodes[f][1]];
        }
      ++out.capped_path_ends;
    }
  }
  out.exposed_edges = static_cast<int>(std::count(exposed.begin(), exposed.end(), 1));

  // Sectors: slot 4q+k is corner k of quad q; slots joined across non-exposed edges share a top node.
  std::vector<int> sector(4 * nq);
  std::iota(sector.begin(), sector.end(), 0);
  for (int e = 0; e < ne; ++e) {
    if (exposed[e]) continue;
    const int q1 = g.edge_quads[e][0], q2 = g.edge_quads[e][1];
    for (int x : g.edge_nodes[e]) unite(sector, 4 * q1 + g.corner_of(q1, x), 4 * q2 + g.corner_of(q2, x));
  }
  std::vector<int> top_of_root(4 * nq, -1);
  std::vector<int> top(4 * nq);
  std::vector<int> base;  // per top node: the node it stands over
  for (int s = 0; s < 4 * nq; ++s) {
    const int r = find_root(sector, s);
    if (top_of_root[r] < 0) {
      top_of_root[r] = n + static_cast<int>(base.size());
      base.push_back(g.quads[s / 4].nodes[s % 4]);
    }
    top[s] = top_of_root[r];
  }
  const int n_top = static_cast<int>(base.size());

  const std::vector<int> patch = quad_patches(g, input_constraints, characteristic_edge);
  std::vector<std::map<int, int>> top_votes(n_top);
  for (int s = 0; s < 4 * nq; ++s) ++top_votes[top[s] - n][patch[s / 4]];

  HexMesh& m = out.mesh;
  m.positions = mesh.positions;
  m.hexes = mesh.hexes;
  m.layer = layers_of(mesh);
  m.constraints = input_constraints;
  m.positions.reserve(n + n_top);
  m.constraints.resize(n + n_top);
  for (int t = 0; t < n_top; ++t) {
    const int v = base[t];
    m.positions.push_back(mesh.positions[v]);
    if (degree[v] == 0) {
      // The node leaves the boundary: its single top node takes over its role.
      m.constraints[n + t] = input_constraints[v];
      m.constraints[v] = NodeConstraint{};
    } else {
      m.constraints[n + t] = NodeConstraint{NodeRole::Surface, winning_patch(top_votes[t])};
    }
  }
  m.hexes.reserve(m.hexes.size() + nq);
  for (int q = 0; q < nq; ++q) {
    const Quad& b = g.quads[q].nodes;
    m.hexes.push_back({b[0], b[1], b[2], b[3], top[4 * q], top[4 * q + 1], top[4 * q + 2], top[4 * q + 3]});
    m.layer.push_back(layer);
  }

  out.stands_over.resize(n + n_top);
  std::iota(out.stands_over.begin(), out.stands_over.begin() + n, 0);
  std::copy(base.begin(), base.end(), out.stands_over.begin() + n);

  // A node that left the boundary has exactly one top node: its sector's.
  std::vector<int> single_top(n, -1);
  for (int s = 0; s < 4 * nq; ++s) {
    const int v = g.quads[s / 4].nodes[s % 4];
    if (degree[v] == 0) single_top[v] = top[s];
  }
  out.paths = paths;
  for (auto& p : out.paths)
    for (int& v : p.nodes)
      if (degree[v] == 0) v = single_top[v];
  return out;
}

std::vector<ElementType> types_from_quads(const HexMesh& mesh, const std::vector<BoundaryQuad>& quads);

struct CheckedMesh {
  TopologyReport topology;
  BoundaryGraph graph;
};

CheckedMesh checked_mesh(const HexMesh& m) {
  std::vector<BoundaryQuad> quads;
  TopologyReport topology = check_topology(m, &quads);
  return {topology, boundary_graph(std::move(quads))};
}

CheckedMesh check_step(const HexMesh& m, const std::vector<CharacteristicPath>& paths, int euler,
                       const std::string& stage) {
  CheckedMesh checked = checked_mesh(m);
  const TopologyReport& r = checked.topology;
  if (!r.closed_manifold())
    throw InvariantError("after " + stage + ": the boundary is not a closed 2-manifold: " + r.describe());
  if (r.euler_characteristic != euler)
    throw InvariantError("after " + stage + ": the boundary Euler characteristic changed from " +
                         std::to_string(euler) + " to " + std::to_string(r.euler_characteristic));
  const int d = path_defects_in(checked.graph, m.node_count(), paths);
  if (d > 0)
    throw InvariantError("after " + stage + ": " + std::to_string(d) +
                         " characteristic path node(s) or edge(s) left the boundary");
  return checked;
}

// Starting geometry of a double enveloping (Step 3); see the header.
constexpr int kNormalSmoothingSweeps = 4;  // Laplacian sweeps over the primitive boundary normals
constexpr int kOuterRelaxSweeps = 3;       // Laplacian sweeps of the outer Surface nodes on their patches
constexpr double kOuterRelaxFraction = 0.5;  // fraction of the move to the neighbour average per sweep
constexpr double kRayReachEdges = 4.0;      // rays give up beyond this many mean edge lengths

// First point where the ray from `from` along unit `dir` meets the surface (sphere tracing on the
// signed distance, from inside the solid); false when it leaves the solid first or goes too far.
bool ray_to_surface(const Domain& domain, const Vec3& from, const Vec3& dir, double reach, double tol, Vec3& hit) {
  double t = 0.0;
  for (int it = 0; it < 64 && t <= reach; ++it) {
    const Vec3 p = from + t * dir;
    const double s = domain.signed_distance(p);
    if (std::abs(s) <= tol) {
      hit = p;
      return true;
    }
    if (s > 0.0) return false;  // started outside (or overshot): no inside ray to follow
    t += std::max(-s, tol);
  }
  return false;
}

void place_double(HexMesh& m, const EnvelopeLayer& step1, const std::vector<BoundaryQuad>& step1_quads,
                  const EnvelopeLayer& step2, int primitive_nodes, int primitive_hexes, const Domain& domain,
                  const EnvelopeOptions& options) {
  const int n1 = step1.mesh.node_count();
  const int step1_hexes = step1.mesh.hex_count();
  std::vector<char> slit_node(primitive_nodes, 0);  // primitive node still on the boundary after Step 1
  for (const auto& q : step1_quads)
    for (int v : q.nodes)
      if (v < primitive_nodes) slit_node[v] = 1;

  // Base points of the Step-1 top nodes, and the outward normals of the primitive boundary (the
  // bottom quads of the Step-1 hexes, counter-clockwise seen from their top: the diagonal cross
  // product points out, with length twice the area).
  std::vector<Vec3> dir_sum(n1, Vec3::Zero());
  std::vector<double> length_sum(n1, 0.0);
  std::vector<int> length_count(n1, 0);
  std::vector<Vec3> normal(primitive_nodes, Vec3::Zero());
  std::vector<std::vector<int>> boundary_neighbours(primitive_nodes);
  double edge_sum = 0.0;
  int edge_count = 0;
  for (int h = primitive_hexes; h < step1_hexes; ++h) {
    const Hex& hex = step1.mesh.hexes[h];
    Vec3 centroid = Vec3::Zero();
    for (int k = 0; k < 4; ++k) centroid += 0.25 * m.positions[hex[k]];
    const Vec3 n = (m.positions[hex[2]] - m.positions[hex[0]]).cross(m.positions[hex[3]] - m.positions[hex[1]]);
    for (int k = 0; k < 4; ++k) {
      const int t = hex[k + 4], v = hex[k];
      normal[v] += n;
      boundary_neighbours[v].push_back(hex[(k + 1) % 4]);
      const Vec3 d = centroid - m.positions[v];
      if (d.norm() > 0.0) dir_sum[t] += d.normalized();
      for (int w : {hex[(k + 1) % 4], hex[(k + 3) % 4]}) {
        length_sum[t] += (m.positions[w] - m.positions[v]).norm();
        ++length_count[t];
      }
      edge_sum += (m.positions[hex[(k + 1) % 4]] - m.positions[v]).norm();
      ++edge_count;
    }
  }
  const double mean_edge = edge_count > 0 ? edge_sum / edge_count : 1.0;
  // Smoothed normals: on a staircase the raw normals of neighbouring nodes differ by 90 degrees,
  // and closest points (or raw-normal rays) of neighbours cross there; smoothed ones fan out.
  for (auto& nb : boundary_neighbours) {
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
  }
  for (Vec3& n : normal)
    if (n.norm() > 0.0) n.normalize();
  for (int sweep = 0; sweep < kNormalSmoothingSweeps; ++sweep) {
    std::vector<Vec3> next = normal;
    for (int v = 0; v < primitive_nodes; ++v) {
      if (boundary_neighbours[v].empty()) continue;
      Vec3 avg = Vec3::Zero();
      for (int w : boundary_neighbours[v]) avg += normal[w];
      const Vec3 n = normal[v] + avg / static_cast<double>(boundary_neighbours[v].size());
      if (n.norm() > 1e-9) next[v] = n.normalized();
    }
    normal.swap(next);
  }

  // Outer nodes over slit nodes first: the outer nodes of the slit's sides start from them.
  std::vector<int> outer_of(n1, -1);
  for (int o = n1; o < m.node_count(); ++o) outer_of[step2.stands_over[o]] = o;
  for (int v = 0; v < primitive_nodes; ++v)
    if (outer_of[v] >= 0) m.positions[outer_of[v]] = constraint_target(domain, m.positions[v], m.constraints[outer_of[v]]);
  std::vector<Vec3> inner_of(n1, Vec3::Zero());
  for (int t = primitive_nodes; t < n1; ++t) {
    const int v = step1.stands_over[t];
    Vec3 inner = m.positions[v];  // base point of the Step-1 node
    Vec3 query = inner;           // where its outer node's target is sought from
    if (slit_node[v] && length_count[t] > 0 && dir_sum[t].norm() > 1e-9) {
      // Both ends shift into the sector: the inner one from the slit node, the outer one from the
      // slit node's own target (on the curve), so a slit opens on convex and concave creases alike.
      const Vec3 shift = options.slit_offset_fraction * (length_sum[t] / length_count[t]) * dir_sum[t].normalized();
      inner += shift;
      query = m.positions[outer_of[v]] + shift;
    } else if (normal[v].norm() > 0.0) {
      // Seek the target from where the smoothed normal meets the surface, not from v itself.
      Vec3 hit;
      // Reach in the node's own edges (an adaptive mesh has several sizes; uniform: the mean edge).
      const double edge = length_count[t] > 0 ? length_sum[t] / length_count[t] : mean_edge;
      if (ray_to_surface(domain, inner, normal[v], kRayReachEdges * edge, 1e-3 * edge, hit)) query = hit;
    }
    inner_of[t] = inner;
    if (outer_of[t] >= 0) m.positions[outer_of[t]] = constraint_target(domain, query, m.constraints[outer_of[t]]);
  }
  // Relax the outer Surface nodes over Step-1 nodes on their patches (neighbours across the top
  // faces of the Step-2 hexes, Jacobi sweeps: order-independent).
  std::vector<std::vector<int>> outer_neighbours(m.node_count());
  for (int h = step1_hexes; h < m.hex_count(); ++h)
    for (int k = 0; k < 4; ++k) outer_neighbours[m.hexes[h][4 + k]].push_back(m.hexes[h][4 + (k + 1) % 4]),
                                    outer_neighbours[m.hexes[h][4 + (k + 1) % 4]].push_back(m.hexes[h][4 + k]);
  std::vector<int> relaxed;
  for (int t = primitive_nodes; t < n1; ++t) {
    const int o = outer_of[t];
    if (o < 0 || m.constraints[o].role != NodeRole::Surface || slit_node[step1.stands_over[t]]) continue;
    auto& nb = outer_neighbours[o];
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    if (!nb.empty()) relaxed.push_back(o);
  }
  for (int sweep = 0; sweep < kOuterRelaxSweeps; ++sweep) {
    std::vector<Vec3> next(relaxed.size());
    for (size_t i = 0; i < relaxed.size(); ++i) {
      const int o = relaxed[i];
      Vec3 avg = Vec3::Zero();
      for (int w : outer_neighbours[o]) avg += m.positions[w];
      avg /= static_cast<double>(outer_neighbours[o].size());
      next[i] = constraint_target(domain, m.positions[o] + kOuterRelaxFraction * (avg - m.positions[o]), m.constraints[o]);
    }
    for (size_t i = 0; i < relaxed.size(); ++i) m.positions[relaxed[i]] = next[i];
  }
  for (int t = primitive_nodes; t < n1; ++t) {
    const Vec3 outer = outer_of[t] >= 0 ? m.positions[outer_of[t]] : inner_of[t];
    m.positions[t] = inner_of[t] + options.first_layer_fraction * (outer - inner_of[t]);
  }
}

}  // namespace

// ---- Classification ---------------------------------------------------------------------------

std::string TypeCounts::describe() const {
  std::ostringstream s;
  s << "internal " << internal << ", type0 " << type0 << ", type1 " << type1 << ", type2 " << type2 << ", type3 "
    << type3;
  return s.str();
}

namespace {

std::vector<ElementType> types_from_quads(const HexMesh& mesh, const std::vector<BoundaryQuad>& quads) {
  const bool has_roles = mesh.constraints.size() == mesh.positions.size();
  std::vector<char> boundary_node(mesh.positions.size(), 0);
  std::vector<int> boundary_faces(mesh.hexes.size(), 0);
  std::vector<char> type3(mesh.hexes.size(), 0);
  for (const auto& q : quads) {
    ++boundary_faces[q.hex];
    int characteristic = 0;
    for (int v : q.nodes) {
      boundary_node[v] = 1;
      if (has_roles && is_characteristic(mesh.constraints[v])) ++characteristic;
    }
    if (characteristic >= 3) type3[q.hex] = 1;
  }
  std::vector<ElementType> types(mesh.hexes.size());
  for (int h = 0; h < mesh.hex_count(); ++h) {
    int nodes = 0;
    for (int v : mesh.hexes[h]) nodes += boundary_node[v];
    if (boundary_faces[h] == 0)
      types[h] = nodes == 0 ? ElementType::Internal : ElementType::Type1;
    else if (type3[h])
      types[h] = ElementType::Type3;
    else if (nodes >= 5)
      types[h] = ElementType::Type2;
    else
      types[h] = ElementType::Type0;  // one boundary face, its four nodes the only boundary nodes
  }
  return types;
}

}  // namespace

std::vector<ElementType> boundary_element_types(const HexMesh& mesh) {
  return types_from_quads(mesh, boundary_quads(mesh));
}

TypeCounts count_types(const std::vector<ElementType>& types) {
  TypeCounts c;
  for (ElementType t : types) switch (t) {
      case ElementType::Internal: ++c.internal; break;
      case ElementType::Type0: ++c.type0; break;
      case ElementType::Type1: ++c.type1; break;
      case ElementType::Type2: ++c.type2; break;
      case ElementType::Type3: ++c.type3; break;
    }
  return c;
}

TypeCounts classify_boundary_elements(const HexMesh& mesh) { return count_types(boundary_element_types(mesh)); }

// ---- Single operations --------------------------------------------------------------------------

EnvelopeLayer envelope_mode1(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths, HexLayer layer) {
  return slit_envelope(mesh, paths, Exposure::None, layer, "Mode 1 enveloping", nullptr);
}

EnvelopeLayer envelope_mode2(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths, HexLayer layer) {
  return slit_envelope(mesh, paths, Exposure::All, layer, "Mode 2 enveloping", nullptr);
}

EnvelopeLayer envelope_nonisomorphic(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths,
                                     HexLayer layer) {
  return slit_envelope(mesh, paths, Exposure::Characteristic, layer, "non-isomorphic enveloping", nullptr);
}

int path_defects(const HexMesh& mesh, const std::vector<CharacteristicPath>& paths) {
  return path_defects_in(boundary_graph(boundary_quads(mesh)), mesh.node_count(), paths);
}

// ---- The stage ----------------------------------------------------------------------------------

EnvelopeScheme parse_envelope_scheme(std::string_view name) {
  for (EnvelopeScheme s : {EnvelopeScheme::None, EnvelopeScheme::Mode1, EnvelopeScheme::DoubleMode2,
                           EnvelopeScheme::DoubleNonIsomorphic})
    if (name == envelope_scheme_name(s)) return s;
  throw OptionError("envelope-scheme", "unknown value '" + std::string(name) +
                                           "'; valid: none, mode1, double-mode2, double-nonisomorphic");
}

std::string_view envelope_scheme_name(EnvelopeScheme scheme) {
  switch (scheme) {
    case EnvelopeScheme::None: return "none";
    case EnvelopeScheme::Mode1: return "mode1";
    case EnvelopeScheme::DoubleMode2: return "double-mode2";
    case EnvelopeScheme::DoubleNonIsomorphic: return "double-nonisomorphic";
  }
  return "none";
}

void validate(const EnvelopeOptions& options) {
  if (!(options.first_layer_fraction > 0.0 && options.first_layer_fraction < 1.0))
    throw OptionError("first_layer_fraction",
                      "must lie in (0, 1), got " + std::to_string(options.first_layer_fraction));
  if (!(options.slit_offset_fraction >= 0.0 && options.slit_offset_fraction < 0.5))
    throw OptionError("slit_offset_fraction",
                      "must lie in [0, 0.5), got " + std::to_string(options.slit_offset_fraction));
}

EnvelopeResult envelope(const HexMesh& primitive, const std::vector<CharacteristicPath>& paths, const Domain* domain,
                        const EnvelopeOptions& options) {
  validate(options);
  CheckedMesh input = checked_mesh(primitive);
  const TopologyReport& before = input.topology;
  if (!before.closed_manifold())
    throw InvariantError("envelope input: the primitive mesh boundary is not a closed 2-manifold: " + before.describe());
  require_paths_on_boundary(input.graph, primitive, paths, "envelope input");

  EnvelopeResult result;
  EnvelopeReport& r = result.report;
  r.scheme = options.scheme;
  r.types_primitive = count_types(types_from_quads(primitive, input.graph.quads));
  r.hexes_primitive = primitive.hex_count();
  r.nodes_primitive = primitive.node_count();
  r.boundary_quads_primitive = before.boundary_quads;
  r.euler_characteristic = before.euler_characteristic;
  {
    std::vector<std::uint64_t> keys;
    for (const auto& p : paths) for_each_path_edge(p, [&](int a, int b) { keys.push_back(edge_key(a, b)); });
    std::sort(keys.begin(), keys.end());
    r.characteristic_edges = static_cast<int>(std::unique(keys.begin(), keys.end()) - keys.begin());
  }

  std::vector<ElementType> types;  // of the returned mesh (positions do not change types)
  switch (options.scheme) {
    case EnvelopeScheme::None: {
      result.mesh = primitive;
      result.mesh.constraints = constraints_of(primitive);
      result.mesh.layer = layers_of(primitive);
      result.paths = paths;
      r.topology_final = before;
      types = types_from_quads(primitive, input.graph.quads);
      r.types_after_step1 = r.types_after_step2 = r.types_primitive;
      r.hexes_after_step1 = primitive.hex_count();
      r.nodes_after_step1 = primitive.node_count();
      break;
    }
    case EnvelopeScheme::Mode1: {
      EnvelopeLayer l1 = slit_envelope(primitive, paths, Exposure::None, HexLayer::EnvelopeStep1, "Mode 1", &input.graph);
      const CheckedMesh c1 = check_step(l1.mesh, l1.paths, r.euler_characteristic, "Mode 1 enveloping");
      r.topology_final = c1.topology;
      types = types_from_quads(l1.mesh, c1.graph.quads);
      r.types_after_step1 = r.types_after_step2 = count_types(types);
      r.hexes_after_step1 = l1.mesh.hex_count();
      r.nodes_after_step1 = l1.mesh.node_count();
      if (domain)
        for (int o = primitive.node_count(); o < l1.mesh.node_count(); ++o)
          l1.mesh.positions[o] =
              constraint_target(*domain, primitive.positions[l1.stands_over[o]], l1.mesh.constraints[o]);
      result.mesh = std::move(l1.mesh);
      result.paths = std::move(l1.paths);
      break;
    }
    case EnvelopeScheme::DoubleMode2:
    case EnvelopeScheme::DoubleNonIsomorphic: {
      const bool mode2 = options.scheme == EnvelopeScheme::DoubleMode2;
      const std::string step1_name = mode2 ? "Step 1 (Mode 2)" : "Step 1 (non-isomorphic)";
      const EnvelopeLayer l1 = slit_envelope(primitive, paths, mode2 ? Exposure::All : Exposure::Characteristic,
                                             HexLayer::EnvelopeStep1, step1_name, &input.graph);
      const CheckedMesh c1 = check_step(l1.mesh, l1.paths, r.euler_characteristic, step1_name);
      r.types_after_step1 = count_types(types_from_quads(l1.mesh, c1.graph.quads));
      r.hexes_after_step1 = l1.mesh.hex_count();
      r.nodes_after_step1 = l1.mesh.node_count();
      r.exposed_edges = l1.exposed_edges;
      r.capped_path_ends = l1.capped_path_ends;

      EnvelopeLayer l2 = slit_envelope(l1.mesh, l1.paths, Exposure::None, HexLayer::EnvelopeStep2, "Step 2", &c1.graph);
      const CheckedMesh c2 = check_step(l2.mesh, l2.paths, r.euler_characteristic, "Step 2 (Mode 1)");
      r.topology_final = c2.topology;
      types = types_from_quads(l2.mesh, c2.graph.quads);
      r.types_after_step2 = count_types(types);
      if (domain)
        place_double(l2.mesh, l1, c1.graph.quads, l2, primitive.node_count(), primitive.hex_count(), *domain, options);
      result.mesh = std::move(l2.mesh);
      result.paths = std::move(l2.paths);
      for (int h = 0; h < result.mesh.hex_count(); ++h)
        if (types[h] != ElementType::Internal && types[h] != ElementType::Type0) r.non_type0_boundary_hexes.push_back(h);
      break;
    }
  }
  r.types_final = count_types(types);
  r.hexes_final = result.mesh.hex_count();
  r.nodes_final = result.mesh.node_count();
  r.boundary_quads_final = r.topology_final.boundary_quads;
  r.geometry_placed = domain != nullptr && options.scheme != EnvelopeScheme::None;
  for (int h = primitive.hex_count(); h < result.mesh.hex_count(); ++h) {
    ++r.new_hexes;
    const HexCorners x = hex_corners(result.mesh, h);
    if (hex_volume(x) > 0.0) ++r.new_hexes_positive_volume;
    if (hex_jacobian(x) > 0.0) ++r.new_hexes_positive_jacobians;
    const double sj = hex_scaled_jacobian(x);
    if (!is_verdict_sentinel(QualityMetric::ScaledJacobian, sj))
      r.new_hexes_min_scaled_jacobian = std::min(r.new_hexes_min_scaled_jacobian, sj);
  }
  return result;
}

}  // namespace hf
