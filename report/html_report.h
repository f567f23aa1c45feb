#pragma once
// `hhadp report DIR`: one self-contained HTML page (images embedded as data URIs)
// and a Markdown twin, from whatever a run left in DIR: summary.json, summary*.txt,
// evaluation.csv, runs.csv, trajectory*.csv, greedy_trajectory.csv, convergence*.csv
// and *.png plots. Plots missing for a CSV are drawn first (when gnuplot is there).
// The page leads with the results (key figures, the comparison of methods), then the
// plots, the details, and the configuration folded away (docs/FORMATS.md "Report").
#include <string>
#include <string_view>
#include <vector>

#include "common/scenario.h"

namespace hhadp::report {

struct ReportOptions {
  std::string dir;
  std::string title;                   // default: "hhadp report: <dir name>"
  const Scenario* scenario = nullptr;  // for trajectory plots drawn here (limits, grade)
  bool make_missing_plots = true;
  std::string html_name = "report.html";
  std::string markdown_name = "report.md";
};

struct ReportFiles {
  std::string html;
  std::string markdown;
  std::vector<std::string> images;    // embedded, in page order
  std::vector<std::string> warnings;  // e.g. plots skipped because gnuplot is missing
};

// Throws InputError if DIR does not exist or holds nothing to report.
ReportFiles WriteReport(const ReportOptions& options);

// What WriteReport would read, draw and write, doing none of it (`report --dry-run`).
struct ReportPlan {
  std::vector<std::string> inputs;         // files of DIR the page is made from
  std::vector<std::string> plots_to_draw;  // stems of the missing plots it would draw
  std::string html;
  std::string markdown;
};
// Throws InputError as WriteReport does (no directory, nothing to report).
ReportPlan PlanReport(const ReportOptions& options);

std::string Base64(std::string_view bytes);
std::string HtmlEscape(std::string_view text);

}  // namespace hhadp::report
