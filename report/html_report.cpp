#include "report/html_report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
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
  std::string caption;  // shown above the table when not empty
  std::vector<std::string> header;
  std::vector<std::string> header_keys;  // data-key of each header cell ("" for none)
  std::vector<std::vector<std::string>> rows;
  bool text = false;  // every column left-aligned (mixed text), else numbers to the right
};
struct Figure {
  std::string file;  // PNG name in DIR
  std::string svg;   // SVG twin in DIR, if any
  std::string caption;
};
// One headline number: what it is, its value with its unit, how it was obtained.
struct KeyFigure {
  std::string key;  // data-key attribute: objective, peak, arrival, violations, notches, run
  std::string label;
  std::string value;
  std::string detail;
  bool bad = false;  // a broken rule, lateness: highlighted
};
struct Section {
  std::string id;
  std::string title;
  std::string note;
  std::vector<KeyFigure> key_figures;
  std::vector<Table> tables;
  std::string pre;  // preformatted text
  std::vector<Figure> figures;
  bool folded = false;  // HTML: inside a closed <details>
  bool empty() const {
    return key_figures.empty() && tables.empty() && figures.empty() && pre.empty();
  }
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

// The trip CSVs of DIR: trajectory*.csv (simulate, drive, evaluate) and the greedy trip
// of a training run.
std::vector<fs::path> TripFiles(const fs::path& dir) {
  std::vector<fs::path> files = Matching(dir, "trajectory", ".csv");
  if (fs::is_regular_file(dir / "greedy_trajectory.csv"))
    files.push_back(dir / "greedy_trajectory.csv");
  return files;
}

std::string F(double v) {
  return FormatFigure(v);
}

std::string Percent(double fraction) {
  return fmt::format("{:.1f}%", 100.0 * fraction);
}

std::string NotchName(double kPa) {
  return kPa == 0.0 ? "release" : fmt::format("{:g} kPa", kPa);
}

std::optional<nlohmann::json> ReadSummaryJson(const fs::path& dir) {
  const fs::path p = dir / "summary.json";
  if (!fs::exists(p)) return std::nullopt;
  try {
    return nlohmann::json::parse(ReadText(p));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("{}: not valid JSON: {}", p.string(), e.what()));
  }
}

// What the page needs of the scenario: the --scenario given, else the figures a training
// run records in summary.json, else its scenario file when it is still there unchanged.
struct ScenarioFacts {
  std::optional<double> trip_time_s;
  std::vector<double> notches_kPa;
};

ScenarioFacts FactsOf(const Scenario* given, const std::optional<nlohmann::json>& summary) {
  ScenarioFacts f;
  if (given) {
    f.trip_time_s = given->trip.trip_time_s;
    f.notches_kPa = given->brake.notches_kPa;
    return f;
  }
  if (!summary || !summary->contains("scenario") || !(*summary)["scenario"].is_object()) return f;
  const nlohmann::json& sc = (*summary)["scenario"];
  if (sc.contains("trip_time_s") && sc["trip_time_s"].is_number())
    f.trip_time_s = sc["trip_time_s"].get<double>();
  if (sc.contains("notches_kPa") && sc["notches_kPa"].is_array())
    for (const auto& v : sc["notches_kPa"])
      if (v.is_number()) f.notches_kPa.push_back(v.get<double>());
  if (f.trip_time_s && !f.notches_kPa.empty()) return f;
  // Older summaries: the scenario file, if it still has the recorded hash.
  if (!sc.contains("path") || !sc["path"].is_string() || !sc.contains("hash")) return f;
  try {
    const Scenario loaded = LoadScenario(sc["path"].get<std::string>());
    if (loaded.hash != sc["hash"]) return f;
    f.trip_time_s = loaded.trip.trip_time_s;
    f.notches_kPa = loaded.brake.notches_kPa;
  } catch (const std::exception&) {  // moved, changed or unreadable: facts stay unknown
  }
  return f;
}

double Number(const nlohmann::json& j, const char* key, double fallback = 0.0) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

// ---- Results: the key figures and the comparison of methods ----

KeyFigure ArrivalFigure(double arrival_s, const ScenarioFacts& facts, const std::string& what) {
  KeyFigure k{"arrival", "Arrival", fmt::format("{} s", F(arrival_s)), what};
  if (facts.trip_time_s) {
    const double t = *facts.trip_time_s;
    k.value = fmt::format("{} s of {} s", F(arrival_s), F(t));
    k.bad = arrival_s > t;
    k.detail += arrival_s > t ? fmt::format("; {} s late", F(arrival_s - t))
                              : fmt::format("; on time, {} s to spare", F(t - arrival_s));
  } else {
    k.detail += "; trip time unknown (give --scenario)";
  }
  return k;
}

