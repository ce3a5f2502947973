// Refinement templates and the refined grid: conformity (each face in at most two hexes, boundary
// faces only on the box: no hanging node), positive scaled Jacobian and the exact total volume, for
// every template, every marking of a 2 x 2 x 2 block, and random multi-level refinements.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "src/common/errors.hpp"
#include "src/mesh_topology.hpp"
#include "src/quality.hpp"
#include "src/refinement.hpp"

namespace {

using namespace hf;

int popcount(int m) { return __builtin_popcount(static_cast<unsigned>(m)); }

bool is_allowed(int m) {
  if (m == 0 || m == 255 || popcount(m) == 1) return true;
  for (const auto& e : kHexEdges)
    if (m == (1 << e[0] | 1 << e[1])) return true;
  for (const auto& f : kHexFaces)
    if (m == (1 << f[0] | 1 << f[1] | 1 << f[2] | 1 << f[3])) return true;
  return false;
}

HexCorners corners_of(const std::array<std::array<int, 3>, 8>& h) {
  HexCorners x;
  for (int k = 0; k < 8; ++k) x[k] = Vec3(h[k][0], h[k][1], h[k][2]);
  return x;
}

// Faces by their sorted corner points; every face of a conforming hex set is in one or two hexes.
using FacePoints = std::array<std::array<int, 3>, 4>;
std::map<FacePoints, int> face_counts(const std::vector<std::array<std::array<int, 3>, 8>>& hexes) {
  std::map<FacePoints, int> faces;
  for (const auto& h : hexes)
    for (const auto& f : kHexFaces) {
      FacePoints p{h[f[0]], h[f[1]], h[f[2]], h[f[3]]};
      std::sort(p.begin(), p.end());
      ++faces[p];
    }
  return faces;
}

// The pattern a cell face shows for its four marks, as the set of its sub-quads.
bool on_plane(const FacePoints& f, int axis, int value) {
  for (const auto& p : f)
    if (p[axis] != value) return false;
  return true;
}

TEST(RefinementClosure, AllowedMarkingsAreFixedAndEveryOtherClosesToTheSmallestAllowedSuperset) {
  int allowed = 0;
  for (int m = 0; m < 256; ++m) {
    const int c = close_marking(m);
    EXPECT_EQ(c & m, m) << m;
    EXPECT_TRUE(is_allowed(c)) << m;
    if (is_allowed(m)) {
      EXPECT_EQ(c, m);
      ++allowed;
    }
    for (int a = 0; a < 256; ++a)
      if (is_allowed(a) && (a & m) == m) EXPECT_LE(popcount(c), popcount(a)) << m << " " << a;
  }
  EXPECT_EQ(allowed, 1 + 8 + 12 + 6 + 1);
  EXPECT_EQ(close_marking(1 | 4), 15);          // a face's diagonal: that face
  EXPECT_EQ(close_marking(1 | 64), 255);        // the body diagonal: the whole cell
  EXPECT_EQ(close_marking(1 | 2 | 4), 15);      // three of a face: the face
}

TEST(RefinementTemplates, EveryAllowedMarkingGivesValidHexesFillingTheCellExactly) {
  for (int m = 0; m < 256; ++m) {
    const auto t = refinement_template(m);
    if (!is_allowed(m)) {
      EXPECT_TRUE(t.empty()) << m;
      continue;
    }
    ASSERT_FALSE(t.empty()) << m;
    double volume = 0.0, min_sj = 1.0;
    for (const auto& h : t) {
      const HexCorners x = corners_of(h);
      volume += hex_volume(x);
      min_sj = std::min(min_sj, hex_scaled_jacobian(x));
      for (const auto& p : h)
        for (int a = 0; a < 3; ++a) {
          EXPECT_GE(p[a], 0);
          EXPECT_LE(p[a], 6);
        }
    }
    EXPECT_NEAR(volume, 216.0, 1e-9) << m;
    EXPECT_GT(min_sj, 0.3) << m;
    const size_t expected = m == 0 ? 1 : m == 255 ? 27 : popcount(m) == 1 ? 4 : popcount(m) == 2 ? 11 : 22;
    EXPECT_EQ(t.size(), expected) << m;
    // Interior faces in exactly two hexes, the others on the cell's boundary.
    for (const auto& [f, n] : face_counts(t)) {
      EXPECT_LE(n, 2) << m;
      if (n == 1) {
        bool boundary = false;
        for (int a = 0; a < 3; ++a) boundary = boundary || on_plane(f, a, 0) || on_plane(f, a, 6);
        EXPECT_TRUE(boundary) << "mask " << m << ": an unmatched face inside the cell";
      }
    }
    // Each cell face is cut as its own four marks say: 1, 3, 7 or 9 quads.
    for (int fi = 0; fi < 6; ++fi) {
      const auto& f = kHexFaces[fi];
      const int marks = (m >> f[0] & 1) + (m >> f[1] & 1) + (m >> f[2] & 1) + (m >> f[3] & 1);
      const int axis = fi < 2 ? 2 : (fi == 2 || fi == 4) ? 1 : 0;
      const int value = (fi == 1 || fi == 3 || fi == 4) ? 6 : 0;
      int quads = 0;
      for (const auto& [q, n] : face_counts(t))
        if (n == 1 && on_plane(q, axis, value)) ++quads;
      EXPECT_EQ(quads, marks == 0 ? 1 : marks == 1 ? 3 : marks == 2 ? 7 : 9) << "mask " << m << " face " << fi;
    }
  }
}

struct GridCheck {
  double volume = 0.0;
  double min_sj = 1.0;
  int faces_over_two = 0;
  int unmatched_inside = 0;  // a face in one hex that is not on the box: a hanging node
};

GridCheck check_grid(const RefinedGrid& g) {
  GridCheck c;
  for (int h = 0; h < g.mesh.hex_count(); ++h) {
    const HexCorners x = hex_corners(g.mesh, h);
    c.volume += hex_volume(x);
    c.min_sj = std::min(c.min_sj, hex_scaled_jacobian(x));
  }
  std::map<std::array<int, 4>, int> faces;
  for (const Hex& h : g.mesh.hexes)
    for (const auto& f : kHexFaces) {
      std::array<int, 4> q{h[f[0]], h[f[1]], h[f[2]], h[f[3]]};
      std::sort(q.begin(), q.end());
      ++faces[q];
    }
  const Vec3 lo = g.grid.origin;
  const Vec3 hi = lo + g.grid.cell_size_world * Vec3(g.grid.dims[0], g.grid.dims[1], g.grid.dims[2]);
  const double eps = 1e-9 * g.grid.cell_size_world;
  for (const auto& [q, n] : faces) {
    if (n > 2) ++c.faces_over_two;
    if (n != 1) continue;
    bool on_box = false;
    for (int a = 0; a < 3 && !on_box; ++a)
      for (double v : {lo[a], hi[a]}) {
        bool all = true;
        for (int k = 0; k < 4; ++k) all = all && std::abs(g.mesh.positions[q[k]][a] - v) < eps;
        on_box = on_box || all;
      }
    if (!on_box) ++c.unmatched_inside;
  }
  return c;
}

GridSpec unit_grid(int nx, int ny, int nz, double h = 1.0) {
  GridSpec g;
  g.origin = Vec3(-0.5, 0.25, 1.0);
  g.cell_size_world = h;
  g.dims = {nx, ny, nz};
  return g;
}

TEST(RefinedGrid, EveryMarkingOfATwoByTwoByTwoBlockIsConforming) {
  const GridSpec grid = unit_grid(2, 2, 2);
  RefinementOptions o;
  o.max_levels = 1;
  for (int cells = 0; cells < 256; ++cells) {
    const RefinedGrid g = refine_grid(grid, o, [&](int, const Vec3& lo, const Vec3&) {
      const int i = static_cast<int>(std::lround(lo.x() - grid.origin.x()));
      const int j = static_cast<int>(std::lround(lo.y() - grid.origin.y()));
      const int k = static_cast<int>(std::lround(lo.z() - grid.origin.z()));
      return (cells >> (i + 2 * j + 4 * k) & 1) != 0;
    });
    const GridCheck c = check_grid(g);
    EXPECT_NEAR(c.volume, 8.0, 1e-9) << cells;
    EXPECT_GT(c.min_sj, 0.3) << cells;
    EXPECT_EQ(c.faces_over_two, 0) << cells;
    EXPECT_EQ(c.unmatched_inside, 0) << cells;
    EXPECT_TRUE(check_topology(g.mesh).closed_manifold()) << cells;
    if (cells != 0) EXPECT_GE(g.report.refined_per_level.at(0), popcount(cells)) << cells;
  }
}

TEST(RefinedGrid, TheUnmarkedGridIsTheBoxGrid) {
  const RefinedGrid g = refine_grid(unit_grid(3, 4, 5), {}, [](int, const Vec3&, const Vec3&) { return false; });
  EXPECT_EQ(g.mesh.hex_count(), 60);
  EXPECT_EQ(g.mesh.node_count(), 4 * 5 * 6);
  EXPECT_EQ(g.levels_used, 1);
}

TEST(RefinedGrid, RandomMultiLevelRefinementsAreConformingGradedAndExact) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 12; ++trial) {
    const int n = 2 + trial % 3;
    const GridSpec grid = unit_grid(n, n + 1, n, 0.5);
    RefinementOptions o;
    o.max_levels = 1 + trial % 3;
    std::uniform_real_distribution<double> u(0.0, 1.0);
    // Refine around a few random points, deeper closer in.
    std::vector<Vec3> points;
    for (int p = 0; p < 2; ++p)
      points.push_back(grid.origin + 0.5 * Vec3(n * u(rng), (n + 1) * u(rng), n * u(rng)));
    const RefinedGrid g = refine_grid(grid, o, [&](int level, const Vec3& lo, const Vec3& hi) {
      for (const Vec3& p : points)
        if ((p.cwiseMax(lo).cwiseMin(hi) - p).norm() < 0.3 * (hi - lo).x() && u(rng) < 0.9) return level < 3;
      return false;
    });
    const GridCheck c = check_grid(g);
    const double box = 0.125 * n * (n + 1) * n;
    EXPECT_NEAR(c.volume, box, 1e-9 * box) << trial;
    EXPECT_GT(c.min_sj, 0.3) << trial;
    EXPECT_EQ(c.faces_over_two, 0) << trial;
    EXPECT_EQ(c.unmatched_inside, 0) << trial;
    EXPECT_TRUE(check_topology(g.mesh).closed_manifold()) << trial;
    // Graded: hexes sharing a node differ by at most one level.
    std::vector<int> lo_level(g.mesh.node_count(), 99), hi_level(g.mesh.node_count(), -1);
    for (int h = 0; h < g.mesh.hex_count(); ++h)
      for (int v : g.mesh.hexes[h]) {
        lo_level[v] = std::min<int>(lo_level[v], g.level[h]);
        hi_level[v] = std::max<int>(hi_level[v], g.level[h]);
      }
    for (int v = 0; v < g.mesh.node_count(); ++v) EXPECT_LE(hi_level[v] - lo_level[v], 1) << trial;
  }
}

