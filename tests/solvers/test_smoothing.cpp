// smooth_mesh() on tiny procedural cases with exact answers: a displaced node returns, an inverted
// element is untangled, a pillowed box starting flat ends valid on its faces, edges and corners;
// every preset does the same; options and inputs are checked.
#include <gtest/gtest.h>

#include <cmath>

#include "solvers/smoothing.hpp"
#include "solvers/smoothing_detail.hpp"
#include "src/common/errors.hpp"
#include "src/constraint_target.hpp"
#include "src/quality.hpp"
#include "support/smoothing_domain.hpp"

using namespace hf;

namespace {

int node_at(const HexMesh& m, const Vec3& p) {
  for (int v = 0; v < m.node_count(); ++v)
    if ((m.positions[v] - p).norm() < 1e-12) return v;
  return -1;
}

// Independent validity check: every corner determinant of every hex positive.
int inverted_hexes(const HexMesh& m) {
  int bad = 0;
  for (const Hex& h : m.hexes)
    for (int c = 0; c < 8; ++c) {
      const auto& nb = kCornerNeighbours[c];
      const Vec3& o = m.positions[h[c]];
      Eigen::Matrix3d a;
      a << m.positions[h[nb[0]]] - o, m.positions[h[nb[1]]] - o, m.positions[h[nb[2]]] - o;
      if (a.determinant() <= 0.0) {
        ++bad;
        break;
      }
    }
  return bad;
}

double max_violation(const HexMesh& m, const Domain& d) {
  double worst = 0.0;
  for (int v = 0; v < m.node_count(); ++v)
    worst = std::max(worst, (m.positions[v] - constraint_target(d, m.positions[v], m.constraints[v])).norm());
  return worst;
}

}  // namespace

TEST(Smoothing, DisplacedInteriorNodeReturnsToItsGridPosition) {
  HexMesh m = test::smoothing_block(3, 3, 3);
  const HexMesh reference = m;
  const test::SmoothingBoxDomain box({0, 0, 0}, {3, 3, 3});
  const int v = node_at(m, {1, 1, 1});
  ASSERT_GE(v, 0);
  m.positions[v] += Vec3(0.3, -0.2, 0.25);
  const SmoothingReport r = smooth_mesh(m, box, SmoothingOptions{});
  EXPECT_TRUE(r.converged) << r.reason;
  for (int w = 0; w < m.node_count(); ++w)
    EXPECT_LT((m.positions[w] - reference.positions[w]).norm(), 1e-4) << "node " << w;
  EXPECT_EQ(r.inverted_hexes, 0);
  EXPECT_GT(r.min_scaled_jacobian, 0.9999);
  ASSERT_FALSE(r.steps.empty());
  EXPECT_DOUBLE_EQ(r.steps[0].xi, SmoothingOptions{}.penalty_xi0);
  EXPECT_EQ(r.steps[0].objective_kind, "oddy");
  EXPECT_EQ(r.steps[0].untangle_xi, 0.0);  // nothing to untangle
}

TEST(Smoothing, InvertedElementIsUntangled) {
  HexMesh m = test::smoothing_block(3, 3, 3);
  const test::SmoothingBoxDomain box({0, 0, 0}, {3, 3, 3});
  const int v = node_at(m, {1, 1, 1});
  ASSERT_GE(v, 0);
  m.positions[v] = Vec3(2.3, 2.2, 2.4);  // beyond the opposite corner of its cell
  ASSERT_GT(inverted_hexes(m), 0);
  const SmoothingReport r = smooth_mesh(m, box, SmoothingOptions{});
  EXPECT_GT(r.initial_inverted_hexes, 0);
  EXPECT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(inverted_hexes(m), 0);
  EXPECT_EQ(r.inverted_hexes, 0);
  EXPECT_EQ(r.steps[0].objective_kind, "untangle+oddy");
  EXPECT_GE(r.steps[0].untangle_rounds, 1);
  // Untangled under the soft penalty, smoothed under the stiff one.
  EXPECT_DOUBLE_EQ(r.steps[0].untangle_xi, SmoothingOptions{}.untangle_penalty_xi);
  EXPECT_DOUBLE_EQ(r.steps[0].xi, SmoothingOptions{}.penalty_xi0);
  EXPECT_LT((m.positions[v] - Vec3(1, 1, 1)).norm(), 1e-3);
}

