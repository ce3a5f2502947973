#include "src/quality.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "src/common/errors.hpp"

namespace hf {
namespace {

struct Frame {
  Vec3 e1, e2, e3;
};

// Verdict's calc_hex_efg: the centre frame, each axis the sum of the four parallel edges.
Frame centre_frame(const HexCorners& x) {
  return {(x[1] - x[0]) + (x[2] - x[3]) + (x[5] - x[4]) + (x[6] - x[7]),
          (x[3] - x[0]) + (x[2] - x[1]) + (x[7] - x[4]) + (x[6] - x[5]),
          (x[4] - x[0]) + (x[5] - x[1]) + (x[6] - x[2]) + (x[7] - x[3])};
}

Frame corner_frame(const HexCorners& x, int c) {
  const auto& n = kCornerNeighbours[c];
  return {x[n[0]] - x[c], x[n[1]] - x[c], x[n[2]] - x[c]};
}

double det(const Frame& f) { return f.e1.dot(f.e2.cross(f.e3)); }

double clamp_verdict(double v) {
  return v > 0 ? std::min(v, kVerdictDblMax) : std::max(v, -kVerdictDblMax);
}

// Verdict's oddy_comp.
double oddy_comp(const Frame& f) {
  const double g11 = f.e1.dot(f.e1), g12 = f.e1.dot(f.e2), g13 = f.e1.dot(f.e3);
  const double g22 = f.e2.dot(f.e2), g23 = f.e2.dot(f.e3), g33 = f.e3.dot(f.e3);
  const double rt_g = det(f);
  if (rt_g <= kVerdictDblMin) return kVerdictDblMax;
  const double norm_g_sq = g11 * g11 + 2.0 * g12 * g12 + 2.0 * g13 * g13 + g22 * g22 + 2.0 * g23 * g23 + g33 * g33;
  const double norm_j_sq = g11 + g22 + g33;
  return (norm_g_sq - norm_j_sq * norm_j_sq / 3.0) / std::pow(rt_g, 4.0 / 3.0);
}

// Verdict's condition_comp: |J|_F |J^-1|_F.
double condition_comp(const Frame& f) {
  const double d = det(f);
  if (d <= kVerdictDblMin) return kVerdictDblMax;
  const double term1 = f.e1.squaredNorm() + f.e2.squaredNorm() + f.e3.squaredNorm();
  const double term2 =
      f.e1.cross(f.e2).squaredNorm() + f.e2.cross(f.e3).squaredNorm() + f.e3.cross(f.e1).squaredNorm();
  return std::sqrt(term1 * term2) / d;
}

std::array<double, 12> squared_edge_lengths(const HexCorners& x) {
  std::array<double, 12> l2{};
  for (int e = 0; e < 12; ++e) l2[e] = (x[kHexEdges[e][1]] - x[kHexEdges[e][0]]).squaredNorm();
  return l2;
}

double edge_ratio_over(const std::array<double, 12>& l2, int max_edges) {
  const double m2 = *std::min_element(l2.begin(), l2.end());
  const double big2 = *std::max_element(l2.begin(), l2.begin() + max_edges);
  if (m2 < kVerdictDblMin) return kVerdictDblMax;
  return clamp_verdict(std::sqrt(big2 / m2));
}

double percentile(const std::vector<double>& sorted, double q) {
  const double rank = q / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double t = rank - static_cast<double>(lo);
  return sorted[lo] + t * (sorted[hi] - sorted[lo]);
}

}  // namespace

QualityMetric parse_quality_metric(std::string_view name) {
  for (QualityMetric m : kAllQualityMetrics)
    if (name == quality_metric_name(m)) return m;
  std::string valid;
  for (QualityMetric m : kAllQualityMetrics) valid += std::string(valid.empty() ? "" : ", ") + quality_metric_name(m);
  throw OptionError("metric", "unknown quality metric '" + std::string(name) + "'; valid: " + valid);
}

const char* quality_metric_name(QualityMetric metric) {
  switch (metric) {
    case QualityMetric::ScaledJacobian: return "scaled_jacobian";
    case QualityMetric::Oddy: return "oddy";
    case QualityMetric::Condition: return "condition";
    case QualityMetric::EdgeRatio: return "edge_ratio";
    case QualityMetric::Jacobian: return "jacobian";
  }
  return "?";
}

double hex_scaled_jacobian(const HexCorners& x) {
  double min_norm_jac = kVerdictDblMax;
  for (int c = -1; c < 8; ++c) {
    const Frame f = c < 0 ? centre_frame(x) : corner_frame(x, c);
    const double l1 = f.e1.squaredNorm(), l2 = f.e2.squaredNorm(), l3 = f.e3.squaredNorm();
    if (l1 <= kVerdictDblMin || l2 <= kVerdictDblMin || l3 <= kVerdictDblMin) return kVerdictDblMax;
    min_norm_jac = std::min(min_norm_jac, det(f) / std::sqrt(l1 * l2 * l3));
  }
  return clamp_verdict(min_norm_jac);
}

double hex_oddy(const HexCorners& x) {
  double oddy = 0.0;
  for (int c = -1; c < 8; ++c) oddy = std::max(oddy, oddy_comp(c < 0 ? centre_frame(x) : corner_frame(x, c)));
  return clamp_verdict(oddy);
}

double hex_condition(const HexCorners& x) {
  double condition = 0.0;
  for (int c = 0; c < 8; ++c) condition = std::max(condition, condition_comp(corner_frame(x, c)));
  return clamp_verdict(condition / 3.0);
}

double hex_edge_ratio(const HexCorners& x) { return edge_ratio_over(squared_edge_lengths(x), 6); }

double hex_edge_ratio_all_edges(const HexCorners& x) { return edge_ratio_over(squared_edge_lengths(x), 12); }

double hex_jacobian(const HexCorners& x) {
  double jacobian = det(centre_frame(x)) / 64.0;
  for (int c = 0; c < 8; ++c) jacobian = std::min(jacobian, det(corner_frame(x, c)));
  return clamp_verdict(jacobian);
}

double hex_volume(const HexCorners& x) {
  // det J of the trilinear map has degree <= 2 in each parametric variable, so 2x2x2 Gauss is exact.
  const double g = 0.5 / std::sqrt(3.0);
  const std::array<double, 2> q = {0.5 - g, 0.5 + g};
  double volume = 0.0;
  for (double u : q)
    for (double v : q)
      for (double w : q) {
        // Partial derivatives of sum N_i x_i on [0,1]^3, VTK corner order.
        const Vec3 du = (1 - v) * (1 - w) * (x[1] - x[0]) + v * (1 - w) * (x[2] - x[3]) +
                        (1 - v) * w * (x[5] - x[4]) + v * w * (x[6] - x[7]);
        const Vec3 dv = (1 - u) * (1 - w) * (x[3] - x[0]) + u * (1 - w) * (x[2] - x[1]) +
                        (1 - u) * w * (x[7] - x[4]) + u * w * (x[6] - x[5]);
        const Vec3 dw = (1 - u) * (1 - v) * (x[4] - x[0]) + u * (1 - v) * (x[5] - x[1]) +
                        u * v * (x[6] - x[2]) + (1 - u) * v * (x[7] - x[3]);
        volume += du.dot(dv.cross(dw)) / 8.0;
      }
  return clamp_verdict(volume);
}

double HexQuality::value(QualityMetric metric) const {
  switch (metric) {
    case QualityMetric::ScaledJacobian: return scaled_jacobian;
    case QualityMetric::Oddy: return oddy;
    case QualityMetric::Condition: return condition;
    case QualityMetric::EdgeRatio: return edge_ratio;
    case QualityMetric::Jacobian: return jacobian;
  }
  return 0.0;
}

HexQuality hex_quality(const HexCorners& x) {
  HexQuality q;
  q.scaled_jacobian = hex_scaled_jacobian(x);
  q.oddy = hex_oddy(x);
  q.condition = hex_condition(x);
  q.edge_ratio = hex_edge_ratio(x);
  q.jacobian = hex_jacobian(x);
  return q;
}

HexCorners hex_corners(const HexMesh& mesh, int hex) {
  HexCorners x;
  const Hex& h = mesh.hexes[hex];
  for (int i = 0; i < 8; ++i) x[i] = mesh.positions[h[i]];
  return x;
}

bool is_verdict_sentinel(QualityMetric metric, double value) {
  // Compare with a margin: condition's sentinel is VERDICT_DBL_MAX / 3 after rounding.
  const double sentinel = metric == QualityMetric::Condition ? kVerdictDblMax / 3.0 : kVerdictDblMax;
  if (metric == QualityMetric::Jacobian) return false;  // Verdict's Jacobian has no sentinel but clamping
  return value >= 0.999 * sentinel;
}

std::vector<double> quality_bin_edges(QualityMetric metric) {
  switch (metric) {
    case QualityMetric::ScaledJacobian: return {0.0, 0.2, 0.4, 0.6, 0.8};
    case QualityMetric::Oddy: return {0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0};
    case QualityMetric::Condition: return {1.5, 2.0, 3.0, 5.0, 8.0};
    case QualityMetric::EdgeRatio: return {1.3, 2.0, 3.0, 5.0, 10.0};
    case QualityMetric::Jacobian: return {0.0};
  }
  return {};
}

MetricStats summarize_metric(QualityMetric metric, const std::vector<double>& values) {
  MetricStats s;
  s.bin_edges = quality_bin_edges(metric);
  s.bin_counts.assign(s.bin_edges.size() + 1, 0);
  std::vector<double> defined;
  defined.reserve(values.size());
  for (double v : values) {
    if (is_verdict_sentinel(metric, v) || std::isnan(v)) {
      ++s.undefined_count;
      continue;
    }
    defined.push_back(v);
    const auto bin = std::upper_bound(s.bin_edges.begin(), s.bin_edges.end(), v) - s.bin_edges.begin();
    ++s.bin_counts[bin];
  }
  s.defined_count = static_cast<int>(defined.size());
  if (defined.empty()) {
    s.min = s.mean = s.max = s.p01 = s.p99 = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  double sum = 0.0;
  for (double v : defined) sum += v;  // in mesh order: deterministic
  s.mean = sum / static_cast<double>(defined.size());
  std::sort(defined.begin(), defined.end());
  s.min = defined.front();
  s.max = defined.back();
  s.p01 = percentile(defined, 1.0);
  s.p99 = percentile(defined, 99.0);
  return s;
}

const MetricStats& QualitySummary::stats(QualityMetric metric) const {
  switch (metric) {
    case QualityMetric::ScaledJacobian: return scaled_jacobian;
    case QualityMetric::Oddy: return oddy;
    case QualityMetric::Condition: return condition;
    case QualityMetric::EdgeRatio: return edge_ratio;
    case QualityMetric::Jacobian: return jacobian;
  }
  return scaled_jacobian;
}

QualitySummary summarize_quality(const HexMesh& mesh) {
  QualitySummary s;
  s.hex_count = mesh.hex_count();
  s.per_hex.reserve(mesh.hexes.size());
  for (int h = 0; h < mesh.hex_count(); ++h) {
    for (int v : mesh.hexes[h])
      if (v < 0 || v >= mesh.node_count())
        throw InputError("", "hex references node " + std::to_string(v) + " of " +
                                 std::to_string(mesh.node_count()), "hex " + std::to_string(h));
    s.per_hex.push_back(hex_quality(hex_corners(mesh, h)));
  }
  std::vector<double> values(s.per_hex.size());
  for (QualityMetric m : kAllQualityMetrics) {
    for (std::size_t i = 0; i < s.per_hex.size(); ++i) values[i] = s.per_hex[i].value(m);
    MetricStats stats = summarize_metric(m, values);
    switch (m) {
      case QualityMetric::ScaledJacobian: s.scaled_jacobian = std::move(stats); break;
      case QualityMetric::Oddy: s.oddy = std::move(stats); break;
      case QualityMetric::Condition: s.condition = std::move(stats); break;
      case QualityMetric::EdgeRatio: s.edge_ratio = std::move(stats); break;
      case QualityMetric::Jacobian: s.jacobian = std::move(stats); break;
    }
  }
  for (const HexQuality& q : s.per_hex) {
    if (is_verdict_sentinel(QualityMetric::ScaledJacobian, q.scaled_jacobian))
      ++s.degenerate;
    else if (q.scaled_jacobian <= 0.0)
      ++s.nonpositive_scaled_jacobian;
  }
  return s;
}

}  // namespace hf
