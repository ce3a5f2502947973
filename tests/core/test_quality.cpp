// Verdict hex metrics: hand-computed values, and a table of values VTK 9.1's vtkMeshQuality
// returns for the same corners (double-precision points; see the generator in the comment below).
#include <gtest/gtest.h>

#include <cmath>

#include "src/common/errors.hpp"
#include "src/quality.hpp"
#include "tests/support/grid_mesh.hpp"

namespace hf {
namespace {

HexCorners make(std::initializer_list<std::array<double, 3>> pts) {
  HexCorners x;
  int i = 0;
  for (const auto& p : pts) x[i++] = Vec3(p[0], p[1], p[2]);
  return x;
}

const HexCorners kCube = make({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}});
// x += 0.5 z: a parallelepiped, every frame the same up to sign changes.
const HexCorners kShear =
    make({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0, 1}, {1.5, 0, 1}, {1.5, 1, 1}, {0.5, 1, 1}});
// Top face below the bottom face: every frame left-handed.
const HexCorners kInverted =
    make({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, -1}, {1, 0, -1}, {1, 1, -1}, {0, 1, -1}});
// Square frustum: bottom [0,2]^2, top [0.5,1.5]^2 at z = 1; volume int_0^1 (2-z)^2 dz = 7/3.
const HexCorners kFrustum =
    make({{0, 0, 0}, {2, 0, 0}, {2, 2, 0}, {0, 2, 0}, {0.5, 0.5, 1}, {1.5, 0.5, 1}, {1.5, 1.5, 1}, {0.5, 1.5, 1}});
const HexCorners kDistorted = make({{0, 0, 0}, {1, 0, 0}, {1.2, 1.1, 0.1}, {0, 1, 0}, {0, 0.1, 1}, {1, 0, 0.9},
                                    {1.3, 1.4, 1.2}, {-0.1, 1, 1}});
// Node 6 on node 5: a zero-length edge.
const HexCorners kDegenerate =
    make({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 0, 1}, {0, 1, 1}});
// Node 6 pulled through the bottom face: some corners inverted, others not.
const HexCorners kOneCorner =
    make({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0.2, 0.2, -0.5}, {0, 1, 1}});

void expect_rel(double expected, double actual, double rel = 1e-12) {
  EXPECT_NEAR(expected, actual, rel * std::max(1.0, std::abs(expected))) << "expected " << expected;
}

TEST(Quality, UnitCubeIsIdeal) {
  const HexQuality q = hex_quality(kCube);
  EXPECT_DOUBLE_EQ(q.scaled_jacobian, 1.0);
  EXPECT_DOUBLE_EQ(q.oddy, 0.0);
  EXPECT_DOUBLE_EQ(q.condition, 1.0);
  EXPECT_DOUBLE_EQ(q.edge_ratio, 1.0);
  EXPECT_DOUBLE_EQ(q.jacobian, 1.0);
  EXPECT_DOUBLE_EQ(hex_volume(kCube), 1.0);
}

TEST(Quality, ShearHandComputed) {
  // Frame (1,0,0), (0,1,0), (0.5,0,1): det 1, |e3| = sqrt(1.25); |G|^2 = 4.0625, tr G = 3.25.
  const HexQuality q = hex_quality(kShear);
  expect_rel(2.0 / std::sqrt(5.0), q.scaled_jacobian);
  expect_rel(13.0 / 24.0, q.oddy);
  expect_rel(13.0 / 12.0, q.condition);  // sqrt(3.25 * 3.25) / 1 / 3
  expect_rel(1.0, q.jacobian);
  expect_rel(1.0, hex_volume(kShear));
  // Verdict's edge ratio only looks at the first 6 edges for the maximum (all of length 1 here).
  EXPECT_DOUBLE_EQ(q.edge_ratio, 1.0);
  expect_rel(std::sqrt(1.25), hex_edge_ratio_all_edges(kShear));
}

TEST(Quality, InvertedGivesVerdictSentinels) {
  const HexQuality q = hex_quality(kInverted);
  EXPECT_DOUBLE_EQ(q.scaled_jacobian, -1.0);
  EXPECT_EQ(q.oddy, kVerdictDblMax);
  EXPECT_EQ(q.condition, kVerdictDblMax / 3.0);
  EXPECT_DOUBLE_EQ(q.edge_ratio, 1.0);
  EXPECT_DOUBLE_EQ(q.jacobian, -1.0);
  EXPECT_DOUBLE_EQ(hex_volume(kInverted), -1.0);
  EXPECT_TRUE(is_verdict_sentinel(QualityMetric::Oddy, q.oddy));
  EXPECT_TRUE(is_verdict_sentinel(QualityMetric::Condition, q.condition));
  EXPECT_FALSE(is_verdict_sentinel(QualityMetric::ScaledJacobian, q.scaled_jacobian));
}