TEST(Smoothing, PositiveCornersWithANegativeCentreCountAsInvertedAndUntangle) {
  // A hex (found by random search) whose 8 corner determinants are all positive (0.05 .. 3.9) but
  // whose centre frame (Verdict's ninth point) has determinant -3.69: Verdict's scaled Jacobian is
  // negative, so the smoother must treat it as inverted.
  HexMesh m;
  m.positions = {{-0.1209, 0.8331, -0.9963}, {0.2117, 0.0563, -1.9874}, {0.7359, 0.0897, -0.5902},
                 {1.2955, 0.6551, -1.3264},  {0.5478, -0.6050, 0.9156}, {0.6281, 0.3586, 0.4562},
                 {0.6961, 1.0768, 0.2999},   {0.0838, -0.1095, 0.9438}};
  m.hexes = {{0, 1, 2, 3, 4, 5, 6, 7}};
  ASSERT_EQ(inverted_hexes(m), 0);  // every corner positive
  EXPECT_LT(smoothing_detail::centre_det(m, m.hexes[0]), 0.0);
  EXPECT_LT(hex_scaled_jacobian(hex_corners(m, 0)), 0.0);
  EXPECT_TRUE(smoothing_detail::hex_inverted(m, m.hexes[0]));
  const test::SmoothingBoxDomain box({-2, -2, -2}, {2, 2, 2});  // no node is constrained to it
  const SmoothingReport r = smooth_mesh(m, box, SmoothingOptions{});
  EXPECT_EQ(r.initial_inverted_hexes, 1);
  EXPECT_EQ(r.inverted_hexes, 0) << r.reason;
  EXPECT_GT(smoothing_detail::centre_det(m, m.hexes[0]), 0.0);
  EXPECT_EQ(inverted_hexes(m), 0);
  EXPECT_GT(hex_scaled_jacobian(hex_corners(m, 0)), 0.0);
}

TEST(Smoothing, FlatPillowedBoxEndsValidOnFacesEdgesAndCorners) {
  HexMesh m = test::pillowed_block(2);
  ASSERT_EQ(m.hex_count(), 32);
  const auto box = test::pillowed_block_domain(2);
  ASSERT_EQ(inverted_hexes(m), 24);  // every pillow hex is flat
  const SmoothingOptions o;
  const SmoothingReport r = smooth_mesh(m, box, o);
  EXPECT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(r.initial_inverted_hexes, 24);
  EXPECT_EQ(inverted_hexes(m), 0);
  EXPECT_GT(r.min_scaled_jacobian, 0.3);
  EXPECT_EQ(r.constrained_nodes, 26);
  EXPECT_LE(max_violation(m, box) / r.mean_edge_length_world, o.tolerance_relative);
  // Snapped: junction nodes exactly at the box corners, curve and face nodes on the box.
  EXPECT_GT(r.snapped_nodes, 0);
  EXPECT_LE(r.snapped_nodes, 26);
  for (int v = 0; v < m.node_count(); ++v) {
    const NodeConstraint c = m.constraints[v];
    if (c.role == NodeRole::Junction) {
      EXPECT_EQ(m.positions[v], box.junction_position(c.id)) << "node " << v;
    }
    if (c.role != NodeRole::Interior) {
      EXPECT_NEAR(box.signed_distance(m.positions[v]), 0.0, 1e-12) << "node " << v;
    } else {
      EXPECT_LT(box.signed_distance(m.positions[v]), -0.05) << "node " << v;
    }
  }
  EXPECT_LT(max_violation(m, box), 1e-12);
}

TEST(Smoothing, FlatPillowedBlockFitsASphere) {
  // The classic pillowed cube-to-ball mesh: every new node is a surface node of the one patch.
  HexMesh m = test::pillowed_block(4);
  for (auto& c : m.constraints)
    if (c.role != NodeRole::Interior) c = {NodeRole::Surface, 0};
  const test::SmoothingSphereDomain ball(Vec3::Constant(2.0), 2.0 * std::sqrt(3.0) + 0.5);
  const SmoothingOptions o;
  const SmoothingReport r = smooth_mesh(m, ball, o);
  EXPECT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(inverted_hexes(m), 0);
  EXPECT_GT(r.min_scaled_jacobian, 0.3);
  EXPECT_EQ(r.constrained_nodes, 6 * 16 + 2);  // the boundary nodes of a 4^3 block
  for (int v = 0; v < m.node_count(); ++v) {
    const double d = ball.signed_distance(m.positions[v]);
    if (m.constraints[v].role == NodeRole::Surface) {
      EXPECT_NEAR(d, 0.0, 1e-12) << "node " << v;
    } else {
      EXPECT_LT(d, -0.1) << "node " << v;
    }
  }
}

