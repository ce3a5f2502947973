// The corner residuals against independent computations (Eigen matrices, Verdict via
// src/quality.hpp, hand values) and their derivatives against ceres::GradientChecker.
#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/sized_cost_function.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "solvers/oddy_residual.hpp"
#include "solvers/smoothing_detail.hpp"
#include "src/quality.hpp"
#include "support/grid_mesh.hpp"
#include "support/smoothing_domain.hpp"

using namespace hf;

namespace {

// Independent reference: Verdict's corner Oddy from the matrix A = [e1 e2 e3].
double reference_oddy(const Vec3& c, const Vec3& a, const Vec3& b, const Vec3& d) {
  Eigen::Matrix3d A;
  A.col(0) = a - c;
  A.col(1) = b - c;
  A.col(2) = d - c;
  const Eigen::Matrix3d G = A.transpose() * A;
  return (G.squaredNorm() - G.trace() * G.trace() / 3.0) / std::pow(A.determinant(), 4.0 / 3.0);
}

double residual_oddy(const Vec3& c, const Vec3& a, const Vec3& b, const Vec3& d) {
  double r[kOddyResiduals];
  EXPECT_TRUE(oddy_corner_residual(c.data(), a.data(), b.data(), d.data(), r));
  double s = 0.0;
  for (double v : r) s += v * v;
  return s;
}

HexCorners jittered_cube(unsigned seed, double amplitude) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  const HexMesh m = test::block_mesh(1, 1, 1);
  HexCorners x;
  for (int i = 0; i < 8; ++i) {
    const double dx = u(rng), dy = u(rng), dz = u(rng);
    x[i] = m.positions[m.hexes[0][i]] + Vec3(dx, dy, dz);
  }
  return x;
}

// The nine Verdict frames of a hex: eight corners, then the centre (origin 0, axes c1..c3).
std::array<std::array<Vec3, 4>, 9> frames(const HexCorners& x) {
  std::array<std::array<Vec3, 4>, 9> f;
  for (int c = 0; c < 8; ++c) {
    const auto& nb = kCornerNeighbours[c];
    f[c] = {x[c], x[nb[0]], x[nb[1]], x[nb[2]]};
  }
  const Vec3 c1 = (x[1] - x[0]) + (x[2] - x[3]) + (x[5] - x[4]) + (x[6] - x[7]);
  const Vec3 c2 = (x[2] - x[0]) + (x[3] - x[1]) + (x[6] - x[4]) + (x[7] - x[5]);
  const Vec3 c3 = (x[4] - x[0]) + (x[5] - x[1]) + (x[6] - x[2]) + (x[7] - x[3]);
  f[8] = {Vec3::Zero(), c1, c2, c3};
  return f;
}

}  // namespace

TEST(OddyResidual, ZeroOnEveryUnitCubeCorner) {
  const HexMesh m = test::block_mesh(1, 1, 1);
  const Hex& h = m.hexes[0];
  for (int c = 0; c < 8; ++c) {
    const auto& nb = kCornerNeighbours[c];
    double r[kOddyResiduals];
    ASSERT_TRUE(oddy_corner_residual(m.positions[h[c]].data(), m.positions[h[nb[0]]].data(),
                                     m.positions[h[nb[1]]].data(), m.positions[h[nb[2]]].data(), r));
    for (double v : r) EXPECT_EQ(v, 0.0) << "corner " << c;
  }
}

TEST(OddyResidual, HandValueOfAStretchedCorner) {
  // e = (2,0,0), (0,1,0), (0,0,1): G = diag(4,1,1), |G|^2 = 18, tr^2/3 = 12, det = 2.
  const double expected = 6.0 / std::pow(2.0, 4.0 / 3.0);
  EXPECT_NEAR(residual_oddy({0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {0, 0, 1}), expected, 1e-14);
  // Scale invariance: the same corner ten times bigger.
  EXPECT_NEAR(residual_oddy({0, 0, 0}, {20, 0, 0}, {0, 10, 0}, {0, 0, 10}), expected, 1e-12);
}

TEST(OddyResidual, SquaredNormEqualsIndependentCornerOddy) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const HexCorners x = jittered_cube(seed, 0.2);
    for (const auto& f : frames(x)) {
      const double ref = reference_oddy(f[0], f[1], f[2], f[3]);
      EXPECT_NEAR(residual_oddy(f[0], f[1], f[2], f[3]), ref, 1e-12 * std::max(1.0, ref)) << "seed " << seed;
    }
  }
}

TEST(OddyResidual, MaxOverNineFramesIsVerdictHexOddy) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const HexCorners x = jittered_cube(seed, 0.25);
    double worst = 0.0;
    for (const auto& f : frames(x)) worst = std::max(worst, residual_oddy(f[0], f[1], f[2], f[3]));
    EXPECT_NEAR(worst, hex_oddy(x), 1e-12 * std::max(1.0, worst)) << "seed " << seed;
  }
}