KeyFigure PeakFigure(const CsvTable& trip, const std::string& which) {
  const PeakCouplerForce peak = TripPeakCouplerForce(trip);
  return {"peak", "Peak |coupler force|", fmt::format("{} kN", F(peak.kN)),
          fmt::format("{}, {}", which, peak.definition)};
}

std::string Shares(const std::vector<double>& shares, const std::vector<double>& notches_kPa) {
  std::string out;
  for (size_t k = 0; k < shares.size(); ++k)
    out +=
        fmt::format("{}{} {}", k ? " · " : "",
                    k < notches_kPa.size() ? NotchName(notches_kPa[k]) : fmt::format("notch {}", k),
                    Percent(shares[k]));
  return out;
}

// Share of (epoch, group) decisions per notch level of a trip CSV, over `levels`.
std::vector<double> TripNotchShares(const CsvTable& trip, const std::vector<double>& levels) {
  std::vector<double> shares(levels.size(), 0.0);
  double total = 0.0;
  for (const auto& col : trip.Indexed("notch_kPa_g"))
    for (double v : trip.Numbers(col)) {
      const auto it = std::find(levels.begin(), levels.end(), v);
      if (it != levels.end()) shares[static_cast<size_t>(it - levels.begin())] += 1.0;
      total += 1.0;
    }
  for (double& s : shares) s = total > 0.0 ? s / total : 0.0;
  return shares;
}

// The notch levels of the scenario, else every level the trips used.
std::vector<double> NotchLevels(const ScenarioFacts& facts, const std::vector<CsvTable>& trips) {
  if (!facts.notches_kPa.empty()) return facts.notches_kPa;
  std::set<double> levels = {0.0};
  for (const auto& t : trips)
    for (const auto& col : t.Indexed("notch_kPa_g"))
      for (double v : t.Numbers(col)) levels.insert(v);
  return {levels.begin(), levels.end()};
}

// `rules` unknown (a trip CSV records speed margins, not rules): epochs over a limit only.
KeyFigure ViolationsFigure(std::optional<long> rules, long speed_epochs,
                           std::optional<long> fallbacks, const std::string& what) {
  const std::string epochs =
      fmt::format("{} epoch{} over a limit", speed_epochs, speed_epochs == 1 ? "" : "s");
  KeyFigure k{"violations", "Rule and speed violations", "none", what};
  if (!rules)
    k.value = speed_epochs == 0 ? "no epoch over a limit" : epochs;
  else if (*rules > 0 || speed_epochs > 0)
    k.value = fmt::format("{} rule{}, {}", *rules, *rules == 1 ? "" : "s", epochs);
  k.bad = rules.value_or(0) > 0 || speed_epochs > 0;
  if (fallbacks)
    k.detail +=
        fmt::format("; {} table fallback decision{}", *fallbacks, *fallbacks == 1 ? "" : "s");
  return k;
}