TEST(RefinedGrid, RefiningAroundOnePointLeavesFarCellsCoarse) {
  const GridSpec grid = unit_grid(9, 9, 9);
  RefinementOptions o;
  o.max_levels = 2;
  const Vec3 p = grid.origin + Vec3(4.5, 4.5, 4.5);
  const RefinedGrid g = refine_grid(grid, o, [&](int, const Vec3& lo, const Vec3& hi) {
    return (p.cwiseMax(lo).cwiseMin(hi) - p).norm() < 1e-12;
  });
  ASSERT_EQ(g.levels_used, 3);
  // The corner cells of the grid are untouched level-0 cubes.
  int coarse_cubes = 0;
  for (int h = 0; h < g.mesh.hex_count(); ++h) coarse_cubes += g.level[h] == 0 && g.kind[h] == RefinedCellKind::Cube;
  EXPECT_GT(coarse_cubes, 9 * 9 * 9 - 5 * 5 * 5);
  EXPECT_LT(g.mesh.hex_count(), 3000);
  const GridCheck c = check_grid(g);
  EXPECT_NEAR(c.volume, 729.0, 1e-9);
  EXPECT_EQ(c.unmatched_inside, 0);
  EXPECT_GT(g.report.transitions_per_level[0], 0);
  EXPECT_GT(g.report.transitions_per_level[1], 0);
  EXPECT_GT(c.min_sj, 0.3);
  EXPECT_NEAR(g.report.min_scaled_jacobian, c.min_sj, 1e-12);
}

