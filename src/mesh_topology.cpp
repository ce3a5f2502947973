#include "src/mesh_topology.hpp"

#include <algorithm>
#include <numeric>
#include <sstream>

#include "src/common/errors.hpp"

namespace hf {
namespace {

struct FaceRecord {
  std::array<int, 4> key;  // sorted node ids
  int hex;
  int face;
};

std::vector<FaceRecord> sorted_faces(const HexMesh& mesh) {
  std::vector<FaceRecord> faces;
  faces.reserve(mesh.hexes.size() * 6);
  for (int h = 0; h < mesh.hex_count(); ++h) {
    for (int f = 0; f < 6; ++f) {
      FaceRecord r{};
      for (int i = 0; i < 4; ++i) r.key[i] = mesh.hexes[h][kHexFaces[f][i]];
      std::sort(r.key.begin(), r.key.end());
      r.hex = h;
      r.face = f;
      faces.push_back(r);
    }
  }
  std::sort(faces.begin(), faces.end(), [](const FaceRecord& a, const FaceRecord& b) {
    return a.key != b.key ? a.key < b.key : a.hex < b.hex;
  });
  return faces;
}

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

std::vector<BoundaryQuad> boundary_quads(const HexMesh& mesh) {
  const auto faces = sorted_faces(mesh);
  std::vector<BoundaryQuad> out;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i == 1) {
      BoundaryQuad q;
      q.hex = faces[i].hex;
      q.face = faces[i].face;
      for (int k = 0; k < 4; ++k) q.nodes[k] = mesh.hexes[q.hex][kHexFaces[q.face][k]];
      out.push_back(q);
    }
    i = j;
  }
  // Deterministic order: by hex, then face.
  std::sort(out.begin(), out.end(),
            [](const BoundaryQuad& a, const BoundaryQuad& b) { return a.hex != b.hex ? a.hex < b.hex : a.face < b.face; });
  return out;
}

TopologyReport check_topology(const HexMesh& mesh) {
  TopologyReport r;
  for (const Hex& h : mesh.hexes) {
    Hex s = h;
    std::sort(s.begin(), s.end());
    if (std::adjacent_find(s.begin(), s.end()) != s.end()) ++r.hexes_with_repeated_nodes;
  }
  {
    std::vector<Hex> sorted(mesh.hexes);
    for (Hex& h : sorted) std::sort(h.begin(), h.end());
    std::sort(sorted.begin(), sorted.end());
    for (size_t i = 1; i < sorted.size(); ++i)
      if (sorted[i] == sorted[i - 1]) ++r.duplicate_hexes;
  }
  const auto faces = sorted_faces(mesh);
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i > 2) ++r.faces_in_more_than_two_hexes;
    i = j;
  }

  const auto quads = boundary_quads(mesh);
  r.boundary_quads = static_cast<int>(quads.size());

  // Edges: (min, max) with the count of boundary quads using them.
  std::vector<std::pair<int, int>> edges;
  edges.reserve(quads.size() * 4);
  for (const auto& q : quads)
    for (int k = 0; k < 4; ++k) {
      int a = q.nodes[k], b = q.nodes[(k + 1) % 4];
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i + 1;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    ++r.boundary_edges;
    if (j - i != 2) ++r.non_manifold_boundary_edges;
    i = j;
  }

  // Vertex fans: the link of each boundary vertex (edges prev-next of the quads around it)
  // must be one cycle.
  const int n = mesh.node_count();
  std::vector<int> count(n + 1, 0);
  for (const auto& q : quads)
    for (int k = 0; k < 4; ++k) ++count[q.nodes[k] + 1];
  std::partial_sum(count.begin(), count.end(), count.begin());
  std::vector<std::pair<int, int>> link(count[n]);
  std::vector<int> fill(count.begin(), count.end() - 1);
  for (const auto& q : quads)
    for (int k = 0; k < 4; ++k) link[fill[q.nodes[k]]++] = {q.nodes[(k + 3) % 4], q.nodes[(k + 1) % 4]};
  std::vector<int> local;
  for (int v = 0; v < n; ++v) {
    const int b = count[v], e = count[v + 1];
    if (b == e) continue;
    ++r.boundary_nodes;
    // Walk the link: a single cycle visits every link edge once, following prev -> next.
    bool ok = true;
    int visited = 1;
    int cur = link[b].second;
    std::vector<char> used(e - b, 0);
    used[0] = 1;
    while (cur != link[b].first) {
      int next = -1;
      for (int i = b; i < e; ++i)
        if (!used[i - b] && link[i].first == cur) { next = i; break; }
      if (next < 0) { ok = false; break; }
      used[next - b] = 1;
      ++visited;
      cur = link[next].second;
    }
    if (!ok || visited != e - b) ++r.non_manifold_boundary_vertices;
  }

  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (const auto& q : quads)
    for (int k = 1; k < 4; ++k) parent[find_root(parent, q.nodes[k])] = find_root(parent, q.nodes[0]);
  for (int v = 0; v < n; ++v)
    if (count[v] != count[v + 1] && find_root(parent, v) == v) ++r.boundary_components;

  r.euler_characteristic = r.boundary_nodes - r.boundary_edges + r.boundary_quads;
  return r;
}

std::string TopologyReport::describe() const {
  std::ostringstream s;
  s << boundary_quads << " boundary quads, " << boundary_components << " component(s), Euler characteristic "
    << euler_characteristic;
  if (faces_in_more_than_two_hexes) s << ", " << faces_in_more_than_two_hexes << " face(s) in more than two hexes";
  if (duplicate_hexes) s << ", " << duplicate_hexes << " duplicate hex(es)";
  if (hexes_with_repeated_nodes) s << ", " << hexes_with_repeated_nodes << " hex(es) with a repeated node";
  if (non_manifold_boundary_edges) s << ", " << non_manifold_boundary_edges << " non-manifold boundary edge(s)";
  if (non_manifold_boundary_vertices) s << ", " << non_manifold_boundary_vertices << " non-manifold boundary vertex(es)";
  return s.str();
}

void require_closed_manifold(const HexMesh& mesh, const std::string& stage) {
  const TopologyReport r = check_topology(mesh);
  if (!r.closed_manifold())
    throw InvariantError("after " + stage + ": the hex mesh boundary is not a closed 2-manifold: " + r.describe());
}

}  // namespace hf
