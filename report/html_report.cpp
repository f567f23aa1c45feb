#include "report/html_report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/version.h"
#include "report/csv_table.h"
#include "report/gnuplot.h"
#include "report/plots.h"

namespace hhadp::report {
namespace {

namespace fs = std::filesystem;

// The page model, rendered twice (HTML and Markdown).
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};
struct Figure {
  std::string file;  // PNG name in DIR
  std::string svg;   // SVG twin in DIR, if any
  std::string caption;
};
struct Section {
  std::string title;
  std::string note;
  std::vector<Table> tables;
  std::string pre;  // preformatted text
  std::vector<Figure> figures;
};

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot read", p.string()));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// Files in DIR whose names start with `prefix` and end with `ext`, sorted.
std::vector<fs::path> Matching(const fs::path& dir, const std::string& prefix,
                               const std::string& ext) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && StartsWith(name, prefix) && e.path().extension() == ext)
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string G(double v, int digits = 4) {
  return fmt::format("{:.{}g}", v, digits);
}

// ---- Sections from the files a run leaves behind ----

void FlattenJson(const nlohmann::json& j, const std::string& key, Table& t) {
  if (j.is_object() && !j.empty()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      FlattenJson(it.value(), key.empty() ? it.key() : key + "." + it.key(), t);
    return;
  }
  std::string value;
  if (j.is_string())
    value = j.get<std::string>();
  else if (j.is_number_float())
    value = G(j.get<double>(), 6);
  else if (j.is_array() && j.size() > 12)
    value = fmt::format("[{} values]", j.size());
  else
    value = j.dump();
  t.rows.push_back({key, value});
}

std::optional<Section> SummaryJsonSection(const fs::path& dir) {
  const fs::path p = dir / "summary.json";
  if (!fs::exists(p)) return std::nullopt;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadText(p));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("{}: not valid JSON: {}", p.string(), e.what()));
  }
  Section s{"Run summary", "From summary.json.", {}, {}, {}};
  Table t{{"field", "value"}, {}};
  FlattenJson(j, "", t);
  s.tables.push_back(std::move(t));
  return s;
}

// "objective              5.1e+06 kN^2 (...)" lines -> a table; indented lines -> pre.
std::optional<Section> SummaryTextSection(const fs::path& p) {
  Section s{fmt::format("Trip summary ({})", p.filename().string()), "", {}, {}, {}};
  Table t{{"quantity", "value"}, {}};
  std::istringstream in(ReadText(p));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const size_t gap = line.find("  ");
    if (line[0] != ' ' && gap != std::string::npos) {
      const size_t value = line.find_first_not_of(' ', gap);
      t.rows.push_back({line.substr(0, gap), value == std::string::npos ? "" : line.substr(value)});
    } else {
      s.pre += line + "\n";
    }
  }
  s.tables.push_back(std::move(t));
  return s;
}

std::optional<Section> EvaluationSection(const fs::path& dir) {
  const fs::path p = dir / "evaluation.csv";
  if (!fs::exists(p)) return std::nullopt;
  const CsvTable csv = ReadCsv(p.string());
  Section s{"Monte Carlo evaluation (paper Table 2)",
            "Objective: Σ C_t over a trip in kN² (MODEL.md §6); every method drives the same "
            "disturbance paths. \"vs first\" compares mean objectives with the first method.",
            {},
            {},
            {}};
  Table t{{"method", "runs", "mean objective (kN²)", "max (kN²)", "min (kN²)", "vs first",
           "RMS coupler (kN)", "peak coupler (kN)", "runs over limit", "worst margin (km/h)",
           "arrival mean / max (s)", "late runs", "notch changes"},
          {}};
  const auto mean = csv.Numbers("mean_objective_kN2");
  for (size_t r = 0; r < csv.rows(); ++r) {
    auto cell = [&](const char* name) {
      return csv.cells[r][static_cast<size_t>(csv.Column(name))];
    };
    auto num = [&](const char* name) { return csv.Numbers(name)[r]; };
    t.rows.push_back(
        {cell("method"), cell("runs"), G(mean[r]), G(num("max_objective_kN2")),
         G(num("min_objective_kN2")),
         mean[0] > 0 ? fmt::format("{:+.1f}%", 100.0 * (mean[r] / mean[0] - 1.0)) : "-",
         fmt::format("{:.1f}", num("mean_rms_coupler_kN")),
         fmt::format("{:.1f}", num("max_peak_coupler_kN")),
         fmt::format("{} / {}", cell("runs_with_speed_violation"), cell("runs")),
         fmt::format("{:.2f}", num("min_speed_margin_kmh")),
         fmt::format("{:.1f} / {:.1f}", num("mean_arrival_time_s"), num("max_arrival_time_s")),
         cell("late_runs"), fmt::format("{:.1f}", num("mean_notch_changes"))});
  }
  s.tables.push_back(std::move(t));
  return s;
}