TEST(RefinedGrid, ABudgetDropsTheDeepestLevelsAndStaysConforming) {
  const GridSpec grid = unit_grid(6, 6, 6);
  RefinementOptions o;
  o.max_levels = 3;
  const Vec3 p = grid.origin + Vec3(3.1, 2.9, 3.05);
  auto near_p = [&](int, const Vec3& lo, const Vec3& hi) { return (p.cwiseMax(lo).cwiseMin(hi) - p).norm() < 0.5; };
  const RefinedGrid full = refine_grid(grid, o, near_p);
  ASSERT_EQ(full.levels_used, 4);
  EXPECT_FALSE(full.report.stopped_at_max_cells);
  o.max_cells = full.mesh.hex_count() / 3;
  const RefinedGrid capped = refine_grid(grid, o, near_p);
  EXPECT_TRUE(capped.report.stopped_at_max_cells);
  EXPECT_LT(capped.levels_used, full.levels_used);
  EXPECT_LE(capped.mesh.hex_count(), o.max_cells * 2);  // the estimate counts cubes, not template hexes
  const GridCheck c = check_grid(capped);
  EXPECT_EQ(c.unmatched_inside, 0);
  EXPECT_EQ(c.faces_over_two, 0);
  EXPECT_NEAR(c.volume, 216.0, 1e-9);
}

TEST(RefinedGrid, BadOptionsAreOptionErrors) {
  RefinementOptions o;
  o.max_levels = 7;
  EXPECT_THROW(refine_grid(unit_grid(2, 2, 2), o, [](int, const Vec3&, const Vec3&) { return false; }), OptionError);
  o.max_levels = 6;
  EXPECT_THROW(refine_grid(unit_grid(5000, 2, 2), o, [](int, const Vec3&, const Vec3&) { return false; }), OptionError);
}

}  // namespace
