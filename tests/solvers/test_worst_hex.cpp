// The worst-hex objective (solvers/worst_hex_residual.hpp, solvers/worst_hex.cpp): its residual is
// Verdict's frame scaled Jacobian, its derivatives match finite differences, and the phase raises
// the smallest scaled Jacobian of a pillowed and of a distorted block while every boundary node
// stays on its face, edge or corner of the box.
#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "solvers/smoothing.hpp"
#include "solvers/smoothing_detail.hpp"
#include "solvers/worst_hex_cost.hpp"
#include "solvers/worst_hex_residual.hpp"
#include "src/constraint_target.hpp"
#include "src/quality.hpp"
#include "support/smoothing_domain.hpp"

using namespace hf;

namespace {

HexCorners jittered_cube(unsigned seed, double amplitude) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  HexCorners x;
  for (int i = 0; i < 8; ++i) {
    x[i] = Vec3(((i + 1) / 2) % 2, (i / 2) % 2, i / 4);  // src/hex_mesh.hpp order
    for (int k = 0; k < 3; ++k) x[i][k] += u(rng);
  }
  return x;
}

double min_sj(const HexMesh& m) {
  double worst = 1.0;
  for (int h = 0; h < m.hex_count(); ++h) worst = std::min(worst, hex_scaled_jacobian(hex_corners(m, h)));
  return worst;
}

// Largest distance of a constrained node from its target, and whether every junction node is
// exactly at its corner and every curve / face node on the box surface.
double max_violation(const HexMesh& m, const Domain& d) {
  double worst = 0.0;
  for (int v = 0; v < m.node_count(); ++v)
    worst = std::max(worst, (m.positions[v] - constraint_target(d, m.positions[v], m.constraints[v])).norm());
  return worst;
}

// A 4^3 block on the box [0, 4]^3 with its nodes jittered, then the nodes near (1, 1, 1) pushed
// towards the corner; boundary nodes exactly on their targets (jitter_nodes keeps them on the box).
HexMesh distorted_block() {
  HexMesh m = test::smoothing_block(4, 4, 4);
  const test::SmoothingBoxDomain box({0, 0, 0}, {4, 4, 4});
  test::jitter_nodes(m, 0.12);
  for (int v = 0; v < m.node_count(); ++v)
    if ((m.positions[v] - Vec3(1, 1, 1)).norm() < 0.3) m.positions[v] += Vec3(-0.3, -0.25, -0.2);
  for (int v = 0; v < m.node_count(); ++v) m.positions[v] = constraint_target(box, m.positions[v], m.constraints[v]);
  return m;
}

}  // namespace

TEST(WorstHexResidual, IsVerdictsScaledJacobianOfEachFrame) {
  // With p = 2, tau = 1, mu = 1 the residual is 1 / sj of its frame: the smallest over the 8
  // corners and the centre is Verdict's hex scaled Jacobian.
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const HexCorners x = jittered_cube(seed, 0.25);
    double worst = std::numeric_limits<double>::infinity();
    for (int c = 0; c < 8; ++c) {
      const auto& nb = kCornerNeighbours[c];
      double r = 0.0;
      ASSERT_TRUE(worst_hex_corner_residual(x[c].data(), x[nb[0]].data(), x[nb[1]].data(), x[nb[2]].data(), 1.0, 1,
                                            1.0, &r));
      worst = std::min(worst, 1.0 / r);
    }
    const double* p[8];
    for (int i = 0; i < 8; ++i) p[i] = x[i].data();
    double r = 0.0;
    ASSERT_TRUE(worst_hex_centre_residual(p, 1.0, 1, 1.0, &r));
    worst = std::min(worst, 1.0 / r);
    EXPECT_NEAR(worst, hex_scaled_jacobian(x), 1e-12) << "seed " << seed;
  }
  // (tau / sj)^(p/2) * sqrt(mu), and a barrier: no value at a flat or inverted corner.
  const HexCorners x = jittered_cube(3, 0.2);
  const auto& nb = kCornerNeighbours[0];
  double r1 = 0.0, r4 = 0.0;
  worst_hex_corner_residual(x[0].data(), x[nb[0]].data(), x[nb[1]].data(), x[nb[2]].data(), 1.0, 1, 1.0, &r1);
  worst_hex_corner_residual(x[0].data(), x[nb[0]].data(), x[nb[1]].data(), x[nb[2]].data(), 0.5, 4, 3.0, &r4);
  EXPECT_NEAR(r4, 3.0 * std::pow(0.5 * r1, 4), 1e-12);
  const Vec3 o(0, 0, 0), a(1, 0, 0), b(0, 1, 0), flat(1, 1, 0), below(0, 0, -1);
  double r = 0.0;
  EXPECT_FALSE(worst_hex_corner_residual(o.data(), a.data(), b.data(), flat.data(), 1.0, 4, 1.0, &r));
  EXPECT_FALSE(worst_hex_corner_residual(o.data(), a.data(), b.data(), below.data(), 1.0, 4, 1.0, &r));
}