// One row per trajectory CSV: what an engineer checks first.
std::optional<Section> TrajectorySection(const fs::path& dir) {
  const auto files = Matching(dir, "trajectory", ".csv");
  if (files.empty()) return std::nullopt;
  Section s{
      "Trips", "Per-epoch trajectories in this directory (one row per CSV file).", {}, {}, {}};
  Table t{{"file", "epochs", "end time (s)", "objective (kN²)", "peak coupler (kN)",
           "max speed (km/h)", "min margin to limit (km/h)", "notch changes"},
          {}};
  for (const auto& f : files) {
    const CsvTable csv = ReadCsv(f.string());
    if (csv.rows() == 0) continue;
    double objective = 0.0, vmax = 0.0;
    for (double c : csv.Numbers("cost_kN2")) objective += c;
    long changes = 0;
    for (const auto& col : csv.Indexed("notch_kPa_g")) {
      const auto n = csv.Numbers(col);
      for (size_t i = 1; i < n.size(); ++i) changes += n[i] != n[i - 1];
    }
    for (const auto& col : csv.Indexed("speed_kmh_g"))
      for (double v : csv.Numbers(col)) vmax = std::max(vmax, v);
    const auto margin = csv.Numbers("speed_margin_kmh");
    const auto peak = csv.Numbers("peak_coupler_kN");
    t.rows.push_back({f.filename().string(), std::to_string(csv.rows()),
                      fmt::format("{:.0f}", csv.Numbers("time_s").back()), G(objective),
                      fmt::format("{:.1f}", *std::max_element(peak.begin(), peak.end())),
                      fmt::format("{:.2f}", vmax),
                      fmt::format("{:.2f}", *std::min_element(margin.begin(), margin.end())),
                      std::to_string(changes)});
  }
  s.tables.push_back(std::move(t));
  return s;
}

std::optional<Section> ConvergenceSection(const fs::path& dir) {
  const auto files = Matching(dir, "convergence", ".csv");
  if (files.empty()) return std::nullopt;
  Section s{
      "Learning", "Objective per training iteration (Σ C_t of the sample path, kN²).", {}, {}, {}};
  Table t{{"file", "iterations", "first moving average (kN²)", "last moving average (kN²)",
           "lowest moving average (kN²)", "change"},
          {}};
  for (const auto& f : files) {
    const CsvTable csv = ReadCsv(f.string());
    if (csv.rows() == 0) continue;
    const auto ma = csv.Has("moving_average_kN2")
                        ? csv.Numbers("moving_average_kN2")
                        : MovingAverage(csv.Numbers("objective_kN2"), 100);
    const double first = ma.front(), last = ma.back();
    t.rows.push_back({f.filename().string(), G(csv.Numbers("iteration").back(), 8), G(first),
                      G(last), G(*std::min_element(ma.begin(), ma.end())),
                      first != 0.0 ? fmt::format("{:+.1f}%", 100.0 * (last / first - 1.0)) : "-"});
  }
  s.tables.push_back(std::move(t));
  return s;
}

// ---- Plots ----

bool Exists(const fs::path& dir, const std::string& stem) {
  return fs::exists(dir / (stem + ".png"));
}

// A plot a CSV in DIR has no PNG for.
struct MissingPlot {
  PlotKind kind;
  std::vector<std::string> in;
  std::string stem;
  std::vector<std::string> labels;
};