TEST(Quality, FrustumHandComputed) {
  const HexQuality q = hex_quality(kFrustum);
  expect_rel(1.0 / std::sqrt(1.5), q.scaled_jacobian);  // corner 0: det 4 / (2 * 2 * sqrt(1.5))
  EXPECT_DOUBLE_EQ(q.edge_ratio, 2.0);                   // bottom edges 2, top edges 1
  expect_rel(1.0, q.jacobian);                           // top corners: det 1; centre 144 / 64
  expect_rel(7.0 / 3.0, hex_volume(kFrustum));
}

TEST(Quality, DegenerateEdge) {
  const HexQuality q = hex_quality(kDegenerate);
  EXPECT_EQ(q.scaled_jacobian, kVerdictDblMax);
  EXPECT_EQ(q.oddy, kVerdictDblMax);
  EXPECT_EQ(q.condition, kVerdictDblMax / 3.0);
  EXPECT_EQ(q.edge_ratio, kVerdictDblMax);
  EXPECT_DOUBLE_EQ(q.jacobian, 0.0);
}

// VTK 9.1 vtkMeshQuality (double points) on the same corners, printed with %.17g by
// /usr/bin/python3 and vtkMeshQuality SetHexQualityMeasureTo{ScaledJacobian,Oddy,Condition,EdgeRatio,Jacobian}.
TEST(Quality, MatchesVtk91Table) {
  struct Row {
    const char* name;
    const HexCorners* x;
    double sj, oddy, cond, er, jac;
  };
  const Row rows[] = {
      {"cube", &kCube, 1, 0, 1, 1, 1},
      {"shear", &kShear, 0.89442719099991586, 0.54166666666666718, 1.0833333333333333, 1, 1},
      {"inverted", &kInverted, -1, 1e30, 3.3333333333333332e+29, 1, -1},
      {"frustum", &kFrustum, 0.81649658092772615, 1.2861694051010166, 1.3096861371251427, 2, 1},
      {"distorted", &kDistorted, 0.77211891349157624, 1.8320901907410692, 1.1996633107230987, 1.6254154264808658,
       0.89100000000000001},
      {"degenerate", &kDegenerate, 1e30, 1e30, 3.3333333333333332e+29, 1e30, 0},
      {"onecorner", &kOneCorner, -0.5794366468444816, 1e30, 3.3333333333333332e+29, 1.7117242768623691,
       -2.1000000000000005},
  };
  for (const Row& r : rows) {
    SCOPED_TRACE(r.name);
    const HexQuality q = hex_quality(*r.x);
    expect_rel(r.sj, q.scaled_jacobian);
    expect_rel(r.oddy, q.oddy);
    expect_rel(r.cond, q.condition);
    expect_rel(r.er, q.edge_ratio);
    expect_rel(r.jac, q.jacobian);
  }
}

TEST(Quality, RigidMotionAndScaleInvariance) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  HexCorners y;
  for (int i = 0; i < 8; ++i) y[i] = 3.0 * (R * kDistorted[i]) + Vec3(1e3, -2e3, 5e2);
  const HexQuality a = hex_quality(kDistorted), b = hex_quality(y);
  expect_rel(a.scaled_jacobian, b.scaled_jacobian, 1e-9);
  expect_rel(a.oddy, b.oddy, 1e-9);
  expect_rel(a.condition, b.condition, 1e-9);
  expect_rel(a.edge_ratio, b.edge_ratio, 1e-9);
  expect_rel(27.0 * a.jacobian, b.jacobian, 1e-9);
  expect_rel(27.0 * hex_volume(kDistorted), hex_volume(y), 1e-9);
}

TEST(Quality, VolumeIsExactForTrilinearHex) {
  // Sum of the 8 sub-hexes of a trilinear subdivision equals the whole.
  auto at = [](const HexCorners& x, double u, double v, double w) {
    return Vec3((1 - u) * (1 - v) * (1 - w) * x[0] + u * (1 - v) * (1 - w) * x[1] + u * v * (1 - w) * x[2] +
                (1 - u) * v * (1 - w) * x[3] + (1 - u) * (1 - v) * w * x[4] + u * (1 - v) * w * x[5] +
                u * v * w * x[6] + (1 - u) * v * w * x[7]);
  };
  double sum = 0.0;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) {
        const double u0 = 0.5 * i, v0 = 0.5 * j, w0 = 0.5 * k, d = 0.5;
        sum += hex_volume({at(kDistorted, u0, v0, w0), at(kDistorted, u0 + d, v0, w0),
                           at(kDistorted, u0 + d, v0 + d, w0), at(kDistorted, u0, v0 + d, w0),
                           at(kDistorted, u0, v0, w0 + d), at(kDistorted, u0 + d, v0, w0 + d),
                           at(kDistorted, u0 + d, v0 + d, w0 + d), at(kDistorted, u0, v0 + d, w0 + d)});
      }
  expect_rel(hex_volume(kDistorted), sum, 1e-12);
}

