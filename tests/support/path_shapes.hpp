#pragma once
// Procedural shapes for the characteristic-node tests: features smaller than a cell.
#include "geometry/surface_mesh.hpp"

namespace hf::test {

// The box [0,2] x [0,1] x [0,0.6] with a square pyramid on its top face: base centred at (1, 0.5),
// half-width a, apex a above the top face (45-degree faces: every pyramid edge is a crease). Its
// 8 curves are a*2 (base) and a*sqrt(3) (ridges) long; 13 junctions (8 box corners, 4 base
// corners, the apex), 10 patches. Outward, closed, the top face an annulus round the pyramid.
inline SurfaceMesh box_with_pyramid_bump(double a) {
  SurfaceMesh s;
  s.vertices = {{0, 0, 0},           {2, 0, 0},           {2, 1, 0},           {0, 1, 0},
                {0, 0, 0.6},         {2, 0, 0.6},         {2, 1, 0.6},         {0, 1, 0.6},
                {1 - a, 0.5 - a, 0.6}, {1 + a, 0.5 - a, 0.6}, {1 + a, 0.5 + a, 0.6}, {1 - a, 0.5 + a, 0.6},
                {1, 0.5, 0.6 + a}};
  auto b = [](int k) { return k % 4; };
  auto t = [](int k) { return 4 + k % 4; };
  auto i = [](int k) { return 8 + k % 4; };
  const int apex = 12;
  s.triangles = {{b(0), b(2), b(1)}, {b(0), b(3), b(2)}};
  for (int k = 0; k < 4; ++k) {
    s.triangles.push_back({b(k), b(k + 1), t(k + 1)});
    s.triangles.push_back({b(k), t(k + 1), t(k)});
    s.triangles.push_back({t(k), t(k + 1), i(k + 1)});
    s.triangles.push_back({t(k), i(k + 1), i(k)});
    s.triangles.push_back({i(k), i(k + 1), apex});
  }
  return s;
}

}  // namespace hf::test