TEST(WorstHexResidual, DerivativesMatchFiniteDifferences) {
  // ceres::GradientChecker: the Jacobians Ceres gets (automatic differentiation of the templated
  // residual) against central finite differences of its double evaluation, for p = 8.
  const double tau = 0.3;
  ceres::NumericDiffOptions fd;
  fd.relative_step_size = 1e-7;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    HexCorners x = jittered_cube(seed, 0.3);
    {
      ceres::AutoDiffCostFunction<WorstHexCornerFunctor, 1, 3, 3, 3, 3> cost(new WorstHexCornerFunctor{&tau, 4, 1.5});
      ceres::GradientChecker checker(&cost, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), fd);
      const auto& nb = kCornerNeighbours[5];
      std::vector<const double*> params = {x[5].data(), x[nb[0]].data(), x[nb[1]].data(), x[nb[2]].data()};
      ceres::GradientChecker::ProbeResults results;
      EXPECT_TRUE(checker.Probe(params.data(), 1e-6, &results)) << results.error_log;
    }
    {
      ceres::AutoDiffCostFunction<WorstHexCentreFunctor, 1, 3, 3, 3, 3, 3, 3, 3, 3> cost(
          new WorstHexCentreFunctor{&tau, 4, 1.0});
      ceres::GradientChecker checker(&cost, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), fd);
      std::vector<const double*> params;
      for (int i = 0; i < 8; ++i) params.push_back(x[i].data());
      ceres::GradientChecker::ProbeResults results;
      EXPECT_TRUE(checker.Probe(params.data(), 1e-6, &results)) << results.error_log;
    }
  }
}

TEST(WorstHexResidual, HandWrittenDerivativesMatchAutomaticAndFiniteDifferences) {
  // The cost functions the phase uses (solvers/worst_hex_cost.hpp): the same residual as the
  // templated functor, Jacobians equal to automatic differentiation to rounding and to central
  // differences of the residual; a block held constant gets no Jacobian.
  double tau = 0.3;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    HexCorners x = jittered_cube(seed, 0.3);
    for (int half_p : {1, 4}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " p/2 " + std::to_string(half_p));
      const auto& nb = kCornerNeighbours[seed % 8];
      const double* corner[4] = {x[seed % 8].data(), x[nb[0]].data(), x[nb[1]].data(), x[nb[2]].data()};
      const double* centre[8];
      for (int i = 0; i < 8; ++i) centre[i] = x[i].data();
      WorstHexCornerCost corner_cost(&tau, half_p, 1.5);
      WorstHexCentreCost centre_cost(&tau, half_p, 1.0);
      ceres::AutoDiffCostFunction<WorstHexCornerFunctor, 1, 3, 3, 3, 3> corner_auto(
          new WorstHexCornerFunctor{&tau, half_p, 1.5});
      ceres::AutoDiffCostFunction<WorstHexCentreFunctor, 1, 3, 3, 3, 3, 3, 3, 3, 3> centre_auto(
          new WorstHexCentreFunctor{&tau, half_p, 1.0});
      for (int which = 0; which < 2; ++which) {
        ceres::CostFunction& hand = which == 0 ? static_cast<ceres::CostFunction&>(corner_cost) : centre_cost;
        ceres::CostFunction& automatic = which == 0 ? static_cast<ceres::CostFunction&>(corner_auto) : centre_auto;
        const double* const* params = which == 0 ? corner : centre;
        const int blocks = which == 0 ? 4 : 8;
        double jh[8][3], ja[8][3], rh = 0.0, ra = 0.0;
        double* jhp[8];
        double* jap[8];
        for (int b = 0; b < 8; ++b) {
          jhp[b] = jh[b];
          jap[b] = ja[b];
        }
        jhp[1] = nullptr;  // a constant block
        ASSERT_TRUE(hand.Evaluate(params, &rh, jhp));
        ASSERT_TRUE(automatic.Evaluate(params, &ra, jap));
        EXPECT_NEAR(rh, ra, 1e-12 * std::abs(ra));
        for (int b = 0; b < blocks; ++b) {
          if (b == 1) continue;
          for (int j = 0; j < 3; ++j) EXPECT_NEAR(jh[b][j], ja[b][j], 1e-9 * (1.0 + std::abs(ja[b][j]))) << b << " " << j;
        }
        // Central differences of the residual itself (step 1e-6: truncation ~1e-12 here).
        for (int b = 0; b < blocks; ++b)
          for (int j = 0; j < 3; ++j) {
            double moved[8][3];
            const double* p[8];
            for (int i = 0; i < blocks; ++i) {
              for (int k = 0; k < 3; ++k) moved[i][k] = params[i][k];
              p[i] = moved[i];
            }
            const double h = 1e-6;
            double rp = 0.0, rm = 0.0;
            moved[b][j] += h;
            ASSERT_TRUE(hand.Evaluate(p, &rp, nullptr));
            moved[b][j] -= 2.0 * h;
            ASSERT_TRUE(hand.Evaluate(p, &rm, nullptr));
            EXPECT_NEAR((rp - rm) / (2.0 * h), ja[b][j], 1e-6 * (1.0 + std::abs(ja[b][j]))) << b << " " << j;
          }
      }
    }
  }
  // The barrier holds: no value at a flat corner.
  const Vec3 o(0, 0, 0), a(1, 0, 0), b(0, 1, 0), flat(1, 1, 0);
  const double* flat_corner[4] = {o.data(), a.data(), b.data(), flat.data()};
  WorstHexCornerCost cost(&tau, 4, 1.0);
  double r = 0.0, j[4][3];
  double* jp[4] = {j[0], j[1], j[2], j[3]};
  EXPECT_FALSE(cost.Evaluate(flat_corner, &r, jp));
}