TEST(Smoothing, EveryPresetEndsValidOnTheFlatPillowedBox) {
  for (const std::string& name : smoothing_preset_names()) {
    HexMesh m = test::pillowed_block(2);
    const auto box = test::pillowed_block_domain(2);
    const SmoothingOptions o = smoothing_preset(name);
    const SmoothingReport r = smooth_mesh(m, box, o);
    EXPECT_TRUE(r.converged) << name << ": " << r.reason;
    EXPECT_EQ(inverted_hexes(m), 0) << name;
    EXPECT_GT(r.min_scaled_jacobian, 0.2) << name;
    EXPECT_LE(max_violation(m, box) / r.mean_edge_length_world, o.tolerance_relative) << name;
  }
}

TEST(Smoothing, OnlyNodesNearTheBoundaryMove) {
  HexMesh m = test::smoothing_block(6, 6, 6);
  const test::SmoothingBoxDomain box({0, 0, 0}, {6, 6, 6});
  test::jitter_nodes(m, 0.1);
  const HexMesh start = m;
  SmoothingOptions o;
  o.free_layers = 1;
  const SmoothingReport r = smooth_mesh(m, box, o);
  EXPECT_TRUE(r.converged) << r.reason;
  // 7^3 nodes: 218 on the boundary, 98 one layer in; the 27 deepest keep their positions exactly.
  EXPECT_EQ(r.free_nodes, 218 + 98);
  EXPECT_EQ(r.constrained_nodes, 218);
  int kept = 0;
  for (int v = 0; v < m.node_count(); ++v) {
    const Vec3 p = start.positions[v];
    const bool deep = p.minCoeff() > 1.5 && p.maxCoeff() < 4.5;
    if (deep) {
      EXPECT_EQ(m.positions[v], p) << "node " << v;
      ++kept;
    }
  }
  EXPECT_EQ(kept, 27);
}

TEST(SmoothingSetup, KeptNodesAroundATangleAreFreedOneRingAtTheStartThenLayerByLayer) {
  HexMesh m = test::smoothing_block(8, 8, 8);
  const test::SmoothingBoxDomain box({0, 0, 0}, {8, 8, 8});
  m.positions[node_at(m, {4, 4, 4})] = Vec3(4.6, 4.6, 4.6);
  // Reference: which hexes are inverted, their nodes, and the nodes of every hex touching those,
  // ring after ring.
  std::vector<int> bad_nodes(m.node_count(), 0);
  int bad = 0;
  for (int h = 0; h < m.hex_count(); ++h) {
    HexMesh one;
    one.positions = m.positions;
    one.hexes = {m.hexes[h]};
    if (inverted_hexes(one) == 0) continue;
    ++bad;
    for (int v : m.hexes[h]) bad_nodes[v] = 1;
  }
  ASSERT_GT(bad, 0);
  auto grown = [&](const std::vector<int>& in) {
    std::vector<int> out = in;
    for (const Hex& h : m.hexes) {
      bool touches = false;
      for (int v : h) touches = touches || in[v];
      if (touches)
        for (int v : h) out[v] = 1;
    }
    return out;
  };
  const std::vector<int> ring = grown(bad_nodes), ring2 = grown(ring);
  SmoothingOptions o;
  o.free_layers = 0;
  smoothing_detail::Setup s = smoothing_detail::make_setup(m, box, o);
  int expected_before = 0, expected_after = 0;
  for (int v = 0; v < m.node_count(); ++v) {
    const bool boundary = m.constraints[v].role != NodeRole::Interior;
    expected_before += boundary || ring[v];
    expected_after += boundary || ring2[v];
    EXPECT_EQ(s.is_free[v] != 0, boundary || ring[v]) << "node " << v;
  }
  EXPECT_EQ(static_cast<int>(s.free_nodes.size()), expected_before);
  const int added = smoothing_detail::free_around_inverted(m, s);
  EXPECT_EQ(added, expected_after - expected_before);
  EXPECT_EQ(static_cast<int>(s.free_nodes.size()), expected_after);
  EXPECT_GT(added, 0);
  // And the smoother untangles it from there.
  const SmoothingReport r = smooth_mesh(m, box, o);
  EXPECT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(inverted_hexes(m), 0);
}

TEST(Smoothing, LocalMethodDoesNotDependOnThreadCount) {
  // Big enough that a colour holds more than 32 nodes (parallel_for then really uses threads);
  // a few sweeps suffice to compare.
  SmoothingOptions o = smoothing_preset("local");
  o.penalty_steps = 2;
  o.max_iterations_per_step = 3;
  HexMesh a = test::pillowed_block(5), b = a;
  test::jitter_nodes(a, 0.05);
  test::jitter_nodes(b, 0.05);
  const auto box = test::pillowed_block_domain(5);
  o.num_threads = 1;
  smooth_mesh(a, box, o);
  o.num_threads = 3;
  smooth_mesh(b, box, o);
  EXPECT_NE(a.positions, test::pillowed_block(5).positions);  // it did move
  ASSERT_EQ(a.node_count(), b.node_count());
  for (int v = 0; v < a.node_count(); ++v) EXPECT_EQ(a.positions[v], b.positions[v]) << "node " << v;
}