// A training run: summary.json "greedy" and the greedy trip's CSV.
std::vector<KeyFigure> TrainingFigures(const fs::path& dir, const nlohmann::json& j,
                                       const ScenarioFacts& facts) {
  std::vector<KeyFigure> out;
  if (!j.contains("greedy") || !j["greedy"].is_object()) return out;
  const nlohmann::json& g = j["greedy"];
  const int trips = static_cast<int>(Number(g, "trips", 1));
  const std::string of_trips =
      trips == 1 ? "the greedy trip" : fmt::format("{} greedy trips", trips);
  out.push_back(
      {"objective", "Objective", fmt::format("{} kN²", F(Number(g, "objective_mean_kN2"))),
       trips == 1
           ? "Σ C_t of the greedy trip"
           : fmt::format("mean Σ C_t of {} greedy trips (min {}, max {})", trips,
                         F(Number(g, "objective_min_kN2")), F(Number(g, "objective_max_kN2")))});
  if (fs::is_regular_file(dir / "greedy_trajectory.csv"))
    out.push_back(PeakFigure(ReadCsv((dir / "greedy_trajectory.csv").string()),
                             trips == 1 ? "greedy trip" : "greedy trip 0"));
  out.push_back(ArrivalFigure(Number(g, "latest_arrival_s"), facts,
                              trips == 1 ? "the greedy trip" : "latest of " + of_trips));
  out.push_back(ViolationsFigure(static_cast<long>(Number(g, "rule_violations")),
                                 static_cast<long>(Number(g, "speed_violation_epochs")),
                                 static_cast<long>(Number(g, "fallbacks")),
                                 "rules of any kind (lateness included) and epochs over a speed "
                                 "limit in " +
                                     of_trips));
  if (g.contains("notch_share") && g["notch_share"].is_array()) {
    std::vector<double> shares;
    for (const auto& v : g["notch_share"]) shares.push_back(v.is_number() ? v.get<double>() : 0.0);
    out.push_back({"notches", "Notch shares", Shares(shares, facts.notches_kPa),
                   "share of decisions per notch, " + of_trips});
  }
  std::string run = fmt::format("{:.0f} iterations", Number(j, "iterations"));
  if (j.contains("algorithm") && j["algorithm"].is_string())
    run += " (" + j["algorithm"].get<std::string>() + ")";
  std::string detail;
  if (j.contains("scenario") && j["scenario"].is_object() && j["scenario"].contains("name") &&
      j["scenario"]["name"].is_string())
    detail = "scenario " + j["scenario"]["name"].get<std::string>();
  if (j.contains("training") && j["training"].contains("wall_time_s") &&
      j["training"]["wall_time_s"].is_number())
    detail += fmt::format("{}{} s of training", detail.empty() ? "" : "; ",
                          F(j["training"]["wall_time_s"].get<double>()));
  if (j.contains("exported_table") && j["exported_table"].contains("source") &&
      j["exported_table"]["source"].is_string())
    detail += fmt::format("{}exported table: {}", detail.empty() ? "" : "; ",
                          j["exported_table"]["source"].get<std::string>());
  out.push_back({"run", "Training", run, detail});
  if (j.contains("convergence") && j["convergence"].is_object()) {
    const nlohmann::json& c = j["convergence"];
    const bool yes =
        c.contains("converged") && c["converged"].is_boolean() && c["converged"].get<bool>();
    out.push_back(
        {"converged", "Converged",
         yes ? fmt::format("yes, at path {:.0f}", Number(c, "converged_at_path")) : "no",
         fmt::format("{:.0f} convergence tests, every {:.0f} paths, of {:.0f} greedy trips "
                     "each; last policy change {:.1f} %",
                     Number(c, "checks"), Number(c, "every_paths"), Number(c, "trips"),
                     100.0 * Number(c, "last_policy_change"))});
  }
  return out;
}

// A single trip (simulate, drive): its CSV alone.
std::vector<KeyFigure> TripFigures(const fs::path& csv_path, const ScenarioFacts& facts) {
  const CsvTable t = ReadCsv(csv_path.string());
  if (t.rows() == 0) return {};
  const std::string file = csv_path.filename().string();
  double objective = 0.0;
  for (double c : t.Numbers("cost_kN2")) objective += c;
  long over = 0;
  if (t.Has("speed_margin_kmh"))
    for (double m : t.Numbers("speed_margin_kmh")) over += m < 0.0;
  const std::vector<double> levels = NotchLevels(facts, {t});
  std::vector<KeyFigure> out;
  out.push_back({"objective", "Objective", fmt::format("{} kN²", F(objective)),
                 "Σ C_t over the epochs of " + file});
  out.push_back(PeakFigure(t, file));
  out.push_back(
      ArrivalFigure(t.Numbers("time_s").back(), facts, "end of the last epoch of " + file));
  out.push_back(ViolationsFigure(
      std::nullopt, over, std::nullopt,
      "epochs over a speed limit in " + file + " (other rules: the run's summary)"));
  out.push_back({"notches", "Notch shares", Shares(TripNotchShares(t, levels), levels),
                 "share of epochs × groups per notch in " + file});
  return out;
}

// Cell `name` of row r, "–" when the CSV lacks the column.
struct Row {
  const CsvTable& csv;
  size_t r;
  std::string cell(const char* name) const {
    const int c = csv.Column(name);
    return c < 0 ? "–" : csv.cells[r][static_cast<size_t>(c)];
  }
  std::optional<double> number(const char* name) const {
    if (!csv.Has(name)) return std::nullopt;
    return csv.Numbers(name)[r];
  }
  std::string fig(const char* name) const {
    const auto v = number(name);
    return v ? F(*v) : "–";
  }
};

