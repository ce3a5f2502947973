#pragma once
// Procedural hex meshes for tests: an nx x ny x nz block of unit cells, optionally with cells removed.
#include <functional>

#include "src/hex_mesh.hpp"

namespace hf::test {

// Block [0,nx]x[0,ny]x[0,nz] scaled by h; keep(i,j,k) decides which cells exist (default: all).
inline HexMesh block_mesh(int nx, int ny, int nz, double h = 1.0,
                          const std::function<bool(int, int, int)>& keep = {}) {
  HexMesh m;
  auto id = [&](int i, int j, int k) { return (k * (ny + 1) + j) * (nx + 1) + i; };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.positions.emplace_back(i * h, j * h, k * h);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        if (keep && !keep(i, j, k)) continue;
        m.hexes.push_back({id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k), id(i, j, k + 1),
                           id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)});
      }
  // Drop unused nodes so counts are exact.
  std::vector<int> remap(m.positions.size(), -1);
  HexMesh out;
  for (auto& h : m.hexes)
    for (int& v : h) {
      if (remap[v] < 0) {
        remap[v] = static_cast<int>(out.positions.size());
        out.positions.push_back(m.positions[v]);
      }
      v = remap[v];
    }
  out.hexes = m.hexes;
  out.constraints.assign(out.positions.size(), {});
  out.layer.assign(out.hexes.size(), HexLayer::Primitive);
  return out;
}

}  // namespace hf::test
