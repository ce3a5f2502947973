#include "src/mesh_topology.hpp"

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <sstream>

#include "src/common/errors.hpp"

namespace hf {
namespace {

// Face `f` of hex `h` has index h * 6 + f. Faces with the same node set are grouped by a counting
// sort on their smallest node (linear) and a sort of each bucket, which holds only the few faces
// around one node, on the other three: sorting all 6H faces by comparison was enveloping's hot spot.
struct FaceGroups {
  std::vector<int> boundary;  // indices of faces whose node set no other face has, ascending
  int overfull = 0;           // node sets held by more than two faces
};

// Face `index` with its node ids sorted: `first` is the smallest, `rest` the other three.
struct FaceKey {
  int first;
  std::array<int, 3> rest;
};

inline FaceKey face_key(const Hex& h, int f) {
  std::array<int, 4> k;
  for (int i = 0; i < 4; ++i) k[i] = h[kHexFaces[f][i]];
  auto cs = [&k](int i, int j) {
    if (k[j] < k[i]) std::swap(k[i], k[j]);
  };
  cs(0, 1), cs(2, 3), cs(0, 2), cs(1, 3), cs(1, 2);
  return {k[0], {k[1], k[2], k[3]}};
}

struct BucketEntry {
  std::array<int, 3> rest;  // the face's nodes after its smallest
  int face;                 // face index
};

// Spelled out: std::array's operators go through memcmp, a call per comparison.
inline bool same_rest(const BucketEntry& a, const BucketEntry& b) {
  return a.rest[0] == b.rest[0] && a.rest[1] == b.rest[1] && a.rest[2] == b.rest[2];
}
inline bool entry_less(const BucketEntry& a, const BucketEntry& b) {
  if (a.rest[0] != b.rest[0]) return a.rest[0] < b.rest[0];
  if (a.rest[1] != b.rest[1]) return a.rest[1] < b.rest[1];
  if (a.rest[2] != b.rest[2]) return a.rest[2] < b.rest[2];
  return a.face < b.face;
}

// Sorts one bucket (faces sharing their smallest node): groups of one node set become consecutive.
void scan_bucket(std::vector<BucketEntry>& bucket, std::vector<char>& single, int& overfull) {
  const auto begin = bucket.begin(), end = bucket.end();
  if (end - begin > 32) {
    std::sort(begin, end, entry_less);
  } else {
    for (auto p = begin + 1; p < end; ++p)  // insertion sort: buckets hold ~a dozen faces
      for (auto q = p; q > begin && entry_less(*q, *(q - 1)); --q) std::swap(*q, *(q - 1));
  }
  for (auto i = begin; i < end;) {
    auto j = i + 1;
    while (j < end && same_rest(*j, *i)) ++j;
    if (j - i == 1) single[i->face] = 1;
    if (j - i > 2) ++overfull;
    i = j;
  }
}

FaceGroups group_faces(const HexMesh& mesh) {
  FaceGroups g;
  const int nh = mesh.hex_count();
  const size_t nf = static_cast<size_t>(nh) * 6;
  const int n = mesh.node_count();
  std::vector<char> single(nf, 0);
  std::vector<BucketEntry> bucket;
  bool ids_valid = true;
  for (const Hex& h : mesh.hexes)
    for (int v : h) ids_valid = ids_valid && v >= 0 && v < n;
  if (ids_valid) {
    // Buckets hold face indices only (4 bytes a face); each bucket's keys are rebuilt when it is
    // sorted. Memory traffic, not comparisons, is what this costs on big meshes.
    std::vector<int> start(static_cast<size_t>(n) + 1, 0);
    for (int h = 0; h < nh; ++h)
      for (int f = 0; f < 6; ++f) ++start[face_key(mesh.hexes[h], f).first + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<int> fill(start.begin(), start.end() - 1);
    std::vector<int> order(nf);
    for (int h = 0; h < nh; ++h)
      for (int f = 0; f < 6; ++f) order[fill[face_key(mesh.hexes[h], f).first]++] = h * 6 + f;
    for (int v = 0; v < n; ++v) {
      if (start[v + 1] == start[v]) continue;
      bucket.clear();
      for (int i = start[v]; i < start[v + 1]; ++i)
        bucket.push_back({face_key(mesh.hexes[order[i] / 6], order[i] % 6).rest, order[i]});
      scan_bucket(bucket, single, g.overfull);
    }
  } else {
    // Ids outside [0, node count) (a broken mesh): plain sort, same grouping.
    std::vector<std::pair<int, BucketEntry>> all(nf);
    for (int h = 0; h < nh; ++h)
      for (int f = 0; f < 6; ++f) {
        const FaceKey k = face_key(mesh.hexes[h], f);
        all[h * 6 + f] = {k.first, {k.rest, h * 6 + f}};
      }
    std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first < b.first : entry_less(a.second, b.second);
    });
    for (size_t i = 0; i < nf;) {
      size_t j = i + 1;
      while (j < nf && all[j].first == all[i].first) ++j;
      bucket.clear();
      for (size_t k = i; k < j; ++k) bucket.push_back(all[k].second);
      scan_bucket(bucket, single, g.overfull);
      i = j;
    }
  }
  for (size_t i = 0; i < nf; ++i)
    if (single[i]) g.boundary.push_back(static_cast<int>(i));
  return g;
}

std::vector<BoundaryQuad> quads_of(const HexMesh& mesh, const std::vector<int>& faces) {
  std::vector<BoundaryQuad> out(faces.size());
  for (size_t i = 0; i < faces.size(); ++i) {
    BoundaryQuad& q = out[i];
    q.hex = faces[i] / 6;
    q.face = faces[i] % 6;
    for (int k = 0; k < 4; ++k) q.nodes[k] = mesh.hexes[q.hex][kHexFaces[q.face][k]];
  }
  return out;
}

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

// Ordered by hex, then face (group_faces() lists faces by ascending index).
std::vector<BoundaryQuad> boundary_quads(const HexMesh& mesh) { return quads_of(mesh, group_faces(mesh).boundary); }

TopologyReport check_topology(const HexMesh& mesh) { return check_topology(mesh, nullptr); }

TopologyReport check_topology(const HexMesh& mesh, std::vector<BoundaryQuad>* quads_out) {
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
  const FaceGroups groups = group_faces(mesh);
  r.faces_in_more_than_two_hexes = groups.overfull;
  std::vector<BoundaryQuad> quads = quads_of(mesh, groups.boundary);
  r.boundary_quads = static_cast<int>(quads.size());

  // Edges: (min, max) with the count of boundary quads using them.
  // Packed into one integer (min in the high half) so the sort compares one word.
  std::vector<std::uint64_t> edges;
  edges.reserve(quads.size() * 4);
  for (const auto& q : quads)
    for (int k = 0; k < 4; ++k) {
      const int a = q.nodes[k], b = q.nodes[(k + 1) % 4];
      edges.push_back(static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::min(a, b))) << 32 |
                      static_cast<std::uint32_t>(std::max(a, b)));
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
  std::vector<char> used;
  for (int v = 0; v < n; ++v) {
    const int b = count[v], e = count[v + 1];
    if (b == e) continue;
    ++r.boundary_nodes;
    // Walk the link: a single cycle visits every link edge once, following prev -> next.
    bool ok = true;
    int visited = 1;
    int cur = link[b].second;
    used.assign(e - b, 0);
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
  if (quads_out) *quads_out = std::move(quads);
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