// evaluation.csv: the comparison every evaluation is for, its key columns first.
std::optional<Table> ComparisonTable(const fs::path& dir, const ScenarioFacts& facts) {
  const fs::path p = dir / "evaluation.csv";
  if (!fs::exists(p)) return std::nullopt;
  const CsvTable csv = ReadCsv(p.string());
  const auto methods = csv.Strings("method");
  // Notch shares of run 0 where the evaluation kept its trajectory.
  std::vector<CsvTable> trips;
  std::vector<int> trip_of(methods.size(), -1);
  for (size_t r = 0; r < methods.size(); ++r) {
    const fs::path t = dir / ("trajectory_" + methods[r] + ".csv");
    if (!fs::is_regular_file(t)) continue;
    trip_of[r] = static_cast<int>(trips.size());
    trips.push_back(ReadCsv(t.string()));
  }
  const std::vector<double> levels = NotchLevels(facts, trips);
  std::string level_names;
  for (size_t k = 0; k < levels.size(); ++k)
    level_names +=
        (k ? " / " : "") + (levels[k] == 0.0 ? "release" : fmt::format("{:g}", levels[k]));
  Table t;
  t.caption = fmt::format("{} Monte Carlo runs per method on common disturbance paths",
                          csv.rows() ? Row{csv, 0}.cell("runs") : "0");
  t.header = {"method",
              "mean objective (kN²)",
              "vs first",
              "peak |coupler force| (kN), max over runs",
              facts.trip_time_s
                  ? fmt::format("arrival mean / max (s), trip time {} s", F(*facts.trip_time_s))
                  : "arrival mean / max (s)",
              "late runs",
              "rule violations",
              "runs over a speed limit",
              "notch changes (mean)"};
  t.header_keys = {"", "objective", "", "peak", "arrival", "", "violations", "", ""};
  if (!trips.empty()) {
    t.header.push_back(fmt::format("notch shares, run 0 (% {} kPa)", level_names));
    t.header_keys.push_back("notches");
  }
  const auto mean = csv.Numbers("mean_objective_kN2");
  for (size_t r = 0; r < csv.rows(); ++r) {
    const Row row{csv, r};
    std::vector<std::string> cells = {
        row.cell("method"),
        F(mean[r]),
        mean[0] > 0 ? fmt::format("{:+.1f}%", 100.0 * (mean[r] / mean[0] - 1.0)) : "–",
        row.fig("max_peak_coupler_kN"),
        fmt::format("{} / {}", row.fig("mean_arrival_time_s"), row.fig("max_arrival_time_s")),
        fmt::format("{} / {}", row.cell("late_runs"), row.cell("runs")),
        row.cell("rule_violations"),
        fmt::format("{} / {}", row.cell("runs_with_speed_violation"), row.cell("runs")),
        row.fig("mean_notch_changes")};
    if (!trips.empty()) {
      std::string shares = "–";
      if (trip_of[r] >= 0) {
        shares.clear();
        for (double s : TripNotchShares(trips[static_cast<size_t>(trip_of[r])], levels))
          shares += fmt::format("{}{:.0f}", shares.empty() ? "" : " / ", 100.0 * s);
      }
      cells.push_back(shares);
    }
    t.rows.push_back(std::move(cells));
  }
  return t;
}

std::optional<Section> ResultsSection(const fs::path& dir,
                                      const std::optional<nlohmann::json>& summary,
                                      const ScenarioFacts& facts) {
  Section s;
  s.id = "results";
  s.title = "Results";
  if (summary) s.key_figures = TrainingFigures(dir, *summary, facts);
  if (auto t = ComparisonTable(dir, facts)) {
    s.note =
        "Objective: Σ C_t over a trip in kN² (MODEL.md §6); \"vs first\" compares mean "
        "objectives with the first method. Peak |coupler force|: max over all couplers and "
        "integration sub-steps.";
    s.tables.push_back(std::move(*t));
  }
  const auto trips = TripFiles(dir);
  if (s.empty() && trips.size() == 1) s.key_figures = TripFigures(trips.front(), facts);
  if (s.empty()) return std::nullopt;
  return s;
}

// ---- Details below the plots ----