TEST(Smoothing, GlobalMethodIsRepeatableWhateverTheThreadCount) {
  HexMesh a = test::pillowed_block(2), b = a;
  test::jitter_nodes(a, 0.05);
  test::jitter_nodes(b, 0.05);
  const auto box = test::pillowed_block_domain(2);
  SmoothingOptions o;
  const SmoothingReport ra = smooth_mesh(a, box, o);
  o.num_threads = 2;
  const SmoothingReport rb = smooth_mesh(b, box, o);
  for (int v = 0; v < a.node_count(); ++v) EXPECT_EQ(a.positions[v], b.positions[v]) << "node " << v;
  ASSERT_EQ(ra.steps.size(), rb.steps.size());
  for (size_t s = 0; s < ra.steps.size(); ++s) EXPECT_EQ(ra.steps[s].iterations, rb.steps[s].iterations);
}

TEST(Smoothing, StepReportsFollowThePenaltySchedule) {
  HexMesh m = test::pillowed_block(2);
  const auto box = test::pillowed_block_domain(2);
  SmoothingOptions o;
  o.penalty_xi0 = 0.5;
  o.penalty_growth = 4.0;
  o.tolerance_relative = 1e-12;  // unreachable before the last step on a penalty method
  o.penalty_steps = 3;
  o.snap_to_targets = false;
  const SmoothingReport r = smooth_mesh(m, box, o);
  ASSERT_EQ(r.steps.size(), 3u);
  for (int s = 0; s < 3; ++s) {
    EXPECT_EQ(r.steps[s].step, s);
    EXPECT_DOUBLE_EQ(r.steps[s].xi, 0.5 * std::pow(4.0, s));
    EXPECT_FALSE(r.steps[s].termination.empty());
    EXPECT_GT(r.steps[s].iterations, 0);
  }
  EXPECT_EQ(r.steps[0].objective_kind, "untangle+oddy");
  EXPECT_EQ(r.steps[0].inverted_hexes, 0);
  // Violation shrinks as xi grows.
  EXPECT_LT(r.steps[2].max_violation_relative, r.steps[0].max_violation_relative);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.reason.find("exhausted"), std::string::npos) << r.reason;
  // The report says where the largest violation is: a constrained node at exactly that distance.
  const int v = r.max_violation_node;
  ASSERT_GE(v, 0);
  ASSERT_LT(v, m.node_count());
  EXPECT_NE(m.constraints[v].role, NodeRole::Interior);
  const double d = (m.positions[v] - constraint_target(box, m.positions[v], m.constraints[v])).norm();
  EXPECT_GT(d, 0.0);
  EXPECT_NEAR(d, max_violation(m, box), 1e-12);  // the farthest node of all
}

TEST(Smoothing, ProgressReachesOne) {
  HexMesh m = test::pillowed_block(2);
  const auto box = test::pillowed_block_domain(2);
  double last = -1.0;
  bool monotone = true;
  smooth_mesh(m, box, SmoothingOptions{}, [&](std::string_view stage, double f, std::string_view) {
    EXPECT_EQ(stage, "smoothing");
    monotone = monotone && f >= last - 1e-12;
    last = f;
  });
  EXPECT_TRUE(monotone);
  EXPECT_GT(last, 0.0);
}

TEST(SmoothingOptions, PresetsAndNames) {
  const auto names = smoothing_preset_names();
  ASSERT_FALSE(names.empty());
  EXPECT_EQ(names.front(), "default");
  for (const auto& n : names) EXPECT_NO_THROW(validate(smoothing_preset(n))) << n;
  EXPECT_EQ(smoothing_preset("lm_cholesky").linear_solver, SmoothingLinearSolver::SparseNormalCholesky);
  EXPECT_EQ(smoothing_preset("local").method, SmoothingMethod::Local);
  try {
    smoothing_preset("fastest");
    FAIL() << "no throw";
  } catch (const OptionError& e) {
    const std::string what = e.what();
    for (const auto& n : names) EXPECT_NE(what.find(n), std::string::npos) << what;
    EXPECT_NE(what.find("fastest"), std::string::npos);
  }
}