TEST(OddyResidual, PureMetricFailsOnFlatAndInvertedCorners) {
  double r[kOddyResiduals];
  const Vec3 o(0, 0, 0), a(1, 0, 0), b(0, 1, 0), flat(0, 0, 0), below(0, 0, -1);
  EXPECT_FALSE(oddy_corner_residual(o.data(), a.data(), b.data(), flat.data(), r));
  EXPECT_FALSE(oddy_corner_residual(o.data(), a.data(), b.data(), below.data(), r));
  EXPECT_FALSE(condition_corner_residual(o.data(), a.data(), b.data(), below.data(), r));
}

namespace {
double untangle_eta(const Vec3& c, const Vec3& a, const Vec3& b, const Vec3& d, double delta) {
  double r[kUntangleResiduals];
  EXPECT_TRUE(untangle_corner_residual(c.data(), a.data(), b.data(), d.data(), delta, r));
  return r[0] * r[0];
}
}  // namespace

TEST(UntangleResidual, FiniteThroughInversionWorseTheMoreInvertedAndMeanRatioWhenValid) {
  const double delta = 1e-3;
  const Vec3 o(0, 0, 0), a(1, 0, 0), b(0, 1, 0);
  // Flat corner e3 = 0: |A|^2 = 2, h(0) = delta.
  EXPECT_NEAR(untangle_eta(o, a, b, {0, 0, 0}, delta), 2.0 / (3.0 * std::cbrt(delta * delta)), 1e-9);
  // A mirrored cube corner (Oddy numerator 0 there) is far worse than a flat one ...
  const double mirrored = untangle_eta(o, a, b, {0, 0, -1}, delta);
  const double mild = untangle_eta(o, a, b, {0, 0, -0.1}, delta);
  EXPECT_TRUE(std::isfinite(mirrored));
  EXPECT_GT(mirrored, mild);
  EXPECT_GT(mild, untangle_eta(o, a, b, {0, 0, 0}, delta));
  // ... and a valid unit cube corner has the mean ratio 1 (h(1) = 1 + O(delta^2)).
  EXPECT_NEAR(untangle_eta(o, a, b, {0, 0, 1}, delta), 1.0, 1e-5);
  // Stretched corner (2,0,0),(0,1,0),(0,0,1): |A|^2 = 6, det = 2.
  EXPECT_NEAR(untangle_eta(o, {2, 0, 0}, b, {0, 0, 1}, delta), 6.0 / (3.0 * std::cbrt(4.0)), 1e-5);
}

TEST(ConditionResidual, ZeroOnUnitCubeAndMaxOverCornersIsVerdictHexCondition) {
  double r[1];
  ASSERT_TRUE(condition_corner_residual(Vec3(0, 0, 0).data(), Vec3(1, 0, 0).data(), Vec3(0, 1, 0).data(),
                                        Vec3(0, 0, 1).data(), r));
  EXPECT_NEAR(r[0], 0.0, 1e-15);
  // Hand value: e = (2,0,0),(0,1,0),(0,0,1): |A|^2 = 6, |adj A|^2 = 1 + 4 + 4 = 9, det 2:
  // kappa = sqrt(54) / 6.
  ASSERT_TRUE(condition_corner_residual(Vec3(0, 0, 0).data(), Vec3(2, 0, 0).data(), Vec3(0, 1, 0).data(),
                                        Vec3(0, 0, 1).data(), r));
  EXPECT_NEAR(r[0] + 1.0, std::sqrt(54.0) / 6.0, 1e-14);
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const HexCorners x = jittered_cube(seed, 0.25);
    const auto f = frames(x);
    double worst = 0.0;
    for (int c = 0; c < 8; ++c) {
      ASSERT_TRUE(condition_corner_residual(f[c][0].data(), f[c][1].data(), f[c][2].data(), f[c][3].data(), r));
      worst = std::max(worst, r[0] + 1.0);
    }
    EXPECT_NEAR(worst, hex_condition(x), 1e-12 * worst) << "seed " << seed;
  }
}

namespace {
// precision: relative error allowed; the checker's own differences lose digits where the
// regularised metric is stiff (inverted corners), so those probes allow more.
bool passes_gradient_checker(const ceres::CostFunction& cost, const std::array<Vec3, 4>& f,
                             double precision = 1e-7) {
  std::vector<const double*> params = {f[0].data(), f[1].data(), f[2].data(), f[3].data()};
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&cost, no_manifolds, ceres::NumericDiffOptions{});
  ceres::GradientChecker::ProbeResults results;
  const bool ok = checker.Probe(params.data(), precision, &results);
  EXPECT_TRUE(ok) << results.error_log;
  return ok;
}
}  // namespace