std::optional<Section> EvaluationDetailsSection(const fs::path& dir) {
  const fs::path p = dir / "evaluation.csv";
  if (!fs::exists(p)) return std::nullopt;
  const CsvTable csv = ReadCsv(p.string());
  Section s;
  s.id = "evaluation";
  s.title = "Monte Carlo details (paper Table 2)";
  s.note = "The rest of evaluation.csv: the spread of the objective and the coupler forces.";
  Table t{"",
          {"method", "spec", "model", "runs", "min objective (kN²)", "max objective (kN²)",
           "std objective (kN²)", "RMS coupler (kN), mean", "peak coupler (kN), mean",
           "worst speed margin (km/h)", "epochs over a limit", "fallbacks"},
          {},
          {}};
  for (size_t r = 0; r < csv.rows(); ++r) {
    const Row row{csv, r};
    t.rows.push_back({row.cell("method"), row.cell("spec"), row.cell("model"), row.cell("runs"),
                      row.fig("min_objective_kN2"), row.fig("max_objective_kN2"),
                      row.fig("std_objective_kN2"), row.fig("mean_rms_coupler_kN"),
                      row.fig("mean_peak_coupler_kN"), row.fig("min_speed_margin_kmh"),
                      row.cell("speed_violation_epochs"), row.cell("fallbacks")});
  }
  s.tables.push_back(std::move(t));
  return s;
}

// "objective              5.1e+06 kN^2 (...)" lines -> a table; indented lines -> pre.
std::optional<Section> SummaryTextSection(const fs::path& p) {
  Section s;
  s.title = fmt::format("Trip summary ({})", p.filename().string());
  Table t{"", {"quantity", "value"}, {}, {}};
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

// One row per trip CSV.
std::optional<Section> TripsSection(const fs::path& dir) {
  const auto files = TripFiles(dir);
  if (files.empty()) return std::nullopt;
  Section s;
  s.id = "trips";
  s.title = "Trips";
  s.note =
      "Per-epoch trajectories in this directory (one row per CSV file). Peak |coupler force|: "
      "max over all couplers and integration sub-steps.";
  Table t{"",
          {"file", "epochs", "end time (s)", "objective (kN²)", "peak |coupler force| (kN)",
           "max speed (km/h)", "min margin to limit (km/h)", "notch changes"},
          {},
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
    t.rows.push_back({f.filename().string(), std::to_string(csv.rows()),
                      F(csv.Numbers("time_s").back()), F(objective),
                      F(TripPeakCouplerForce(csv).kN), F(vmax),
                      F(*std::min_element(margin.begin(), margin.end())), std::to_string(changes)});
  }
  s.tables.push_back(std::move(t));
  return s;
}

std::optional<Section> ConvergenceSection(const fs::path& dir) {
  const auto files = Matching(dir, "convergence", ".csv");
  if (files.empty()) return std::nullopt;
  Section s;
  s.id = "learning";
  s.title = "Learning";
  s.note = "Objective per training iteration (Σ C_t of the sample path, kN²).";
  Table t{"",
          {"file", "iterations", "first moving average (kN²)", "last moving average (kN²)",
           "lowest moving average (kN²)", "change"},
          {},
          {}};
  for (const auto& f : files) {
    const CsvTable csv = ReadCsv(f.string());
    if (csv.rows() == 0) continue;
    const auto ma = csv.Has("moving_average_kN2")
                        ? csv.Numbers("moving_average_kN2")
                        : MovingAverage(csv.Numbers("objective_kN2"), 100);
    const double first = ma.front(), last = ma.back();
    t.rows.push_back({f.filename().string(), fmt::format("{:.0f}", csv.Numbers("iteration").back()),
                      F(first), F(last), F(*std::min_element(ma.begin(), ma.end())),
                      first != 0.0 ? fmt::format("{:+.1f}%", 100.0 * (last / first - 1.0)) : "–"});
  }
  s.tables.push_back(std::move(t));
  return s;
}

// ---- Configuration: summary.json, readable ----

// A JSON value in one cell: figures rounded, long arrays summarised by count and range
// ("141 edges, 35 … 85 km/h", the unit from a sibling "unit" field).
std::string JsonCell(const nlohmann::json& v, const std::string& name, const std::string& unit) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number_float()) return F(v.get<double>());
  if (v.is_array()) {
    const bool numbers =
        std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) { return e.is_number(); });
    if (numbers && v.size() > 8)
      return fmt::format("{} {}, {} … {}{}", v.size(), name.empty() ? "values" : name,
                         F(v.front().get<double>()), F(v.back().get<double>()),
                         unit.empty() ? "" : " " + unit);
    std::string out = "[";
    for (size_t i = 0; i < v.size(); ++i) {
      if (i) out += ", ";
      out += JsonCell(v[i], "", "");
    }
    return out + "]";
  }
  return v.dump();
}

