#pragma once
// Per-hex quality metrics exactly as Sandia's Verdict defines them (the library behind VTK's and
// ParaView's Mesh Quality filter, as shipped in VTK 9.1), and a per-mesh summary.
//
// Corners are in the order of src/hex_mesh.hpp (VTK_HEXAHEDRON), which is also Verdict's order.
// Verdict evaluates a metric on nine frames: the eight corner frames (edges to the three
// neighbours of kCornerNeighbours) and the centre frame (each axis the sum of the four parallel
// edges). Values and conventions, per metric:
//
//   metric           acceptable   unit cube  inverted / degenerate
//   scaled_jacobian  [0.5, 1]     1          negative; VERDICT_DBL_MAX if a frame edge has
//                                            squared length <= VERDICT_DBL_MIN (degenerate)
//   oddy             [0, 0.5]     0          VERDICT_DBL_MAX where a frame determinant <= VERDICT_DBL_MIN
//   condition        [1, 8]       1          VERDICT_DBL_MAX / 3 (a corner with det <= VERDICT_DBL_MIN)
//   edge_ratio       [1, 1.3]     1          VERDICT_DBL_MAX if the shortest edge is ~0
//   jacobian         [0, inf)     1 (volume) negative
//
// scaled_jacobian: min over the 9 frames of det(e1,e2,e3) / (|e1||e2||e3|).
// oddy: max over the 9 frames of (|G|_F^2 - tr(G)^2 / 3) / det^(4/3), G = J^T J (and at least 0).
// condition: max over the 8 corners (not the centre) of |J|_F |J^-1|_F, divided by 3
//   (Verdict's hex_condition is hex_max_aspect_frobenius).
// edge_ratio: sqrt(max / min squared edge length). Verdict (and VTK 9.1) take the minimum over
//   all 12 edges but the maximum over the first 6 (kHexEdges order) only; we reproduce that so our
//   numbers are ParaView's. edge_ratio_all_edges gives the textbook value over all 12.
// jacobian: min of the centre determinant / 64 and the 8 corner determinants.
//
// Every value is clamped to [-VERDICT_DBL_MAX, VERDICT_DBL_MAX] as Verdict does.
#include <array>
#include <string_view>
#include <vector>

#include "src/hex_mesh.hpp"

namespace hf {

inline constexpr double kVerdictDblMax = 1.0e30;  // Verdict's VERDICT_DBL_MAX sentinel
inline constexpr double kVerdictDblMin = 1.0e-30;  // Verdict's VERDICT_DBL_MIN threshold

using HexCorners = std::array<Vec3, 8>;

enum class QualityMetric { ScaledJacobian, Oddy, Condition, EdgeRatio, Jacobian };
inline constexpr std::array<QualityMetric, 5> kAllQualityMetrics = {
    QualityMetric::ScaledJacobian, QualityMetric::Oddy, QualityMetric::Condition, QualityMetric::EdgeRatio,
    QualityMetric::Jacobian};

// "scaled_jacobian", "oddy", "condition", "edge_ratio", "jacobian"; OptionError (option "metric")
// listing the valid names otherwise.
QualityMetric parse_quality_metric(std::string_view name);
const char* quality_metric_name(QualityMetric metric);

double hex_scaled_jacobian(const HexCorners& x);
double hex_oddy(const HexCorners& x);
double hex_condition(const HexCorners& x);
double hex_edge_ratio(const HexCorners& x);
double hex_edge_ratio_all_edges(const HexCorners& x);
double hex_jacobian(const HexCorners& x);
// Exact signed volume of the trilinear hex (Verdict >= 1.4.2 hex_volume; VTK 9.1's HexVolume is
// only the centre-frame approximation det/64, exact for parallelepipeds).
double hex_volume(const HexCorners& x);

struct HexQuality {
  double scaled_jacobian = 0.0;
  double oddy = 0.0;
  double condition = 0.0;
  double edge_ratio = 0.0;
  double jacobian = 0.0;
  double value(QualityMetric metric) const;
};

HexQuality hex_quality(const HexCorners& x);

// The corner positions of hex `hex` of `mesh` (no bounds check beyond the vector's).
HexCorners hex_corners(const HexMesh& mesh, int hex);

// True if a value is one of Verdict's "undefined" sentinels for this metric (VERDICT_DBL_MAX,
// or VERDICT_DBL_MAX / 3 for condition): a degenerate or inverted hex.
bool is_verdict_sentinel(QualityMetric metric, double value);

// Statistics of one metric over a mesh. min/mean/max/percentiles cover the defined values only
// (Verdict sentinels are counted in undefined_count instead, as hexcheck does); they are NaN when
// no value is defined.
struct MetricStats {
  double min = 0.0;
  double mean = 0.0;
  double max = 0.0;
  double p01 = 0.0;  // 1st percentile (linear interpolation between order statistics, as numpy)
  double p99 = 0.0;  // 99th percentile
  int defined_count = 0;
  int undefined_count = 0;
  // Fixed bins: bin_counts[0] holds v < bin_edges[0], bin_counts[i] holds
  // bin_edges[i-1] <= v < bin_edges[i], the last holds v >= bin_edges.back(). Defined values only.
  std::vector<double> bin_edges;
  std::vector<int> bin_counts;  // bin_edges.size() + 1 entries
};

// The fixed histogram bin edges used for a metric (scaled Jacobian: 0, 0.2, 0.4, 0.6, 0.8 as hexcheck).
std::vector<double> quality_bin_edges(QualityMetric metric);

struct QualitySummary {
  int hex_count = 0;
  std::vector<HexQuality> per_hex;  // one per hex, in mesh order
  MetricStats scaled_jacobian, oddy, condition, edge_ratio, jacobian;
  int nonpositive_scaled_jacobian = 0;  // hexes with defined scaled Jacobian <= 0 (inverted or flat)
  int degenerate = 0;                   // hexes with scaled Jacobian sentinel (a zero-length frame edge)
  const MetricStats& stats(QualityMetric metric) const;
};

// Statistics of an arbitrary list of values of one metric (the same rules as summarize_quality).
MetricStats summarize_metric(QualityMetric metric, const std::vector<double>& values);

// Metrics of every hex of the mesh and their statistics. Throws InputError if a hex references a
// node that does not exist.
QualitySummary summarize_quality(const HexMesh& mesh);

}  // namespace hf