TEST(WorstHexPhase, RaisesTheWorstHexOfAPillowedBlockWithBoundaryNodesOnTheirTargets) {
  // A flat pillowed 3^3 block fitted to a box twice as long in x as the block's pillowed box
  // (faces, edges and corners constrained), smoothed without and with the phase: the Oddy optimum
  // trades the worst hex's angles for the pillow's aspect ratio, the phase lifts it.
  const test::SmoothingBoxDomain ball(Vec3::Constant(-1.0), Vec3(9.0, 4.0, 4.0));
  auto pillowed = [] { return test::pillowed_block(3); };
  SmoothingOptions off;
  off.worst_hex_rounds = 0;
  HexMesh before = pillowed();
  const SmoothingReport r0 = smooth_mesh(before, ball, off);
  ASSERT_TRUE(r0.converged) << r0.reason;
  const double sj0 = min_sj(before);

  HexMesh after = pillowed();
  SmoothingOptions on;
  on.worst_hex_rounds = 4;
  on.worst_hex_threshold = 1.0;  // every hex
  const SmoothingReport r1 = smooth_mesh(after, ball, on);
  ASSERT_TRUE(r1.converged) << r1.reason;
  EXPECT_GT(r1.worst_hex_rounds, 0);
  const double sj1 = min_sj(after);
  EXPECT_GT(sj1, sj0 + 0.02) << "without " << sj0 << ", with " << sj1;
  std::printf("pillowed block: min SJ %.4f without, %.4f with\n", sj0, sj1);
  // No edge collapses: scaled Jacobians do not see edge length, and the phase once slid nodes on
  // the box's edges onto its corners (the crank shaft: an edge of 4e-9 of a mean 2.5).
  auto shortest_edge = [](const HexMesh& m) {
    double shortest = 1e300;
    for (const Hex& h : m.hexes)
      for (const auto& e : kHexEdges) shortest = std::min(shortest, (m.positions[h[e[0]]] - m.positions[h[e[1]]]).norm());
    return shortest;
  };
  std::printf("pillowed block: shortest edge %.4g without, %.4g with\n", shortest_edge(before), shortest_edge(after));
  EXPECT_GT(shortest_edge(after), 0.4 * shortest_edge(before));  // without the floor: 7.5e-6 of 0.81
  EXPECT_NEAR(r1.min_scaled_jacobian, sj1, 1e-12);
  // Boundary nodes on their targets: corners exactly, edge and face nodes on the box, to the
  // constraint tolerance (snapped: exactly), interior nodes inside.
  const double tol = on.tolerance_relative * r1.mean_edge_length_world;
  EXPECT_LE(max_violation(after, ball), tol);
  for (int v = 0; v < after.node_count(); ++v) {
    const NodeConstraint c = after.constraints[v];
    if (c.role == NodeRole::Junction) {
      EXPECT_LT((after.positions[v] - ball.junction_position(c.id)).norm(), tol) << "node " << v;
    }
    if (c.role != NodeRole::Interior) {
      EXPECT_LT(std::abs(ball.signed_distance(after.positions[v])), tol) << "node " << v;
    } else {
      EXPECT_LT(ball.signed_distance(after.positions[v]), -0.05) << "node " << v;
    }
  }
}