void FlattenJson(const nlohmann::json& j, const std::string& key, const std::string& name,
                 const std::string& unit, Table& t) {
  const bool nested_array =
      j.is_array() && std::any_of(j.begin(), j.end(), [](const nlohmann::json& e) {
        return e.is_object() || e.is_array();
      });
  if (j.is_object() && !j.empty()) {
    const std::string inner_unit =
        j.contains("unit") && j["unit"].is_string() ? j["unit"].get<std::string>() : "";
    for (auto it = j.begin(); it != j.end(); ++it)
      FlattenJson(it.value(), key.empty() ? it.key() : key + "." + it.key(), it.key(), inner_unit,
                  t);
  } else if (nested_array) {
    for (size_t i = 0; i < j.size(); ++i)
      FlattenJson(j[i], fmt::format("{}[{}]", key, i), name, unit, t);
  } else {
    t.rows.push_back({key, JsonCell(j, name, unit)});
  }
}

std::optional<Section> ConfigurationSection(const std::optional<nlohmann::json>& summary) {
  if (!summary) return std::nullopt;
  Section s;
  s.id = "configuration";
  s.title = "Configuration";
  s.note =
      "Everything summary.json records: scenario, aggregation, learner settings and run "
      "figures (numbers to 4 significant digits, long arrays by count and range).";
  s.folded = true;
  Table run{"run", {"field", "value"}, {}, {}, true};
  for (auto it = summary->begin(); it != summary->end(); ++it) {
    if (it.value().is_object()) {
      Table t{it.key(), {"field", "value"}, {}, {}, true};
      FlattenJson(it.value(), "", it.key(), "", t);
      s.tables.push_back(std::move(t));
    } else {
      FlattenJson(it.value(), it.key(), it.key(), "", run);
    }
  }
  if (!run.rows.empty()) s.tables.insert(s.tables.begin(), std::move(run));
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
  const auto trajectories = Matching(dir, "trajectory", ".csv");
  for (const auto& f : trajectories) {
    const std::string suffix = f.stem().string().substr(std::string("trajectory").size());
    add(PlotKind::kTrajectory, {f.string()}, "trajectory" + suffix);
    add(PlotKind::kCouplers, {f.string()}, "couplers" + suffix);
  }
  // A training run's greedy trip: its plots have the stems training gives them.
  const fs::path greedy = dir / "greedy_trajectory.csv";
  if (fs::is_regular_file(greedy) && !fs::exists(dir / "trajectory.csv")) {
    add(PlotKind::kTrajectory, {greedy.string()}, "trajectory");
    add(PlotKind::kCouplers, {greedy.string()}, "couplers");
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
      "greedy_trajectory.csv, convergence*.csv, summary*.txt or *.png)",
      dir);
}

std::string Caption(const std::string& stem) {
  if (StartsWith(stem, "trajectory"))
    return "Speed of each group against position, with the speed limit at the head (black) and "
           "the lowest limit anywhere under the train (red dashed); grade profile with curves; "
           "each group's air-brake notch.";
  if (StartsWith(stem, "couplers"))
    return "Inter-group coupler forces against time (positive: tension, negative: compression), "
           "sampled at the end of each decision epoch; the grey band is ± the largest |f| inside "
           "each epoch (all couplers, integration sub-steps), whose maximum is the peak in the "
           "title.";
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
  Section s;
  s.id = "plots";
  s.title = "Plots";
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
  std::string h;
  if (!t.caption.empty()) h += "<h3>" + HtmlEscape(t.caption) + "</h3>\n";
  h += "<table>\n<thead><tr>";
  for (size_t i = 0; i < t.header.size(); ++i) {
    const std::string key = i < t.header_keys.size() ? t.header_keys[i] : "";
    h += key.empty() ? "<th>" : fmt::format("<th data-key=\"{}\">", HtmlEscape(key));
    h += HtmlEscape(t.header[i]) + "</th>";
  }
  h += "</tr></thead>\n<tbody>\n";
  for (const auto& row : t.rows) {
    h += "<tr>";
    for (const auto& c : row)
      h += fmt::format("<td{}>{}</td>", !t.text && LooksNumeric(c) ? " class=\"num\"" : "",
                       HtmlEscape(c));
    h += "</tr>\n";
  }
  return h + "</tbody>\n</table>\n";
}