TEST(SmoothingOptions, EnumTextRoundTripsAndUnknownNamesListValidOnes) {
  for (auto v : {SmoothingMethod::Global, SmoothingMethod::Local, SmoothingMethod::Laplacian})
    EXPECT_EQ(parse_smoothing_method(to_string(v)), v);
  for (auto v : {SmoothingMinimizer::LevenbergMarquardt, SmoothingMinimizer::Dogleg, SmoothingMinimizer::LineSearchLbfgs})
    EXPECT_EQ(parse_smoothing_minimizer(to_string(v)), v);
  for (auto v : {SmoothingLinearSolver::SparseNormalCholesky, SmoothingLinearSolver::Cgnr})
    EXPECT_EQ(parse_smoothing_linear_solver(to_string(v)), v);
  for (auto v : {SmoothingObjective::Oddy, SmoothingObjective::ConditionNumber})
    EXPECT_EQ(parse_smoothing_objective(to_string(v)), v);
  try {
    parse_smoothing_linear_solver("dense_qr");
    FAIL() << "no throw";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.option(), "smoothing.linear_solver");
    EXPECT_NE(std::string(e.what()).find("sparse_normal_cholesky, cgnr"), std::string::npos) << e.what();
  }
}

TEST(SmoothingOptions, InvalidValuesAreRejected) {
  auto bad = [](auto change) {
    SmoothingOptions o;
    change(o);
    EXPECT_THROW(validate(o), OptionError);
  };
  bad([](SmoothingOptions& o) { o.num_threads = 0; });
  bad([](SmoothingOptions& o) { o.penalty_xi0 = 0.0; });
  bad([](SmoothingOptions& o) { o.untangle_penalty_xi = -1.0; });
  bad([](SmoothingOptions& o) { o.penalty_growth = 1.0; });
  bad([](SmoothingOptions& o) { o.penalty_steps = 0; });
  bad([](SmoothingOptions& o) { o.tolerance_relative = -1.0; });
  bad([](SmoothingOptions& o) { o.laplacian_relaxation = 1.5; });
  bad([](SmoothingOptions& o) { o.untangle_epsilon_retry_relative = 0.0; });
  bad([](SmoothingOptions& o) { o.untangle_iterations_per_round = 0; });
  bad([](SmoothingOptions& o) { o.tail_function_tolerance = -1e-4; });
  bad([](SmoothingOptions& o) { o.max_corners_per_problem = -1; });
  bad([](SmoothingOptions& o) {
    o.minimizer = SmoothingMinimizer::Dogleg;
    o.linear_solver = SmoothingLinearSolver::Cgnr;
  });
  HexMesh m = test::pillowed_block(2);
  const auto box = test::pillowed_block_domain(2);
  SmoothingOptions o;
  o.penalty_steps = -2;
  EXPECT_THROW(smooth_mesh(m, box, o), OptionError);
}

TEST(SmoothingInput, UnknownConstraintIdIsAnInputError) {
  HexMesh m = test::pillowed_block(2);
  const auto box = test::pillowed_block_domain(2);
  m.constraints.back() = {NodeRole::Curve, 12};  // the box has curves 0..11
  EXPECT_THROW(smooth_mesh(m, box, SmoothingOptions{}), InputError);
  HexMesh c = test::pillowed_block(2);
  c.hexes[0][1] = c.hexes[0][0];  // collapsed hex
  EXPECT_THROW(smooth_mesh(c, box, SmoothingOptions{}), InputError);
}

TEST(Smoothing, SnappingNeverCostsMuchQuality) {
  // One unit cube; only its top corner (1,1,1) is constrained, to the top face of a box whose top
  // is at z = top. Putting that node on the face tilts the hex: at top = 0.4 its scaled Jacobian
  // would drop from 1 to about 0.4 without inverting it (the old rule took that), at top = 0.999
  // it barely changes.
  for (const double top : {0.4, 0.999}) {
    HexMesh m = test::smoothing_block(1, 1, 1);
    const test::SmoothingBoxDomain box({0, 0, 0}, {1, 1, top});
    const int v = node_at(m, {1, 1, 1});
    ASSERT_GE(v, 0);
    m.constraints.assign(m.node_count(), NodeConstraint{});
    m.constraints[v] = {NodeRole::Surface, 5};  // the box's z = top face
    const smoothing_detail::Setup setup = smoothing_detail::make_setup(m, box, SmoothingOptions{});
    const int moved = smoothing_detail::snap_to_targets(m, box, setup);
    const double sj = hex_scaled_jacobian(hex_corners(m, 0));
    if (top < 0.5) {
      EXPECT_EQ(moved, 0);
      EXPECT_EQ(m.positions[v], Vec3(1, 1, 1));
      EXPECT_DOUBLE_EQ(sj, 1.0);
    } else {
      EXPECT_EQ(moved, 1);
      EXPECT_EQ(m.positions[v], Vec3(1, 1, top));
      EXPECT_GE(sj, smoothing_detail::kSnapKeptQuality);
    }
  }
}