TEST(WorstHexPhase, RaisesADistortedBlockAndKeepsItsBoundary) {
  // A block on the box with its nodes jittered, then one interior node pushed towards a corner:
  // the phase alone (on the mesh as it is, every node free) lifts the worst hex and moves no
  // boundary node off its face, edge or corner.
  HexMesh m = distorted_block();
  const test::SmoothingBoxDomain box({0, 0, 0}, {4, 4, 4});
  const double sj0 = min_sj(m);
  ASSERT_GT(sj0, 0.0);
  std::printf("distorted block: min SJ %.4f before\n", sj0);
  ASSERT_LT(sj0, 0.5);
  SmoothingOptions o;
  o.free_layers = -1;
  o.worst_hex_rounds = 4;
  o.worst_hex_threshold = 0.6;
  SmoothingReport report;
  report.steps.emplace_back();  // the phase reads nothing from them; smooth_mesh gives it a smoothed mesh
  smoothing_detail::worst_hex_phase(m, box, o, {}, o.penalty_xi0, report);
  EXPECT_GT(report.worst_hex_rounds, 0);
  EXPECT_GT(min_sj(m), sj0 + 0.1) << "before " << sj0;
  std::printf("distorted block: min SJ %.4f after\n", min_sj(m));
  EXPECT_EQ(report.inverted_hexes, 0);
  EXPECT_LE(max_violation(m, box), o.tolerance_relative);  // L = 1 here
}

TEST(WorstHexPhase, AWorstHexAboveTheThresholdIsTargetedWithinTheMarginWithoutStretchingHexes) {
  // The distorted block of the test above, with the threshold under its worst hex: no hex is below
  // it, so without a margin the phase does nothing; with one it lifts the worst hex, and may not
  // raise the largest edge ratio above 3 or by more than 5 % doing so.
  auto max_edge_ratio = [](const HexMesh& m) {
    double worst = 0.0;
    for (int h = 0; h < m.hex_count(); ++h) worst = std::max(worst, hex_edge_ratio(hex_corners(m, h)));
    return worst;
  };
  const test::SmoothingBoxDomain box({0, 0, 0}, {4, 4, 4});
  const HexMesh start = distorted_block();
  const double sj0 = min_sj(start), ratio0 = max_edge_ratio(start);
  ASSERT_GT(sj0, 0.15);
  SmoothingOptions o;
  o.free_layers = -1;
  o.worst_hex_rounds = 4;
  o.worst_hex_threshold = sj0 - 0.1;
  auto run = [&](double margin) {
    HexMesh m = distorted_block();
    o.worst_hex_margin = margin;
    SmoothingReport report;
    report.steps.emplace_back();
    smoothing_detail::worst_hex_phase(m, box, o, {}, o.penalty_xi0, report);
    EXPECT_EQ(report.inverted_hexes, 0);
    return std::make_pair(m, report.worst_hex_rounds);
  };
  const auto [none, rounds_none] = run(0.0);
  EXPECT_EQ(rounds_none, 0);
  EXPECT_EQ(none.positions, start.positions);
  const auto [lifted, rounds] = run(0.1);
  EXPECT_GT(rounds, 0);
  EXPECT_GT(min_sj(lifted), sj0 + 0.02) << "before " << sj0;
  EXPECT_LE(max_edge_ratio(lifted), std::max(1.05 * ratio0, 3.0) + 1e-12);
  EXPECT_LE(max_violation(lifted, box), o.tolerance_relative);
  std::printf("margin: min SJ %.4f -> %.4f, edge ratio %.3f -> %.3f\n", sj0, min_sj(lifted), ratio0,
              max_edge_ratio(lifted));
}