std::vector<MissingPlot> MissingPlots(const fs::path& dir) {
  std::vector<MissingPlot> plots;
  auto add = [&](PlotKind kind, const std::vector<std::string>& in, const std::string& stem,
                 const std::vector<std::string>& labels = {}) {
    if (!Exists(dir, stem)) plots.push_back({kind, in, stem, labels});
  };
  for (const auto& f : Matching(dir, "trajectory", ".csv")) {
    const std::string suffix = f.stem().string().substr(std::string("trajectory").size());
    add(PlotKind::kTrajectory, {f.string()}, "trajectory" + suffix);
    add(PlotKind::kCouplers, {f.string()}, "couplers" + suffix);
  }
  std::vector<std::string> curves, labels;
  for (const auto& f : Matching(dir, "convergence", ".csv")) {
    curves.push_back(f.string());
    std::string label = f.stem().string().substr(std::string("convergence").size());
    labels.push_back(label.empty() ? "objective" : label.substr(label[0] == '_' ? 1 : 0));
  }
  if (!curves.empty()) add(PlotKind::kConvergence, curves, "convergence", labels);
  if (fs::exists(dir / "runs.csv"))
    add(PlotKind::kDistribution, {(dir / "runs.csv").string()}, "distribution");
  return plots;
}

// Draws the missing plots. Returns warnings instead of failing.
std::vector<std::string> MakeMissingPlots(const fs::path& dir, const Scenario* sc) {
  std::vector<std::string> warnings;
  for (const MissingPlot& p : MissingPlots(dir)) {
    PlotOptions o;
    o.out_dir = dir.string();
    o.stem = p.stem;
    try {
      MakePlot(p.kind, p.in, sc, o, p.labels);
    } catch (const std::exception& e) {
      warnings.push_back(fmt::format("{}.png not drawn: {}", p.stem, e.what()));
    }
  }
  return warnings;
}

std::string NothingToReport(const std::string& dir) {
  return fmt::format(
      "{}: nothing to report (no summary.json, evaluation.csv, trajectory*.csv, "
      "convergence*.csv, summary*.txt or *.png)",
      dir);
}

std::string Caption(const std::string& stem) {
  if (StartsWith(stem, "trajectory"))
    return "Speed of each group against position, with the speed limit at the head (black) and "
           "the lowest limit anywhere under the train (red dashed); grade profile with curves; "
           "each group's air-brake notch.";
  if (StartsWith(stem, "couplers"))
    return "Inter-group coupler forces against time (positive: tension, negative: compression).";
  if (StartsWith(stem, "convergence"))
    return "Objective of each training iteration (dots) and its moving average (line).";
  if (StartsWith(stem, "distribution"))
    return "Monte Carlo objective per method: box = quartiles and median, whiskers = 1.5 IQR, "
           "dots = runs, diamond = mean.";
  return stem;
}

int Rank(const std::string& stem) {
  const char* order[] = {"distribution", "convergence", "trajectory", "couplers"};
  for (int i = 0; i < 4; ++i)
    if (StartsWith(stem, order[i])) return i;
  return 4;
}

Section FiguresSection(const fs::path& dir) {
  Section s{"Plots", "", {}, {}, {}};
  auto pngs = Matching(dir, "", ".png");
  std::stable_sort(pngs.begin(), pngs.end(), [](const fs::path& a, const fs::path& b) {
    return Rank(a.stem().string()) < Rank(b.stem().string());
  });
  for (const auto& p : pngs) {
    const std::string stem = p.stem().string();
    const bool svg = fs::exists(dir / (stem + ".svg"));
    s.figures.push_back({p.filename().string(), svg ? stem + ".svg" : "", Caption(stem)});
  }
  return s;
}

// ---- Rendering ----

bool LooksNumeric(const std::string& cell) {
  return !cell.empty() &&
         (std::isdigit(static_cast<unsigned char>(cell[0])) || cell[0] == '-' || cell[0] == '+');
}