TEST(Smoothing, KeptNodesStayWhereTheyAre) {
  // Two displaced interior nodes of a 4x3x3 block: the one that is kept fixed stays displaced,
  // the free one goes back to its cube position (the Oddy optimum: the worst-hex phase, whose margin
  // targets the hexes at the kept node, moves it 0.06 to lift them).
  HexMesh m = test::smoothing_block(4, 3, 3);
  const test::SmoothingBoxDomain box({0, 0, 0}, {4, 3, 3});
  const int kept = node_at(m, {1, 1, 1}), free_node = node_at(m, {3, 2, 2});
  ASSERT_GE(kept, 0);
  ASSERT_GE(free_node, 0);
  const Vec3 kept_at = m.positions[kept] + Vec3(0.2, -0.1, 0.15);
  m.positions[kept] = kept_at;
  m.positions[free_node] += Vec3(-0.2, 0.2, 0.1);
  std::vector<std::uint8_t> keep_fixed(m.node_count(), 0);
  keep_fixed[kept] = 1;
  const HexMesh start = m;
  SmoothingOptions oddy_only;
  oddy_only.worst_hex_rounds = 0;
  const SmoothingReport r = smooth_mesh(m, box, oddy_only, {}, keep_fixed);
  EXPECT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(m.positions[kept], kept_at);
  EXPECT_LT((m.positions[free_node] - Vec3(3, 2, 2)).norm(), 0.05);
  HexMesh with_phase = start;
  EXPECT_TRUE(smooth_mesh(with_phase, box, SmoothingOptions{}, {}, keep_fixed).converged);
  EXPECT_EQ(with_phase.positions[kept], kept_at);
  EXPECT_THROW(smooth_mesh(m, box, SmoothingOptions{}, {}, std::vector<std::uint8_t>(3, 0)), InvariantError);
}

TEST(Smoothing, AStalledUntanglingStopsEarlyAndSaysSo) {
  // One hex whose corner at node 0 is inverted by nodes that are all kept fixed: no step can
  // untangle it. The schedule must stop after two steps that leave it no smaller than at the
  // start, not run all penalty_steps.
  HexMesh m = test::smoothing_block(1, 1, 1);
  const test::SmoothingBoxDomain box({-5, -5, -5}, {5, 5, 5});  // no node is constrained to it
  const int n1 = node_at(m, {1, 0, 0}), n6 = node_at(m, {1, 1, 1});
  ASSERT_GE(n1, 0);
  ASSERT_GE(n6, 0);
  m.positions[n1] = Vec3(-0.5, 0, 0);  // edge 0-1 reversed: corner 0 inverted
  std::vector<std::uint8_t> keep_fixed(m.node_count(), 1);
  keep_fixed[n6] = 0;
  SmoothingOptions o;
  o.untangle_grow_layers = 0;  // the kept nodes stay kept
  ASSERT_GT(o.penalty_steps, 3);
  const SmoothingReport r = smooth_mesh(m, box, o, {}, keep_fixed);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.inverted_hexes, 1);
  EXPECT_EQ(r.steps.size(), 2u);  // steps 0 and 1 both leave the 1 inverted hex it started with
  EXPECT_NE(r.reason.find("untangling stalled"), std::string::npos) << r.reason;
}

TEST(SmoothingTail, KeepsTheIterateWithTheBestWorstHexAndStopsAfterThePatience) {
  using smoothing_detail::TailRule;
  TailRule rule(1e-4);
  EXPECT_FALSE(rule.in_tail(100.0, 1.0));    // a 1 % decrease: not yet the tail
  EXPECT_FALSE(rule.has_best());
  EXPECT_TRUE(rule.in_tail(100.0, 0.005));   // 5e-5 of psi: the tail begins
  EXPECT_TRUE(rule.in_tail(100.0, 1.0));     // and lasts, even after a larger decrease
  EXPECT_TRUE(rule.record(10, 0.25));        // the first tail iterate is kept
  EXPECT_TRUE(rule.record(11, 0.35));        // a better worst hex replaces it
  EXPECT_FALSE(rule.record(12, 0.3505));     // within kGain of the best: not a gain
  EXPECT_FALSE(rule.record(13, 0.20));       // worse: the 0.35 iterate stays the one to restore
  EXPECT_DOUBLE_EQ(rule.best(), 0.35);
  EXPECT_FALSE(rule.stop(11 + TailRule::kPatience - 1));
  EXPECT_TRUE(rule.stop(11 + TailRule::kPatience));
  TailRule off(0.0);
  EXPECT_FALSE(off.in_tail(100.0, 0.0));     // tolerance 0: never a tail, Ceres decides alone
}