TEST(Quality, SummaryOfBlockMesh) {
  HexMesh m = test::block_mesh(3, 2, 2, 0.5);
  const QualitySummary s = summarize_quality(m);
  EXPECT_EQ(s.hex_count, 12);
  ASSERT_EQ(s.per_hex.size(), 12u);
  EXPECT_DOUBLE_EQ(s.scaled_jacobian.min, 1.0);
  EXPECT_DOUBLE_EQ(s.scaled_jacobian.p01, 1.0);
  EXPECT_DOUBLE_EQ(s.oddy.max, 0.0);
  EXPECT_DOUBLE_EQ(s.jacobian.mean, 0.125);
  EXPECT_EQ(s.nonpositive_scaled_jacobian, 0);
  EXPECT_EQ(s.degenerate, 0);
  EXPECT_EQ(s.scaled_jacobian.bin_counts, (std::vector<int>{0, 0, 0, 0, 0, 12}));
}

TEST(Quality, SummaryCountsInvertedAndSentinels) {
  HexMesh m = test::block_mesh(2, 1, 1);
  // Mirror the second hex through its own x-mid-plane by swapping its x-neighbours: inverted.
  Hex& h = m.hexes[1];
  h = {h[1], h[0], h[3], h[2], h[5], h[4], h[7], h[6]};
  const QualitySummary s = summarize_quality(m);
  EXPECT_EQ(s.nonpositive_scaled_jacobian, 1);
  EXPECT_DOUBLE_EQ(s.scaled_jacobian.min, -1.0);
  EXPECT_DOUBLE_EQ(s.scaled_jacobian.mean, 0.0);
  EXPECT_EQ(s.scaled_jacobian.bin_counts, (std::vector<int>{1, 0, 0, 0, 0, 1}));
  EXPECT_EQ(s.oddy.undefined_count, 1);
  EXPECT_EQ(s.oddy.defined_count, 1);
  EXPECT_DOUBLE_EQ(s.oddy.max, 0.0);
  EXPECT_EQ(s.condition.undefined_count, 1);
  EXPECT_EQ(s.per_hex[1].oddy, kVerdictDblMax);
}

TEST(Quality, PercentilesInterpolateLikeNumpy) {
  std::vector<double> v;
  for (int i = 100; i >= 0; --i) v.push_back(i / 100.0);  // 0, 0.01, ..., 1 in reverse
  v.push_back(kVerdictDblMax);                          // degenerate: left out
  const MetricStats s = summarize_metric(QualityMetric::ScaledJacobian, v);
  EXPECT_EQ(s.defined_count, 101);
  EXPECT_EQ(s.undefined_count, 1);
  EXPECT_NEAR(s.p01, 0.01, 1e-15);  // numpy.percentile(np.linspace(0,1,101), 1)
  EXPECT_NEAR(s.p99, 0.99, 1e-15);
  EXPECT_NEAR(s.mean, 0.5, 1e-15);
  // [<0, 0-0.2, 0.2-0.4, 0.4-0.6, 0.6-0.8, >=0.8]: 0.2 starts its own bin.
  EXPECT_EQ(s.bin_counts, (std::vector<int>{0, 20, 20, 20, 20, 21}));
  const MetricStats e = summarize_metric(QualityMetric::Oddy, {kVerdictDblMax});
  EXPECT_TRUE(std::isnan(e.min));
  EXPECT_EQ(e.undefined_count, 1);
}

TEST(Quality, ParseMetricNames) {
  for (QualityMetric m : kAllQualityMetrics) EXPECT_EQ(parse_quality_metric(quality_metric_name(m)), m);
  try {
    parse_quality_metric("skew");
    FAIL() << "no throw";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("scaled_jacobian, oddy, condition, edge_ratio, jacobian"),
              std::string::npos)
        << e.what();
  }
}

TEST(Quality, BadNodeIndexThrows) {
  HexMesh m = test::block_mesh(1, 1, 1);
  m.hexes[0][3] = 99;
  EXPECT_THROW(summarize_quality(m), InputError);
}

}  // namespace
}  // namespace hf