namespace {

// The hand-written derivatives as Ceres cost functions, the way global_smoothing.cpp wraps them.
template <int R>
class HandCornerCost final : public ceres::SizedCostFunction<R, 3, 3, 3, 3> {
 public:
  explicit HandCornerCost(double delta) : delta_(delta) {}
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    EdgeDerivatives d[R];
    const bool ok = delta_ > 0.0 ? untangle_corner_residual_and_derivatives(p[0], p[1], p[2], p[3], delta_, r, d)
                                 : oddy_corner_residual_and_derivatives(p[0], p[1], p[2], p[3], r, d);
    if (!ok) return false;
    if (j)
      for (int slot = 0; slot < 4; ++slot)
        if (j[slot])
          for (int m = 0; m < R; ++m)
            for (int k = 0; k < 3; ++k) j[slot][3 * m + k] = node_derivative(d, m, slot, k);
    return true;
  }

 private:
  double delta_;
};

}  // namespace

TEST(CornerResiduals, HandWrittenDerivativesPassGradientChecker) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const auto f = frames(jittered_cube(seed, 0.2))[seed % 8];
    EXPECT_TRUE(passes_gradient_checker(HandCornerCost<kOddyResiduals>(0.0), f)) << "seed " << seed;
    for (const double delta : {1e-3, 1e-1}) {
      EXPECT_TRUE(passes_gradient_checker(HandCornerCost<kUntangleResiduals>(delta), f)) << "seed " << seed;
      EXPECT_TRUE(passes_gradient_checker(HandCornerCost<kUntangleResiduals>(delta), {f[0], f[2], f[1], f[3]}, 1e-3))
          << "mirrored, seed " << seed;
    }
    // Flat corner (the pillow start): finite and differentiable. (With a tiny delta the metric
    // varies on the scale of delta, finer than the checker's Ridders steps start.)
    EXPECT_TRUE(passes_gradient_checker(HandCornerCost<kUntangleResiduals>(0.1), {f[0], f[1], f[2], f[0]}, 1e-5))
        << "flat, seed " << seed;
  }
}

TEST(CornerResiduals, AutodiffDerivativesPassGradientChecker) {
  const auto f = frames(jittered_cube(3, 0.2))[2];
  ceres::AutoDiffCostFunction<OddyCornerFunctor, kOddyResiduals, 3, 3, 3, 3> oddy(new OddyCornerFunctor{});
  ceres::AutoDiffCostFunction<ConditionCornerFunctor, kConditionResiduals, 3, 3, 3, 3> cond(
      new ConditionCornerFunctor{});
  EXPECT_TRUE(passes_gradient_checker(oddy, f));
  EXPECT_TRUE(passes_gradient_checker(cond, f));
  for (const double delta : {1e-3, 1e-1}) {
    ceres::AutoDiffCostFunction<UntangleCornerFunctor, kUntangleResiduals, 3, 3, 3, 3> untangle(
        new UntangleCornerFunctor{&delta});
    EXPECT_TRUE(passes_gradient_checker(untangle, f));
    // Also through inversion: the mirrored frame.
    EXPECT_TRUE(passes_gradient_checker(untangle, {f[0], f[2], f[1], f[3]}, 1e-3));
  }
}

namespace {

// The penalty block as Ceres sees it (its Jacobian is hand-made: I - dY/dx by differences).
class PenaltyProbe final : public ceres::SizedCostFunction<3, 3> {
 public:
  PenaltyProbe(const Domain& d, NodeConstraint c) : d_(d), c_(c) {}
  bool Evaluate(double const* const* p, double* r, double** j) const override {
    smoothing_detail::penalty_residual(d_, c_, p[0], 3.0, 1e-6, r, j && j[0] ? j[0] : nullptr);
    return true;
  }

 private:
  const Domain& d_;
  NodeConstraint c_;
};

}  // namespace

TEST(PenaltyResidual, HandMadeJacobianPassesGradientChecker) {
  const test::SmoothingBoxDomain box({0, 0, 0}, {2, 3, 4});
  struct Case {
    NodeConstraint c;
    Vec3 x;
  };
  const Case cases[] = {
      {{NodeRole::Surface, 1}, {2.3, 1.2, 1.7}},    // outside +x, projects inside the face
      {{NodeRole::Surface, 4}, {0.7, 1.1, 0.4}},    // inside the box, above -z
      {{NodeRole::Curve, 0}, {0.8, -0.3, 0.2}},     // x-edge y = 0, z = 0
      {{NodeRole::Curve, 11}, {1.7, 2.6, 2.1}},     // z-edge x = 2, y = 3
      {{NodeRole::Junction, 7}, {1.9, 2.8, 4.2}}};  // corner (2, 3, 4)
  for (const auto& k : cases) {
    PenaltyProbe cost(box, k.c);
    const double* params[] = {k.x.data()};
    const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
    ceres::GradientChecker checker(&cost, no_manifolds, ceres::NumericDiffOptions{});
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(params, 1e-6, &results)) << results.error_log;
    // The residual is 3 (x - Y): Y on the target.
    double r[3];
    smoothing_detail::penalty_residual(box, k.c, k.x.data(), 3.0, 1e-6, r, nullptr);
    const Vec3 y = k.x - Vec3(r[0], r[1], r[2]) / 3.0;
    EXPECT_NEAR(box.signed_distance(y), 0.0, 1e-12);
  }
}