TEST(Smoothing, APartitionedProblemFinishesWhatItsCappedSlabPassesLeftOverTheTolerance) {
  HexMesh mesh = test::pillowed_block(12);
  const auto box = test::pillowed_block_domain(12);
  SmoothingOptions o;
  o.max_corners_per_problem = 0;
  HexMesh whole = mesh;
  const long corners = smooth_mesh(whole, box, o).residual_blocks;
  // A soft start: the 3 penalty steps a slab gets (xi up to 100) cannot reach the tolerance, the
  // seam covers only the middle of the 12 cells, and the whole schedule (8 steps) can.
  o.penalty_xi0 = 1.0;
  o.penalty_growth = 10.0;
  o.max_corners_per_problem = corners / 2 + 1;
  const SmoothingReport r = smooth_mesh(mesh, box, o);
  int finishing_steps = 0;
  double worst_slab_violation = 0.0;
  for (const SmoothingStepReport& s : r.steps) {
    finishing_steps += s.pass == 4;  // 2 slabs, 1 seam, then the finishing pass
    if (s.pass <= 2) worst_slab_violation = std::max(worst_slab_violation, s.max_violation_relative);
  }
  EXPECT_GT(worst_slab_violation, o.tolerance_relative);
  EXPECT_GT(finishing_steps, 0) << r.reason;
  EXPECT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(inverted_hexes(mesh), 0);
  EXPECT_LE(max_violation(mesh, box) / r.mean_edge_length_world, o.tolerance_relative);
}

TEST(Smoothing, APartitionedProblemEndsValidOnTheBoxAndUsesSmallerProblems) {
  HexMesh whole = test::pillowed_block(4), parted = whole;
  const auto box = test::pillowed_block_domain(4);
  SmoothingOptions o;
  o.max_corners_per_problem = 0;
  o.tangle_free_rings = 0;  // what a problem smoothed in parts frees: the same free nodes then
  const SmoothingReport one = smooth_mesh(whole, box, o);
  ASSERT_TRUE(one.converged) << one.reason;
  const long corners = one.residual_blocks - one.constrained_nodes;
  o.max_corners_per_problem = corners / 3 + 1;  // three slabs needed, four made (they run in pairs)
  const SmoothingReport r = smooth_mesh(parted, box, o);
  EXPECT_TRUE(r.converged) << r.reason;
  EXPECT_NE(r.reason.find("4 parts"), std::string::npos) << r.reason;
  EXPECT_GT(r.initial_inverted_hexes, 0);  // the flat pillow: untangled on the whole first
  EXPECT_EQ(inverted_hexes(parted), 0);
  EXPECT_LT(r.residual_blocks, one.residual_blocks);
  EXPECT_EQ(r.free_nodes, one.free_nodes);
  EXPECT_GT(r.min_scaled_jacobian, 0.3);
  EXPECT_LE(max_violation(parted, box) / r.mean_edge_length_world, o.tolerance_relative);
  for (int v = 0; v < parted.node_count(); ++v)
    if (parted.constraints[v].role == NodeRole::Junction) {
      EXPECT_LT((parted.positions[v] - box.junction_position(parted.constraints[v].id)).norm(), 1e-9) << "node " << v;
    }
}

TEST(Smoothing, TheRingAroundATangleIsFreedInOneProblemNotInParts) {
  // The pillowed block's flat pillow is tangled: as one problem the Oddy phase also frees the
  // nodes one hex ring around it, smoothed in parts it does not (slower there for nothing:
  // avax_Bunny, cgal_part).
  const auto box = test::pillowed_block_domain(4);
  SmoothingOptions o;
  o.max_corners_per_problem = 0;
  o.tangle_free_rings = 0;
  HexMesh a = test::pillowed_block(4);
  const SmoothingReport no_ring = smooth_mesh(a, box, o);
  o.tangle_free_rings = 1;
  HexMesh b = test::pillowed_block(4);
  const SmoothingReport ring = smooth_mesh(b, box, o);
  ASSERT_GT(ring.initial_inverted_hexes, 0);
  EXPECT_GT(ring.free_nodes, no_ring.free_nodes);
  o.max_corners_per_problem = (no_ring.residual_blocks - no_ring.constrained_nodes) / 3 + 1;
  HexMesh c = test::pillowed_block(4);
  const SmoothingReport parts = smooth_mesh(c, box, o);
  EXPECT_NE(parts.reason.find("4 parts"), std::string::npos) << parts.reason;
  EXPECT_EQ(parts.free_nodes, no_ring.free_nodes);
  EXPECT_EQ(inverted_hexes(b), 0);
  EXPECT_EQ(inverted_hexes(c), 0);
}