TEST(WorstHexEdgeFloor, IsZeroAboveTheFloorAndItsDerivativesMatchCentralDifferences) {
  const EdgeFloorCost cost(0.5, 2.0);
  const Vec3 a(0.1, 0.2, 0.3);
  double r = 1.0, ja[3], jb[3];
  double* j[2] = {ja, jb};
  for (const Vec3& b : {Vec3(0.9, 0.2, 0.3), Vec3(0.1, 0.2, 0.8)}) {  // 0.8 and exactly 0.5 apart
    const double* p[2] = {a.data(), b.data()};
    ASSERT_TRUE(cost.Evaluate(p, &r, j));
    EXPECT_EQ(r, 0.0);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(ja[k], 0.0);
      EXPECT_EQ(jb[k], 0.0);
    }
  }
  const Vec3 b(0.25, 0.1, 0.35);  // 0.187 apart: r = 2 (0.5 / 0.187 - 1)
  const double* p[2] = {a.data(), b.data()};
  ASSERT_TRUE(cost.Evaluate(p, &r, j));
  EXPECT_NEAR(r, 2.0 * (0.5 / (a - b).norm() - 1.0), 1e-14);
  for (int blk = 0; blk < 2; ++blk)
    for (int k = 0; k < 3; ++k) {
      Vec3 x[2] = {a, b};
      const double h = 1e-7;
      double rp = 0.0, rm = 0.0;
      x[blk][k] += h;
      const double* pp[2] = {x[0].data(), x[1].data()};
      ASSERT_TRUE(cost.Evaluate(pp, &rp, nullptr));
      x[blk][k] -= 2 * h;
      ASSERT_TRUE(cost.Evaluate(pp, &rm, nullptr));
      EXPECT_NEAR((rp - rm) / (2 * h), (blk == 0 ? ja : jb)[k], 1e-6) << blk << " " << k;
    }
  const double* same[2] = {a.data(), a.data()};
  EXPECT_FALSE(cost.Evaluate(same, &r, j));  // a collapsed edge has no value
}

namespace {

// The distorted block of RaisesADistortedBlockAndKeepsItsBoundary, with two bad spots far apart.
HexMesh block_with_two_bad_spots(const Domain& box) {
  HexMesh m = test::smoothing_block(8, 4, 4);
  test::jitter_nodes(m, 0.12);
  for (int v = 0; v < m.node_count(); ++v) {
    if ((m.positions[v] - Vec3(1, 1, 1)).norm() < 0.3) m.positions[v] += Vec3(-0.3, -0.25, -0.2);
    if ((m.positions[v] - Vec3(7, 3, 3)).norm() < 0.3) m.positions[v] += Vec3(0.3, 0.25, 0.2);
  }
  for (int v = 0; v < m.node_count(); ++v)
    m.positions[v] = constraint_target(box, m.positions[v], m.constraints[v]);
  return m;
}

}  // namespace

TEST(WorstHexPhase, SeparateBadSpotsAreSeparateProblemsAndNoEdgeCollapses) {
  // Two bad spots no hex joins: each is its own problem (the result is the same on 1 and 2
  // threads, bit for bit), both rise, and no edge ends shorter than the floor allows (the phase
  // once slid curve nodes onto junctions: scaled Jacobians do not see edge length).
  const test::SmoothingBoxDomain box({0, 0, 0}, {8, 4, 4});
  const HexMesh start = block_with_two_bad_spots(box);
  const double sj0 = min_sj(start);
  ASSERT_GT(sj0, 0.0);
  std::vector<HexMesh> results;
  for (int threads : {1, 2}) {
    HexMesh m = start;
    SmoothingOptions o;
    o.free_layers = -1;
    o.worst_hex_rounds = 4;
    o.worst_hex_threshold = 0.6;
    o.num_threads = threads;
    SmoothingReport report;
    report.steps.emplace_back();
    smoothing_detail::worst_hex_phase(m, box, o, {}, o.penalty_xi0, report);
    EXPECT_GT(report.worst_hex_rounds, 0);
    EXPECT_EQ(report.inverted_hexes, 0);
    results.push_back(m);
  }
  EXPECT_EQ(results[0].positions, results[1].positions);
  const HexMesh& m = results[0];
  EXPECT_GT(min_sj(m), sj0 + 0.1) << "before " << sj0;
  // Each spot rose: the worst hex of each half.
  for (int half = 0; half < 2; ++half) {
    double before = 1.0, after = 1.0;
    for (int h = 0; h < m.hex_count(); ++h) {
      if ((hex_corners(start, h)[0].x() < 4.0) != (half == 0)) continue;
      before = std::min(before, hex_scaled_jacobian(hex_corners(start, h)));
      after = std::min(after, hex_scaled_jacobian(hex_corners(m, h)));
    }
    EXPECT_GT(after, before + 0.05) << "half " << half;
  }
  double shortest = 1e300;
  for (const Hex& h : m.hexes)
    for (const auto& e : kHexEdges) {
      const double l0 = (start.positions[h[e[0]]] - start.positions[h[e[1]]]).norm();
      shortest = std::min(shortest, (m.positions[h[e[0]]] - m.positions[h[e[1]]]).norm() / l0);
    }
  std::printf("two bad spots: min SJ %.4f -> %.4f, shortest edge %.3f of its start\n", sj0, min_sj(m), shortest);
  EXPECT_GT(shortest, 0.4);
}
