#pragma once
// The HTML report of a regression run (or of one scenario): OUTDIR/index.html with a table row per
// scenario (picture, histogram, hex count, min / mean scaled Jacobian, Hausdorff, curve deviation,
// time, pass/fail against the expectations and the baseline), failed rows first. Self-contained: the
// pictures are PNG files next to index.html, referenced by relative path; no script, no network.
#include <string>
#include <vector>

#include "src/pipeline/pipeline.hpp"
#include "src/pipeline/scenario.hpp"
#include "src/render.hpp"

namespace hf {

// Picture files of one row, relative to the report folder; empty when the run made no mesh.
struct ReportPictures {
  std::string picture;
  std::string histogram;
};

// Picture sizes of the report (the table shows them smaller; a click opens the full size).
inline constexpr int kReportPictureWidthPx = 640, kReportPictureHeightPx = 480;
inline constexpr int kReportHistogramWidthPx = 480, kReportHistogramHeightPx = 300;

// A file-name stem from a scenario name: letters, digits, '-', '_' and '.' kept, others '_'.
std::string report_file_stem(const std::string& name);

// Renders `result.mesh` (iso view, scaled Jacobian) and its histogram into out_dir as
// <stem>.png and <stem>_histogram.png (atomically) and returns their names. IoError on failure.
ReportPictures write_report_pictures(const std::string& out_dir, const std::string& name, const PipelineResult& result);

struct HtmlReportRow {
  ScenarioOutcome outcome;                  // its result is not used (may be empty)
  ReportPictures pictures;                  // empty: no picture (the run ended in an error)
  std::vector<std::string> baseline_drops;  // compare_with_baseline() lines about this scenario
  bool baseline_given = false;              // a baseline was compared with
};

// A row fails when its outcome failed or the baseline found a drop; failed rows sort first
// (stable: otherwise in the given order).
bool html_row_failed(const HtmlReportRow& row);

// The page (UTF-8, HTML5). Text is escaped; picture names are used as relative URLs.
std::string regression_html(const std::vector<HtmlReportRow>& rows, const std::string& title);

// Writes out_dir/index.html atomically (the folder must exist). IoError on failure.
void write_html_report(const std::string& out_dir, const std::vector<HtmlReportRow>& rows, const std::string& title);

// compare_with_baseline() lines ("<scenario>: ...") that belong to `scenario`.
std::vector<std::string> drops_of(const std::vector<std::string>& drops, const std::string& scenario);

}  // namespace hf