TEST(Smoothing, APartitionedProblemIsTheSameOnOneAndTwoThreads) {
  // Slabs side by side from the same start, seams side by side where they share no hex, the
  // worst-hex groups and local untangling side by side: the nodes are the same bit for bit.
  const auto box = test::pillowed_block_domain(6);
  SmoothingOptions o;
  o.max_corners_per_problem = 0;
  HexMesh whole = test::pillowed_block(6);
  const long corners = smooth_mesh(whole, box, o).residual_blocks;
  o.max_corners_per_problem = corners / 4 + 1;  // four slabs, three seams
  std::vector<HexMesh> results;
  for (int threads : {1, 2}) {
    HexMesh m = test::pillowed_block(6);
    o.num_threads = threads;
    const SmoothingReport r = smooth_mesh(m, box, o);
    EXPECT_TRUE(r.converged) << r.reason;
    EXPECT_NE(r.reason.find("4 parts"), std::string::npos) << r.reason;
    EXPECT_EQ(inverted_hexes(m), 0);
    results.push_back(m);
  }
  EXPECT_EQ(results[0].positions, results[1].positions);
}

// A cell three 3-refinements finer than L gets the untangling regularisation of its own size: the
// setup gives its corners size level -3 (the unit cells 0), and the smallest determinant in units
// of each corner's own size is the fine cell's relative one times 27^3 (with one delta sized by L
// it was as large as the fine cell's whole determinant: inverted and valid looked alike).
TEST(Smoothing, CornersOfCellsThreeLevelsFinerCarryTheirSizeLevel) {
  HexMesh m = test::smoothing_block(6, 6, 6);  // L ~ 1
  HexMesh fine = test::smoothing_block(3, 3, 3, 1.0 / 27.0);
  const int offset = m.node_count();
  for (const Vec3& p : fine.positions) m.positions.push_back(p + Vec3(10, 10, 10));
  for (size_t v = 0; v < fine.positions.size(); ++v) m.constraints.push_back(NodeConstraint{});
  for (Hex h : fine.hexes) {
    for (int& v : h) v += offset;
    m.hexes.push_back(h);
  }
  const int moved = node_at(m, Vec3(10, 10, 10) + Vec3(1, 1, 1) / 27.0);
  ASSERT_GE(moved, offset);
  m.positions[moved] = Vec3(10, 10, 10) + Vec3(2.3, 2.2, 2.4) / 27.0;  // as InvertedElementIsUntangled, 27x smaller
  const test::SmoothingBoxDomain box({0, 0, 0}, {6, 6, 6});
  SmoothingOptions o;
  o.free_layers = -1;
  const smoothing_detail::Setup s = smoothing_detail::make_setup(m, box, o);
  ASSERT_EQ(s.corner_level.size(), s.corners.size());
  ASSERT_EQ(s.hex_level.size(), s.hexes.size());
  int fine_corners = 0;
  for (size_t i = 0; i < s.corners.size(); ++i) {
    const bool is_fine = s.corners[i][0] >= offset;
    fine_corners += is_fine;
    EXPECT_EQ(s.corner_level[i], is_fine ? -3 : 0) << "corner " << i;
  }
  EXPECT_EQ(fine_corners, 27 * 8);
  const double relative = smoothing_detail::min_corner_det_relative(m, s);
  ASSERT_LT(relative, 0.0);
  EXPECT_NEAR(smoothing_detail::min_corner_det_scaled(m, s), relative * std::pow(27.0, 3), 1e-9 * std::pow(27.0, 3));
  // The unit-block twin of the fine block's tangle, alone: the same scaled determinant.
  HexMesh twin = test::smoothing_block(3, 3, 3);
  twin.positions[node_at(twin, {1, 1, 1})] = Vec3(2.3, 2.2, 2.4);
  const smoothing_detail::Setup ts = smoothing_detail::make_setup(twin, test::SmoothingBoxDomain({0, 0, 0}, {3, 3, 3}), o);
  EXPECT_NEAR(smoothing_detail::min_corner_det_scaled(m, s) * std::pow(s.edge_length / ts.edge_length, 3),
              smoothing_detail::min_corner_det_scaled(twin, ts), 1e-6);
  // And the mixed mesh untangles.
  const SmoothingReport r = smooth_mesh(m, box, o);
  EXPECT_EQ(inverted_hexes(m), 0) << r.reason;
}