std::string HtmlTable(const Table& t) {
  std::string h = "<table>\n<thead><tr>";
  for (const auto& c : t.header) h += "<th>" + HtmlEscape(c) + "</th>";
  h += "</tr></thead>\n<tbody>\n";
  for (const auto& row : t.rows) {
    h += "<tr>";
    for (const auto& c : row)
      h += fmt::format("<td{}>{}</td>", LooksNumeric(c) ? " class=\"num\"" : "", HtmlEscape(c));
    h += "</tr>\n";
  }
  return h + "</tbody>\n</table>\n";
}

std::string MarkdownCell(std::string s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

std::string MarkdownTable(const Table& t) {
  std::string m = "|";
  for (const auto& c : t.header) m += fmt::format(" {} |", MarkdownCell(c));
  m += "\n|";
  for (size_t i = 0; i < t.header.size(); ++i) m += i == 0 ? "---|" : "---:|";
  m += "\n";
  for (const auto& row : t.rows) {
    m += "|";
    for (const auto& c : row) m += fmt::format(" {} |", MarkdownCell(c));
    m += "\n";
  }
  return m + "\n";
}

constexpr const char* kCss = R"(
body { font-family: "DejaVu Sans", "Segoe UI", Arial, sans-serif; margin: 2em auto; max-width: 1320px;
       color: #222; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.6em; border-bottom: 2px solid #1f77b4; padding-bottom: .2em; }
h2 { font-size: 1.25em; margin-top: 1.8em; color: #1f4e79; }
.meta { color: #666; font-size: .9em; }
.note { color: #444; font-size: .92em; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: .92em; }
th, td { border: 1px solid #ccc; padding: .3em .6em; }
th { background: #eef3f8; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr:nth-child(even) td { background: #fafafa; }
figure { margin: 1.2em 0 2em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; margin-top: .3em; }
pre { background: #f6f6f6; padding: .6em; overflow-x: auto; font-size: .85em; }
.warn { color: #a94400; }
)";

// Sets <body data-images-loaded="loaded/total"> once the page has loaded (checked by
// the headless-browser test; harmless otherwise).
constexpr const char* kImageCheck =
    "<script>window.addEventListener('load',function(){var n=0,i;"
    "for(i=0;i<document.images.length;i++){var m=document.images[i];"
    "if(m.complete&&m.naturalWidth>0)n++;}"
    "document.body.setAttribute('data-images-loaded',n+'/'+document.images.length);});"
    "</script>\n";

std::string Html(const std::string& title, const std::string& meta,
                 const std::vector<Section>& sections, const fs::path& dir,
                 const std::vector<std::string>& warnings) {
  std::string h = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<title>{}</title>\n<style>{}</style>\n{}</head>\n<body>\n<h1>{}</h1>\n"
      "<p class=\"meta\">{}</p>\n",
      HtmlEscape(title), kCss, kImageCheck, HtmlEscape(title), HtmlEscape(meta));
  for (const auto& w : warnings) h += "<p class=\"warn\">" + HtmlEscape(w) + "</p>\n";
  for (const auto& s : sections) {
    if (s.tables.empty() && s.figures.empty() && s.pre.empty()) continue;
    h += "<h2>" + HtmlEscape(s.title) + "</h2>\n";
    if (!s.note.empty()) h += "<p class=\"note\">" + HtmlEscape(s.note) + "</p>\n";
    for (const auto& t : s.tables) h += HtmlTable(t);
    if (!s.pre.empty()) h += "<pre>" + HtmlEscape(s.pre) + "</pre>\n";
    for (const auto& f : s.figures) {
      h += fmt::format("<figure id=\"{}\">\n<img alt=\"{}\" src=\"data:image/png;base64,{}\">\n",
                       HtmlEscape(f.file), HtmlEscape(f.file), Base64(ReadText(dir / f.file)));
      h += "<figcaption>" + HtmlEscape(f.caption);
      if (!f.svg.empty()) h += fmt::format(" <a href=\"{}\">SVG</a>", HtmlEscape(f.svg));
      h += "</figcaption>\n</figure>\n";
    }
  }
  return h + "</body>\n</html>\n";
}

std::string Markdown(const std::string& title, const std::string& meta,
                     const std::vector<Section>& sections,
                     const std::vector<std::string>& warnings) {
  std::string m = "# " + title + "\n\n" + meta + "\n\n";
  for (const auto& w : warnings) m += "> warning: " + w + "\n\n";
  for (const auto& s : sections) {
    if (s.tables.empty() && s.figures.empty() && s.pre.empty()) continue;
    m += "## " + s.title + "\n\n";
    if (!s.note.empty()) m += s.note + "\n\n";
    for (const auto& t : s.tables) m += MarkdownTable(t);
    if (!s.pre.empty()) m += "```\n" + s.pre + "```\n\n";
    for (const auto& f : s.figures)
      m += fmt::format("![{}]({})\n\n*{}*{}\n\n", f.file, f.file, f.caption,
                       f.svg.empty() ? "" : fmt::format(" ([SVG]({}))", f.svg));
  }
  return m;
}

std::string Now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S %Z", &tm);
  return buf;
}

void WriteFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  if (!out || !(out << text)) throw InputError(fmt::format("{}: cannot write", p.string()));
}

}  // namespace

std::string Base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    std::uint32_t v = 0;
    for (size_t k = 0; k < 3; ++k)
      v = (v << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (size_t k = 0; k < 4; ++k) out += k <= n ? kAlphabet[(v >> (18 - 6 * k)) & 0x3f] : '=';
  }
  return out;
}

std::string HtmlEscape(std::string_view text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

ReportFiles WriteReport(const ReportOptions& o) {
  const fs::path dir(o.dir);
  if (!fs::is_directory(dir)) throw InputError(fmt::format("{}: not a directory", o.dir));
  ReportFiles files;
  if (o.make_missing_plots) files.warnings = MakeMissingPlots(dir, o.scenario);
  std::vector<Section> sections;
  if (auto s = SummaryJsonSection(dir)) sections.push_back(std::move(*s));
  if (auto s = EvaluationSection(dir)) sections.push_back(std::move(*s));
  if (auto s = ConvergenceSection(dir)) sections.push_back(std::move(*s));
  if (auto s = TrajectorySection(dir)) sections.push_back(std::move(*s));
  for (const auto& p : Matching(dir, "summary", ".txt"))
    if (auto s = SummaryTextSection(p)) sections.push_back(std::move(*s));
  sections.push_back(FiguresSection(dir));
  if (sections.size() == 1 && sections.back().figures.empty())
    throw InputError(NothingToReport(o.dir));
  for (const auto& f : sections.back().figures) files.images.push_back((dir / f.file).string());
  fs::path where = fs::absolute(dir).lexically_normal();
  if (where.filename().empty()) where = where.parent_path();  // "out/" -> "out"
  const std::string title =
      o.title.empty() ? "hhadp report: " + where.filename().string() : o.title;
  const std::string meta =
      fmt::format("Generated {} by hhadp {} from {}", Now(), kVersion, where.string());
  files.html = (dir / o.html_name).string();
  files.markdown = (dir / o.markdown_name).string();
  WriteFile(files.html, Html(title, meta, sections, dir, files.warnings));
  WriteFile(files.markdown, Markdown(title, meta, sections, files.warnings));
  return files;
}

ReportPlan PlanReport(const ReportOptions& o) {
  const fs::path dir(o.dir);
  if (!fs::is_directory(dir)) throw InputError(fmt::format("{}: not a directory", o.dir));
  ReportPlan plan;
  for (const char* name : {"summary.json", "evaluation.csv", "runs.csv"})
    if (fs::is_regular_file(dir / name)) plan.inputs.push_back((dir / name).string());
  for (const auto& [prefix, ext] :
       {std::pair{"convergence", ".csv"}, std::pair{"trajectory", ".csv"},
        std::pair{"summary", ".txt"}, std::pair{"", ".png"}})
    for (const auto& p : Matching(dir, prefix, ext)) plan.inputs.push_back(p.string());
  if (plan.inputs.empty()) throw InputError(NothingToReport(o.dir));
  if (o.make_missing_plots)
    for (const MissingPlot& p : MissingPlots(dir)) plan.plots_to_draw.push_back(p.stem);
  plan.html = (dir / o.html_name).string();
  plan.markdown = (dir / o.markdown_name).string();
  return plan;
}

}  // namespace hhadp::report
