#include "src/pipeline/html_report.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "src/common/atomic_file.hpp"

namespace hf {
namespace {

std::string escape_html(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string number(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

const char* kStyle =
    "body{font-family:sans-serif;margin:1em;color:#222}"
    "table{border-collapse:collapse}"
    "th,td{border:1px solid #bbb;padding:4px 8px;vertical-align:middle;text-align:right}"
    "td.name,td.notes{text-align:left}"
    "td.notes{max-width:28em;font-size:90%}"
    "tr.fail td.result{background:#f4c7c3;font-weight:bold}"
    "tr.pass td.result{background:#c8e6c9}"
    "tr.gap td.result{background:#ffe0b2}"
    "img{display:block}";

}  // namespace

std::string report_file_stem(const std::string& name) {
  std::string s;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
                    c == '_' || c == '.';
    s += ok ? c : '_';
  }
  if (s.empty() || s[0] == '.') s = "_" + s;
  return s;
}

ReportPictures write_report_pictures(const std::string& out_dir, const std::string& name, const PipelineResult& result) {
  ReportPictures p;
  const std::string stem = report_file_stem(name);
  RenderOptions o;
  o.width_px = kReportPictureWidthPx;
  o.height_px = kReportPictureHeightPx;
  write_png(out_dir + "/" + stem + ".png", render_mesh(result.mesh, o));
  write_png(out_dir + "/" + stem + "_histogram.png",
            render_histogram(result.quality.scaled_jacobian, kReportHistogramWidthPx, kReportHistogramHeightPx));
  p.picture = stem + ".png";
  p.histogram = stem + "_histogram.png";
  return p;
}

bool html_row_failed(const HtmlReportRow& row) { return !row.outcome.passed || !row.baseline_drops.empty(); }

std::vector<std::string> drops_of(const std::vector<std::string>& drops, const std::string& scenario) {
  std::vector<std::string> out;
  const std::string prefix = scenario + ": ";
  for (const auto& d : drops)
    if (d.compare(0, prefix.size(), prefix) == 0) out.push_back(d.substr(prefix.size()));
  return out;
}

std::string regression_html(const std::vector<HtmlReportRow>& rows_in, const std::string& title) {
  std::vector<const HtmlReportRow*> rows;
  for (const auto& r : rows_in) rows.push_back(&r);
  std::stable_sort(rows.begin(), rows.end(), [](const HtmlReportRow* a, const HtmlReportRow* b) {
    return html_row_failed(*a) && !html_row_failed(*b);
  });
  int failed = 0;
  bool any_baseline = false;
  for (const auto* r : rows) failed += html_row_failed(*r), any_baseline = any_baseline || r->baseline_given;

  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << escape_html(title)
    << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n";
  h << "<h1>" << escape_html(title) << "</h1>\n";
  h << "<p>" << rows.size() << " scenario(s), " << failed << " failed" << (any_baseline ? " (expectations or baseline)" : "")
    << ". Failed rows first. Pictures: iso view coloured by scaled Jacobian (red &le; 0, blue 1), the 10 worst "
       "hexes outlined in magenta; histogram bins as hexcheck's. Click a picture for its full size.</p>\n";
  h << "<table>\n<thead><tr><th>scenario</th><th>picture</th><th>histogram</th><th>hexes</th><th>min SJ</th>"
       "<th>mean SJ</th><th>Hausdorff / diag</th><th>curve dev / diag</th><th>time s</th><th>result</th><th>notes</th></tr></thead>\n<tbody>\n";
  for (const auto* r : rows) {
    const ScenarioOutcome& o = r->outcome;
    const bool fail = html_row_failed(*r);
    const bool gap = fail && !o.known_gap.empty() && r->baseline_drops.empty();
    h << "<tr class=\"" << (gap ? "gap" : fail ? "fail" : "pass") << "\">";
    h << "<td class=\"name\">" << escape_html(o.name) << "</td>";
    auto image = [&](const std::string& file, int width, const char* what) {
      if (file.empty()) {
        h << "<td>&mdash;</td>";
        return;
      }
      const std::string src = escape_html(file);
      h << "<td><a href=\"" << src << "\"><img src=\"" << src << "\" width=\"" << width << "\" alt=\""
        << escape_html(o.name) << " " << what << "\"></a></td>";
    };
    image(r->pictures.picture, 320, "picture");
    image(r->pictures.histogram, 240, "histogram");
    const bool figures = !r->pictures.picture.empty() || o.hexes > 0;
    if (figures) {
      h << "<td>" << o.hexes << "</td><td>" << number("%.4f", o.min_scaled_jacobian) << "</td><td>"
        << number("%.4f", o.mean_scaled_jacobian) << "</td><td>" << number("%.5f", o.hausdorff_relative) << "</td><td>"
        << number("%.5f", o.curve_deviation_relative) << "</td>";
    } else {
      h << "<td>&mdash;</td><td>&mdash;</td><td>&mdash;</td><td>&mdash;</td><td>&mdash;</td>";
    }
    h << "<td>" << number("%.2f", o.seconds) << "</td>";
    std::string result = o.passed ? "pass" : (o.known_gap.empty() ? "FAIL" : "FAIL (known gap)");
    if (r->baseline_given) result += r->baseline_drops.empty() ? ", baseline ok" : ", BASELINE DROP";
    h << "<td class=\"result\">" << escape_html(result) << "</td><td class=\"notes\">";
    std::vector<std::string> notes;
    for (const auto& f : o.failures) notes.push_back(f);
    for (const auto& d : r->baseline_drops) notes.push_back("baseline: " + d);
    if (!o.known_gap.empty()) notes.push_back("known gap: " + o.known_gap);
    if (o.passed && !o.error.empty()) notes.push_back("expected error: " + o.error);
    for (std::size_t i = 0; i < notes.size(); ++i) h << (i ? "<br>" : "") << escape_html(notes[i]);
    h << "</td></tr>\n";
  }
  h << "</tbody>\n</table>\n</body>\n</html>\n";
  return h.str();
}

void write_html_report(const std::string& out_dir, const std::vector<HtmlReportRow>& rows, const std::string& title) {
  write_bytes_atomically(out_dir + "/index.html", regression_html(rows, title));
}

}  // namespace hf