std::string HtmlKeyFigures(const std::vector<KeyFigure>& figures) {
  std::string h = "<div class=\"key-figures\">\n";
  for (const auto& k : figures)
    h += fmt::format(
        "<div class=\"kf{}\" data-key=\"{}\"><div class=\"kf-label\">{}</div>"
        "<div class=\"kf-value\">{}</div><div class=\"kf-detail\">{}</div></div>\n",
        k.bad ? " bad" : "", HtmlEscape(k.key), HtmlEscape(k.label), HtmlEscape(k.value),
        HtmlEscape(k.detail));
  return h + "</div>\n";
}

std::string MarkdownCell(std::string s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

std::string MarkdownTable(const Table& t) {
  std::string m = t.caption.empty() ? "" : "### " + t.caption + "\n\n";
  m += "|";
  for (const auto& c : t.header) m += fmt::format(" {} |", MarkdownCell(c));
  m += "\n|";
  for (size_t i = 0; i < t.header.size(); ++i) m += i == 0 || t.text ? "---|" : "---:|";
  m += "\n";
  for (const auto& row : t.rows) {
    m += "|";
    for (const auto& c : row) m += fmt::format(" {} |", MarkdownCell(c));
    m += "\n";
  }
  return m + "\n";
}

std::string MarkdownKeyFigures(const std::vector<KeyFigure>& figures) {
  Table t{"", {"", "value", "how"}, {}, {}, true};
  for (const auto& k : figures)
    t.rows.push_back({"**" + k.label + "**", k.bad ? "**" + k.value + "**" : k.value, k.detail});
  return MarkdownTable(t);
}

constexpr const char* kCss = R"(
body { font-family: "DejaVu Sans", "Segoe UI", Arial, sans-serif; margin: 1.2em auto; max-width: 1320px;
       color: #222; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.5em; border-bottom: 2px solid #1f77b4; padding-bottom: .2em; margin: 0 0 .2em; }
h2 { font-size: 1.25em; margin-top: 1.6em; color: #1f4e79; }
#results h2 { margin-top: .6em; }
h3 { font-size: 1em; margin: 1em 0 .3em; color: #333; }
.meta { color: #666; font-size: .85em; margin: 0; }
.note { color: #444; font-size: .92em; }
.key-figures { display: grid; grid-template-columns: repeat(auto-fit, minmax(220px, 1fr));
               gap: .6em; margin: .6em 0 1em; }
.kf { border: 1px solid #cfd8e3; border-left: 4px solid #1f77b4; padding: .45em .7em;
      background: #f7fafd; }
.kf.bad { border-left-color: #c0392b; background: #fdf4f3; }
.kf-label { font-size: .8em; color: #555; text-transform: uppercase; letter-spacing: .03em; }
.kf-value { font-size: 1.35em; font-weight: bold; font-variant-numeric: tabular-nums; }
.kf-detail { font-size: .78em; color: #555; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: .92em; }
th, td { border: 1px solid #ccc; padding: .3em .6em; }
th { background: #eef3f8; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr:nth-child(even) td { background: #fafafa; }
figure { margin: 1.2em 0 2em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; margin-top: .3em; }
details > summary { cursor: pointer; color: #1f4e79; }
pre { background: #f6f6f6; padding: .6em; overflow-x: auto; font-size: .85em; }
.warn { color: #a94400; }
)";

// Once the page has loaded, records on <body> what the headless-browser test checks
// (harmless otherwise): data-images-loaded="loaded/total", data-viewport="width x
// height" and data-key-boxes="key:top:bottom;..." with the viewport position of every
// element that carries a key figure (data-key).
constexpr const char* kLoadCheck =
    "<script>window.addEventListener('load',function(){var n=0,i,b=[];"
    "for(i=0;i<document.images.length;i++){var m=document.images[i];"
    "if(m.complete&&m.naturalWidth>0)n++;}"
    "document.body.setAttribute('data-images-loaded',n+'/'+document.images.length);"
    "document.body.setAttribute('data-viewport',window.innerWidth+'x'+window.innerHeight);"
    "var k=document.querySelectorAll('[data-key]');"
    "for(i=0;i<k.length;i++){var r=k[i].getBoundingClientRect();"
    "b.push(k[i].getAttribute('data-key')+':'+Math.round(r.top)+':'+Math.round(r.bottom));}"
    "document.body.setAttribute('data-key-boxes',b.join(';'));});"
    "</script>\n";

std::string HtmlSection(const Section& s, const fs::path& dir) {
  std::string body;
  if (!s.note.empty()) body += "<p class=\"note\">" + HtmlEscape(s.note) + "</p>\n";
  if (!s.key_figures.empty()) body += HtmlKeyFigures(s.key_figures);
  for (const auto& t : s.tables) body += HtmlTable(t);
  if (!s.pre.empty()) body += "<pre>" + HtmlEscape(s.pre) + "</pre>\n";
  for (const auto& f : s.figures) {
    body += fmt::format("<figure id=\"{}\">\n<img alt=\"{}\" src=\"data:image/png;base64,{}\">\n",
                        HtmlEscape(f.file), HtmlEscape(f.file), Base64(ReadText(dir / f.file)));
    body += "<figcaption>" + HtmlEscape(f.caption);
    if (!f.svg.empty()) body += fmt::format(" <a href=\"{}\">SVG</a>", HtmlEscape(f.svg));
    body += "</figcaption>\n</figure>\n";
  }
  const std::string id = s.id.empty() ? "" : fmt::format(" id=\"{}\"", HtmlEscape(s.id));
  if (s.folded)
    return fmt::format(
        "<section{}>\n<h2>{}</h2>\n<details>\n<summary>Show the {} table{}</summary>\n{}"
        "</details>\n</section>\n",
        id, HtmlEscape(s.title), s.tables.size(), s.tables.size() == 1 ? "" : "s", body);
  return fmt::format("<section{}>\n<h2>{}</h2>\n{}</section>\n", id, HtmlEscape(s.title), body);
}

std::string Html(const std::string& title, const std::string& meta,
                 const std::vector<Section>& sections, const fs::path& dir,
                 const std::vector<std::string>& warnings) {
  std::string h = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<title>{}</title>\n<style>{}</style>\n{}</head>\n<body>\n<h1>{}</h1>\n"
      "<p class=\"meta\">{}</p>\n",
      HtmlEscape(title), kCss, kLoadCheck, HtmlEscape(title), HtmlEscape(meta));
  for (const auto& w : warnings) h += "<p class=\"warn\">" + HtmlEscape(w) + "</p>\n";
  for (const auto& s : sections)
    if (!s.empty()) h += HtmlSection(s, dir);
  return h + "</body>\n</html>\n";
}

std::string Markdown(const std::string& title, const std::string& meta,
                     const std::vector<Section>& sections,
                     const std::vector<std::string>& warnings) {
  std::string m = "# " + title + "\n\n" + meta + "\n\n";
  for (const auto& w : warnings) m += "> warning: " + w + "\n\n";
  for (const auto& s : sections) {
    if (s.empty()) continue;
    m += "## " + s.title + "\n\n";
    if (!s.note.empty()) m += s.note + "\n\n";
    if (!s.key_figures.empty()) m += MarkdownKeyFigures(s.key_figures);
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
  const std::optional<nlohmann::json> summary = ReadSummaryJson(dir);
  const ScenarioFacts facts = FactsOf(o.scenario, summary);
  // What an engineer asks first, then the plots, then the details and the configuration.
  std::vector<Section> sections;
  if (auto s = ResultsSection(dir, summary, facts)) sections.push_back(std::move(*s));
  sections.push_back(FiguresSection(dir));
  const std::vector<Figure> figures = sections.back().figures;
  if (auto s = EvaluationDetailsSection(dir)) sections.push_back(std::move(*s));
  if (auto s = ConvergenceSection(dir)) sections.push_back(std::move(*s));
  if (auto s = TripsSection(dir)) sections.push_back(std::move(*s));
  for (const auto& p : Matching(dir, "summary", ".txt"))
    if (auto s = SummaryTextSection(p)) sections.push_back(std::move(*s));
  if (auto s = ConfigurationSection(summary)) sections.push_back(std::move(*s));
  if (std::all_of(sections.begin(), sections.end(), [](const Section& s) { return s.empty(); }))
    throw InputError(NothingToReport(o.dir));
  for (const auto& f : figures) files.images.push_back((dir / f.file).string());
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
  for (const char* name : {"summary.json", "evaluation.csv", "runs.csv", "greedy_trajectory.csv"})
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
