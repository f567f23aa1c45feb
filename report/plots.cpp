#include "report/plots.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <fmt/format.h>

#include "common/error.h"
#include "common/track.h"
#include "common/units.h"
#include "report/gnuplot.h"

namespace hhadp::report {
namespace {

// Colours of groups 1..8 (lead first) and of the methods in box plots.
const char* const kSeries[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd",
                               "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"};
std::string SeriesColor(size_t i) {
  return kSeries[i % std::size(kSeries)];
}
// "#1f77b4" -> "#801f77b4" (gnuplot's #AARRGGBB: AA = transparency).
std::string Faded(const std::string& rgb, const char* alpha = "80") {
  std::string out = "#";
  out += alpha;
  out += rgb.substr(1);
  return out;
}

// Every text of a script, fixed or not, is an inert single-quoted string (gnuplot.h).
std::string Q(const std::string& s) {
  return GnuplotString(s);
}

// `word` as one POSIX shell word, for the re-render hint a user may paste into a shell.
std::string ShellWord(const std::string& word) {
  const bool plain = std::all_of(word.begin(), word.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
  const std::string path = !word.empty() && word[0] == '-' ? "./" + word : word;
  if (plain) return path;
  std::string out = "'";
  for (char c : path) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Integers exactly (colours, indices), other values to 7 significant digits.
std::string Num(double v) {
  if (!std::isfinite(v)) return "NaN";
  if (v == std::floor(v) && std::abs(v) < 1e15) return fmt::format("{:.0f}", v);
  return fmt::format("{:.7g}", v);
}

// Accumulates a script: preamble, datablocks, commands.
class Script {
 public:
  Script(const std::string& kind, const std::string& stem, int width_px, int height_px,
         const std::string& title) {
    const std::string script = ShellWord(stem + ".gp");
    text_ += fmt::format(
        "# hhadp {} plot: {}\n"
        "# {}\n"
        "if (!exists('term')) term = 'png'\n"
        "if (term eq 'svg') {{\n"
        "  set terminal svg size {},{} dynamic font 'DejaVu Sans,12' background rgb 'white'\n"
        "  set output {}\n"
        "}} else {{\n"
        "  if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {{\n"
        "    set terminal pngcairo size {},{} font 'DejaVu Sans,11' background rgb 'white'\n"
        "  }} else {{\n"
        "    set terminal png size {},{} background rgb 'white'\n"
        "  }}\n"
        "  set output {}\n"
        "}}\n"
        "set encoding utf8\n"
        "set termoption noenhanced\n"
        "set datafile missing 'NaN'\n"
        "set style line 100 lc rgb '#d9d9d9' lw 0.7 dt 3\n"
        "set grid xtics ytics ls 100\n"
        "set border lw 0.8\n"
        "set tics out nomirror\n\n",
        kind, GnuplotComment(title),
        GnuplotComment(fmt::format(
            "Re-render: gnuplot {} (PNG)  or  gnuplot -e \"term='svg'\" {} (SVG)", script, script)),
        width_px, height_px, Q(stem + ".svg"), width_px, height_px, width_px, height_px,
        Q(stem + ".png"));
  }
  void Block(const std::string& name, const std::string& columns,
             const std::vector<std::vector<double>>& rows) {
    text_ += fmt::format("# {}\n${} << EOD\n", GnuplotComment(columns), name);
    for (const auto& row : rows) {
      for (size_t i = 0; i < row.size(); ++i) {
        if (i) text_ += ' ';
        text_ += Num(row[i]);
      }
      text_ += "\n";
    }
    text_ += "EOD\n\n";
  }
  void Line(const std::string& s) { text_ += s + "\n"; }
  std::string str() const { return text_ + "unset multiplot\nset output\n"; }

 private:
  std::string text_;
};

std::string DefaultTitle(const PlotOptions& o, const std::string& what) {
  if (!o.title.empty()) return o.title;
  return o.scenario_name.empty() ? what : fmt::format("{} — {}", o.scenario_name, what);
}

std::string StemOr(const PlotOptions& o, const char* fallback) {
  return o.stem.empty() ? fallback : o.stem;
}

double Max(const std::vector<double>& v) {
  double m = -INFINITY;
  for (double x : v) m = std::max(m, x);
  return m;
}
double Min(const std::vector<double>& v) {
  double m = INFINITY;
  for (double x : v) m = std::min(m, x);
  return m;
}

std::vector<std::vector<double>> Columns(const CsvTable& t, const std::vector<std::string>& names) {
  std::vector<std::vector<double>> cols;
  for (const auto& n : names) cols.push_back(t.Numbers(n));
  return cols;
}

// Step line of a piecewise-constant table, clipped to [x0_m, x1_m], in km.
std::vector<std::vector<double>> StepRows(const std::vector<TrackSection>& table, double scale,
                                          double x0_m, double x1_m) {
  std::vector<std::vector<double>> rows;
  for (const auto& s : table) {
    const double a = std::max(s.from_m, x0_m), b = std::min(s.to_m, x1_m);
    if (a >= b) continue;
    rows.push_back({a * 1e-3, s.value * scale});
    rows.push_back({b * 1e-3, s.value * scale});
  }
  return rows;
}

// The lowest limit anywhere under the train, against the head position (km/h).
std::vector<std::vector<double>> TrainLimitRows(const Scenario& sc, double x0_m, double x1_m) {
  const Track track(sc.track);
  const double length_m = sc.train.train_length_m();
  std::set<double> xs = {x0_m, x1_m};
  for (const auto& s : sc.track.speed_limit_mps)
    for (double b : {s.from_m, s.to_m, s.from_m + length_m, s.to_m + length_m})
      if (b > x0_m && b < x1_m) xs.insert(b);
  std::vector<std::vector<double>> rows;
  for (auto it = xs.begin(); std::next(it) != xs.end(); ++it) {
    const double a = *it, b = *std::next(it), mid = 0.5 * (a + b);
    const double v = mps_to_kmh(track.min_speed_limit_mps(std::max(0.0, mid - length_m), mid));
    rows.push_back({a * 1e-3, v});
    rows.push_back({b * 1e-3, v});
  }
  return rows;
}

std::vector<double> NotchLevels(const CsvTable& t, const std::vector<std::string>& notch_cols,
                                const Scenario* sc) {
  if (sc) return sc->brake.notches_kPa;
  std::set<double> levels = {0.0};
  for (const auto& c : notch_cols)
    for (double v : t.Numbers(c)) levels.insert(v);
  return {levels.begin(), levels.end()};
}

// Release light grey; applied notches from amber (lightest) to dark red (deepest).
std::string NotchColor(size_t index, size_t levels) {
  if (index == 0) return "#e6e6e6";
  const double f =
      levels > 2 ? static_cast<double>(index - 1) / static_cast<double>(levels - 2) : 0.0;
  const auto mix = [f](int a, int b) { return static_cast<int>(std::lround(a + f * (b - a))); };
  return fmt::format("#{:02x}{:02x}{:02x}", mix(0xfd, 0xa5), mix(0xae, 0x00), mix(0x61, 0x26));
}

int ColorValue(const std::string& rgb) {
  return std::stoi(rgb.substr(1), nullptr, 16);
}

size_t LevelIndex(const std::vector<double>& levels, double kPa) {
  size_t best = 0;
  for (size_t i = 1; i < levels.size(); ++i)
    if (std::abs(levels[i] - kPa) < std::abs(levels[best] - kPa)) best = i;
  return best;
}

std::string GroupName(size_t g, size_t groups) {
  if (g == 0) return "G1 (lead)";
  if (g + 1 == groups) return fmt::format("G{} (rear)", g + 1);
  return fmt::format("G{}", g + 1);
}

// Height (screen fraction) of the trajectory legend row under the title.
constexpr double kKeyRow = 0.905;

// Panel placement on the canvas, in screen fractions.
void Panel(Script& s, double bottom, double top) {
  s.Line(fmt::format("set lmargin at screen 0.075; set rmargin at screen 0.975"));
  s.Line(fmt::format("set bmargin at screen {:.3f}; set tmargin at screen {:.3f}", bottom, top));
}

struct TrajectoryData {
  std::vector<double> x_km;                           // head position or distance travelled
  std::vector<std::vector<double>> speed;             // per group
  std::vector<std::vector<double>> notch;             // per group, kPa, in force up to x_km[i]
  std::vector<std::vector<double>> dynamic_brake_kN;  // per locomotive, at x_km[i]
  bool dynamic_brake_varies = false;                  // not held at one level throughout
  std::vector<double> margin_kmh;
  double objective_kN2 = 0.0;
  PeakCouplerForce peak;
};

TrajectoryData ReadTrajectory(const CsvTable& t, const Scenario* sc) {
  const auto speed_cols = t.Indexed("speed_kmh_g");
  const auto notch_cols = t.Indexed("notch_kPa_g");
  if (speed_cols.empty() || notch_cols.size() != speed_cols.size())
    throw InputError(fmt::format(
        "{}: not a trajectory CSV (needs speed_kmh_g1.. and notch_kPa_g1.. columns)", t.source));
  if (t.rows() == 0) throw InputError(fmt::format("{}: no rows", t.source));
  TrajectoryData d;
  const double offset_m = sc ? sc->train.train_length_m() : 0.0;
  const auto dist = t.Numbers("distance_m");
  d.speed = Columns(t, speed_cols);
  d.notch = Columns(t, notch_cols);
  if (t.Has("speed_margin_kmh")) d.margin_kmh = t.Numbers("speed_margin_kmh");
  if (t.Has("cost_kN2"))
    for (double c : t.Numbers("cost_kN2")) d.objective_kN2 += c;
  d.peak = TripPeakCouplerForce(t);
  const auto db_cols = t.Indexed("rheostatic_kN_g");
  if (db_cols.size() == speed_cols.size()) {
    d.dynamic_brake_kN = Columns(t, db_cols);
    for (const auto& col : d.dynamic_brake_kN)
      for (double f : col) d.dynamic_brake_varies |= f != d.dynamic_brake_kN.front().front();
    for (auto& col : d.dynamic_brake_kN) col.insert(col.begin(), col.front());
  }
  for (double x : dist) d.x_km.push_back((x + offset_m) * 1e-3);
  // The start of the trip (t = 0): head at the train length, every group at v0 (or,
  // without a scenario, at the first epoch's speed).
  d.x_km.insert(d.x_km.begin(), offset_m * 1e-3);
  for (auto& v : d.speed) v.insert(v.begin(), sc ? sc->trip.initial_speed_kmh : v.front());
  for (auto& n : d.notch) n.insert(n.begin(), n.front());
  if (!d.margin_kmh.empty()) d.margin_kmh.insert(d.margin_kmh.begin(), 1.0);
  return d;
}

void SpeedPanel(Script& s, const TrajectoryData& d, const Scenario* sc, double x0, double x1) {
  const size_t n = d.speed.size();
  std::vector<std::vector<double>> rows, over;
  double vmax = -INFINITY, vmin = INFINITY;
  for (size_t i = 0; i < d.x_km.size(); ++i) {
    std::vector<double> row = {d.x_km[i]};
    double top = -INFINITY;
    for (size_t g = 0; g < n; ++g) {
      row.push_back(d.speed[g][i]);
      top = std::max(top, d.speed[g][i]);
      vmin = std::min(vmin, d.speed[g][i]);
    }
    vmax = std::max(vmax, top);
    rows.push_back(row);
    if (!d.margin_kmh.empty() && d.margin_kmh[i] < 0.0) over.push_back({d.x_km[i], top});
  }
  s.Block("speed", "x_km speed_kmh_g1..", rows);
  std::string plot = "plot ";
  if (sc) {
    const auto limit = StepRows(sc->track.speed_limit_mps, kKmhPerMps, x0 * 1e3, x1 * 1e3);
    const auto train_limit = TrainLimitRows(*sc, x0 * 1e3, x1 * 1e3);
    for (const auto& r : limit) vmax = std::max(vmax, r[1]);
    s.Block("limit", "x_km speed_limit_kmh (at the head)", limit);
    s.Block("train_limit", "x_km lowest_limit_over_train_kmh", train_limit);
    plot +=
        "$limit using 1:2 with lines lw 2.5 lc rgb '#222222' title 'speed limit', "
        "$train_limit using 1:2 with lines lw 1.5 dt (6,4) lc rgb '#c0392b' "
        "title 'lowest limit over the train', ";
  }
  if (!over.empty()) s.Block("over", "x_km speed_kmh over the limit", over);
  const double lo = std::floor((vmin - 4.0) / 5.0) * 5.0, hi = std::ceil((vmax + 4.0) / 5.0) * 5.0;
  s.Line("set ylabel 'Speed (km/h)'");
  s.Line(fmt::format("set yrange [{}:{}]", Num(lo), Num(hi)));
  s.Line("set format x ''; unset xlabel");
  // One legend row between the title and the panel, sample before text.
  s.Line(
      fmt::format("set key at screen 0.525, {:.3f} center center horizontal maxcols 9 "
                  "maxrows 1 reverse Left nobox samplen 2 width 0",
                  kKeyRow));
  for (size_t g = n; g-- > 0;)  // rear first, so the lead's line is drawn on top
    plot += fmt::format("$speed using 1:{} with lines lw 2 lc rgb '{}' notitle, ", g + 2,
                        SeriesColor(g));
  for (size_t g = 0; g < n; ++g)  // legend in train order
    plot += fmt::format("keyentry with lines lw 2 lc rgb '{}' title {}, ", SeriesColor(g),
                        Q(GroupName(g, n)));
  if (!over.empty())
    plot += "$over using 1:2 with points pt 7 ps 0.7 lc rgb '#e31a1c' title 'over the limit', ";
  s.Line(plot.substr(0, plot.size() - 2));
}

void GradePanel(Script& s, const Scenario& sc, double x0, double x1) {
  const auto grade = StepRows(sc.track.grade_permille, 1.0, x0 * 1e3, x1 * 1e3);
  s.Block("grade", "x_km grade_permille", grade);
  double lo = 0.0, hi = 0.0;
  for (const auto& r : grade) lo = std::min(lo, r[1]), hi = std::max(hi, r[1]);
  const double span = std::max(2.0, hi - lo);
  s.Line("set ylabel 'Grade (‰)'");
  s.Line(fmt::format("set yrange [{}:{}]", Num(std::floor(lo - 0.25 * span)),
                     Num(std::ceil(hi + 0.45 * span))));
  s.Line("unset key; set format x ''");
  int k = 0;
  for (const auto& c : sc.track.curve_radius_m) {
    const double a = std::max(c.from_m, x0 * 1e3), b = std::min(c.to_m, x1 * 1e3);
    if (a >= b) continue;
    s.Line(
        fmt::format("set object {} rect from {}, graph 0.80 to {}, graph 0.97 fc rgb '#c9b3e6' "
                    "fs solid 0.9 noborder front",
                    ++k, Num(a * 1e-3), Num(b * 1e-3)));
    s.Line(fmt::format("set label {} {} at {}, graph 0.885 center front font ',9'", k,
                       Q(fmt::format("R {:.0f} m", c.value)), Num(0.5 * (a + b) * 1e-3)));
  }
  for (size_t i = 0; i + 1 < grade.size() && grade.size() <= 40; i += 2)
    if (grade[i + 1][0] - grade[i][0] > 0.06 * (x1 - x0))  // wide enough for its label
      s.Line(fmt::format("set label {} {} at {}, {} center front font ',9'", ++k,
                         Q(fmt::format("{:g} ‰", grade[i][1])),
                         Num(0.5 * (grade[i][0] + grade[i + 1][0])),
                         Num(grade[i][1] - 0.12 * span)));
  s.Line(
      "plot $grade using 1:2 with filledcurves y=0 fc rgb '#d8c8a8' fs solid 0.8 notitle, "
      "$grade using 1:2 with lines lw 1.5 lc rgb '#7a5c2e' notitle");
  s.Line("unset object; unset label");
}

void NotchPanel(Script& s, const TrajectoryData& d, const std::vector<double>& levels) {
  const size_t n = d.notch.size();
  std::vector<std::vector<double>> boxes;
  for (size_t g = 0; g < n; ++g) {
    // Interval i runs from x[i-1] to x[i] with notch[i]; merge runs of one notch.
    for (size_t i = 1, j = 1; i < d.x_km.size(); i = j + 1, j = i) {
      while (j + 1 < d.x_km.size() && d.notch[g][j + 1] == d.notch[g][i]) ++j;
      const double a = d.x_km[i - 1], b = d.x_km[j];
      const size_t level = LevelIndex(levels, d.notch[g][i]);
      if (b > a)
        boxes.push_back({0.5 * (a + b), static_cast<double>(g + 1), 0.5 * (b - a), 0.36,
                         static_cast<double>(ColorValue(NotchColor(level, levels.size())))});
    }
  }
  s.Block("notch", "x_mid_km group half_width_km half_height color_rgb", boxes);
  std::string ytics = "set ytics (";
  for (size_t g = 0; g < n; ++g)
    ytics += fmt::format("{}{} {}", g ? ", " : "", Q(GroupName(g, n)), g + 1);
  s.Line(ytics + ")");
  s.Line(fmt::format("set yrange [{}:0.45]", Num(static_cast<double>(n) + 0.55)));
  s.Line("unset ylabel; set grid noytics");
  s.Line(
      "set key at screen 0.525, 0.03 center center horizontal maxrows 1 reverse Left nobox "
      "samplen 1.5 width 2");
  std::string plot =
      "plot $notch using 1:2:3:4:5 with boxxyerror fs solid 1.0 noborder lc rgb variable notitle";
  for (size_t k = 0; k < levels.size(); ++k)
    plot += fmt::format(", keyentry with boxes fs solid 1.0 lc rgb '{}' title {}",
                        NotchColor(k, levels.size()),
                        Q(k == 0 ? std::string("release") : fmt::format("{:g} kPa", levels[k])));
  s.Line(plot);
}

// Each locomotive's developed dynamic brake (MODEL.md §9).
void DynamicBrakePanel(Script& s, const TrajectoryData& d) {
  const size_t n = d.dynamic_brake_kN.size();
  std::vector<std::vector<double>> rows;
  double hi = 0.0;
  for (size_t i = 0; i < d.x_km.size(); ++i) {
    std::vector<double> row = {d.x_km[i]};
    for (size_t g = 0; g < n; ++g) {
      row.push_back(d.dynamic_brake_kN[g][i]);
      hi = std::max(hi, d.dynamic_brake_kN[g][i]);
    }
    rows.push_back(row);
  }
  s.Block("dynamic_brake", "x_km dynamic_brake_kN_g1..", rows);
  s.Line("set ylabel 'Dyn. brake (kN)'");
  s.Line(fmt::format("set yrange [0:{}]", Num(std::ceil((hi * 1.1 + 1.0) / 50.0) * 50.0)));
  s.Line("unset key; set format x ''");
  std::string plot = "plot ";
  for (size_t g = 0; g < n; ++g)
    plot += fmt::format("$dynamic_brake using 1:{} with steps lw 1.8 lc rgb '{}' notitle, ", g + 2,
                        SeriesColor(g));
  s.Line(plot.substr(0, plot.size() - 2));
}

std::vector<double> Decimated(const std::vector<double>& v, size_t stride) {
  std::vector<double> out;
  for (size_t i = 0; i < v.size(); i += stride) out.push_back(v[i]);
  if (!v.empty() && (v.size() - 1) % stride != 0) out.push_back(v.back());
  return out;
}

}  // namespace

PlotKind ParsePlotKind(const std::string& name) {
  if (name == "trajectory") return PlotKind::kTrajectory;
  if (name == "couplers") return PlotKind::kCouplers;
  if (name == "convergence") return PlotKind::kConvergence;
  if (name == "distribution") return PlotKind::kDistribution;
  throw InputError(
      fmt::format("--kind {}: must be trajectory, couplers, convergence or distribution", name));
}

const char* PlotKindName(PlotKind kind) {
  switch (kind) {
    case PlotKind::kTrajectory:
      return "trajectory";
    case PlotKind::kCouplers:
      return "couplers";
    case PlotKind::kConvergence:
      return "convergence";
    case PlotKind::kDistribution:
      return "distribution";
  }
  return "?";
}

void PlotOptions::Validate() const {
  if (!png && !svg) throw InputError("plot: no output format (PNG and SVG both off)");
  if (width_px < 200 || width_px > 8000)
    throw InputError(fmt::format("plot: width_px = {}: must be in 200..8000", width_px));
  if (height_px != 0 && (height_px < 200 || height_px > 8000))
    throw InputError(fmt::format("plot: height_px = {}: must be 0 or in 200..8000", height_px));
  if (moving_average_window < 0)
    throw InputError(
        fmt::format("plot: moving_average_window = {}: must be >= 0", moving_average_window));
  if (max_points_per_curve < 10)
    throw InputError(
        fmt::format("plot: max_points_per_curve = {}: must be >= 10", max_points_per_curve));
  // Any other character is safe: scripts quote file names (gnuplot.h).
  for (char c : stem)
    if (c == '/' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      throw InputError(fmt::format("plot: stem '{}': no '/' or control characters", stem));
}

PeakCouplerForce TripPeakCouplerForce(const CsvTable& t) {
  if (t.Has("peak_coupler_kN")) {
    double peak = 0.0;
    for (double f : t.Numbers("peak_coupler_kN")) peak = std::max(peak, std::abs(f));
    return {peak, "max over all couplers and integration sub-steps"};
  }
  double peak = 0.0;
  for (const auto& column : t.Indexed("coupler_kN_c"))
    for (double f : t.Numbers(column)) peak = std::max(peak, std::abs(f));
  return {peak, "max over all couplers at the epoch ends"};
}

std::string PeakCouplerText(const PeakCouplerForce& peak) {
  return fmt::format("peak |coupler force| {} kN ({})", FormatFigure(peak.kN), peak.definition);
}

std::string FormatFigure(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "NaN" : (v > 0 ? "inf" : "-inf");
  if (v == 0.0) return "0";
  // Rounded to 4 significant digits first, so that 99999.7 counts as 1.000×10⁵.
  const double rounded = std::stod(fmt::format("{:.4g}", v));
  const double a = std::abs(rounded);
  const int magnitude = static_cast<int>(std::floor(std::log10(a)));
  auto trim = [](std::string s) {  // no trailing zeros after the point
    if (s.find('.') == std::string::npos) return s;
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
    return s;
  };
  if (a >= 1e5 || a < 1e-3) {
    static const char* const kSuperscript[] = {"⁰", "¹", "²", "³", "⁴", "⁵", "⁶", "⁷", "⁸", "⁹"};
    std::string exponent = magnitude < 0 ? "⁻" : "";
    for (char c : std::to_string(std::abs(magnitude))) exponent += kSuperscript[c - '0'];
    return fmt::format("{}×10{}", trim(fmt::format("{:.3f}", rounded / std::pow(10.0, magnitude))),
                       exponent);
  }
  if (std::abs(v) >= 1000.0) return fmt::format("{:.0f}", v);  // every digit of the integer
  return trim(fmt::format("{:.{}f}", rounded, std::max(0, 3 - magnitude)));
}

std::vector<double> MovingAverage(const std::vector<double>& values, int window) {
  std::vector<double> out(values.size());
  const size_t w = static_cast<size_t>(std::max(1, window));
  double sum = 0.0;
  for (size_t i = 0; i < values.size(); ++i) {
    sum += values[i];
    if (i >= w) sum -= values[i - w];
    out[i] = sum / static_cast<double>(std::min(i + 1, w));
  }
  return out;
}

PlotScript TrajectoryScript(const CsvTable& t, const Scenario* sc, const PlotOptions& o) {
  o.Validate();
  const TrajectoryData d = ReadTrajectory(t, sc);
  const std::string stem = StemOr(o, "trajectory");
  const bool db = d.dynamic_brake_varies;
  std::string title = DefaultTitle(o, db ? "speed, grade, dynamic brake and air-brake notches"
                                         : "speed, grade and air-brake notches");
  if (d.objective_kN2 > 0.0)
    title += fmt::format("\nobjective {} kN², {}, trip ends at {} s", FormatFigure(d.objective_kN2),
                         PeakCouplerText(d.peak), FormatFigure(t.Numbers("time_s").back()));
  const int height = o.height_px ? o.height_px : (sc ? 1000 : 760);
  Script s("trajectory", stem, o.width_px, height, title);
  const double x0 = d.x_km.front(), x1 = d.x_km.back();
  s.Line(fmt::format("set multiplot title {} font ',13'", Q(title)));
  s.Line(fmt::format("set xrange [{}:{}]", Num(x0), Num(x1)));
  // Panels from the top: speed, grade (with a scenario), dynamic brake (when it is a
  // control), notches.
  const double speed_bottom = sc ? (db ? 0.60 : 0.50) : (db ? 0.54 : 0.40);
  Panel(s, speed_bottom, 0.875);
  SpeedPanel(s, d, sc, x0, x1);
  double next_top = speed_bottom - 0.02;
  if (sc) {
    const double h = db ? 0.11 : 0.15;
    Panel(s, next_top - h, next_top);
    GradePanel(s, *sc, x0, x1);
    next_top -= h + 0.02;
  }
  if (db) {
    const double h = 0.13;
    Panel(s, next_top - h, next_top);
    DynamicBrakePanel(s, d);
    next_top -= h + 0.02;
  }
  Panel(s, 0.115, next_top);
  s.Line("set format x '%g'");
  s.Line(sc ? "set xlabel 'Position of the lead locomotive along the line (km)'"
            : "set xlabel 'Distance travelled (km)'");
  NotchPanel(s, d, NotchLevels(t, t.Indexed("notch_kPa_g"), sc));
  return {stem, s.str()};
}

namespace {

// What one trajectory's couplers panel shows: its rows (time, min and max over all
// couplers, the inter-group couplers, with the full model the worst coupler inside each
// group) and the sum of squares of the inter-group couplers over them.
struct CouplerSeries {
  size_t couplers = 0, groups = 0;
  bool full = false;          // the full model's couplers (not one per group joint)
  std::vector<size_t> shown;  // inter-group couplers: behind the last vehicle of each group
  std::vector<double> time;
  std::vector<std::vector<double>> rows;
  double sum2 = 0.0;
};

// The series of trajectory `t`; widens [lo, hi] to its forces.
CouplerSeries ReadCouplerSeries(const CsvTable& t, double& lo, double& hi) {
  CouplerSeries c;
  const auto couplers = t.Indexed("coupler_kN_c");
  const size_t groups = t.Indexed("speed_kmh_g").size();
  if (couplers.empty() || groups < 2)
    throw InputError(fmt::format("{}: no coupler_kN_c1.. / speed_kmh_g1.. columns", t.source));
  c.couplers = couplers.size();
  c.groups = groups;
  c.time = t.Numbers("time_s");
  const auto forces = Columns(t, couplers);
  c.full = couplers.size() != groups - 1;
  const bool full = c.full;
  const size_t per_group = (couplers.size() + 1) / groups;
  for (size_t k = 1; k < groups; ++k) c.shown.push_back(full ? k * per_group - 1 : k - 1);
  if (full && (couplers.size() + 1) % groups != 0)
    throw InputError(fmt::format("{}: {} couplers do not split into {} equal groups", t.source,
                                 couplers.size(), groups));
  for (size_t i = 0; i < c.time.size(); ++i) {
    std::vector<double> row = {c.time[i]};
    double mn = INFINITY, mx = -INFINITY;
    for (const auto& f : forces) mn = std::min(mn, f[i]), mx = std::max(mx, f[i]);
    row.push_back(mn);
    row.push_back(mx);
    for (size_t k : c.shown) row.push_back(forces[k][i]), c.sum2 += forces[k][i] * forces[k][i];
    // Full model: the worst coupler inside each group (largest |f|, with its sign).
    for (size_t g = 0; full && g < groups; ++g) {
      double worst = 0.0;
      for (size_t k = g * per_group; k + 1 < (g + 1) * per_group && k < forces.size(); ++k)
        if (std::abs(forces[k][i]) > std::abs(worst)) worst = forces[k][i];
      row.push_back(worst);
    }
    lo = std::min(lo, mn), hi = std::max(hi, mx);
    c.rows.push_back(row);
  }
  return c;
}

// The plot command of a couplers panel whose data blocks are $name and (band) $namepeak.
std::string CouplerPlotCommand(const std::string& name, const CouplerSeries& c,
                               const std::string& peak, double rms, bool band) {
  std::string plot = fmt::format(
      "set title {} font ',11'\nplot ",
      Q(c.full ? fmt::format("full model ({} vehicles): {}, RMS of the inter-group couplers at "
                             "the epoch ends {} kN",
                             c.couplers + 1, peak, FormatFigure(rms))
               : fmt::format("group model ({} groups): {}, RMS at the epoch ends {} kN", c.groups,
                             peak, FormatFigure(rms))));
  if (band)
    plot += fmt::format(
        "${}peak using 1:2:3 with filledcurves fc rgb '#e3e3e3' fs solid 1.0 "
        "title '± largest |f| inside each epoch', ",
        name);
  if (c.full)
    plot += fmt::format(
        "${} using 1:2:3 with filledcurves fc rgb '#c6dbef' fs solid 0.7 "
        "title 'envelope of all couplers', ",
        name);
  for (size_t k = 0; k < c.shown.size(); ++k)
    plot += fmt::format("${} using 1:{} with lines lw 1.8 lc rgb '{}' title {}, ", name, k + 4,
                        SeriesColor(k), Q(fmt::format("coupler G{}–G{}", k + 1, k + 2)));
  for (size_t g = 0; c.full && g < c.groups; ++g)
    plot += fmt::format("${} using 1:{} with lines lw 1.2 dt (4,3) lc rgb '{}' title {}, ", name,
                        c.shown.size() + 4 + g, SeriesColor(g),
                        Q(fmt::format("worst inside {}", GroupName(g, c.groups))));
  return plot.substr(0, plot.size() - 2);
}

// Trajectory `t`'s panel: its data blocks into `s` and its plot command; widens [lo, hi]
// to its forces and t_end to its last time.
std::string CouplerPanel(Script& s, const CsvTable& t, const std::string& name, double& lo,
                         double& hi, double& t_end) {
  const CouplerSeries c = ReadCouplerSeries(t, lo, hi);
  const auto& time = c.time;
  t_end = std::max(t_end, time.empty() ? 0.0 : time.back());
  s.Block(name,
          "time_s min_all_kN max_all_kN inter-group couplers_kN [worst inside each group_kN] "
          "(epoch ends)",
          c.rows);
  const double rms = std::sqrt(
      c.sum2 / std::max<double>(1.0, static_cast<double>(c.rows.size() * c.shown.size())));
  const std::string peak = PeakCouplerText(TripPeakCouplerForce(t));
  // The lines are epoch-end samples; the peak of the title lies between them. The band
  // of ± each epoch's largest |f| (all couplers, all sub-steps) shows where it is.
  std::vector<std::vector<double>> band;
  if (t.Has("peak_coupler_kN")) {
    const auto epoch_peak = t.Numbers("peak_coupler_kN");
    for (size_t i = 0; i < time.size(); ++i) {
      const double f = std::abs(epoch_peak[i]);
      band.push_back({time[i], -f, f});
      lo = std::min(lo, -f), hi = std::max(hi, f);
    }
    s.Block(name + "peak", "time_s -peak_kN +peak_kN (largest |f| inside the epoch)", band);
  }
  return CouplerPlotCommand(name, c, peak, rms, !band.empty());
}

}  // namespace

PlotScript CouplersScript(const std::vector<CsvTable>& tables, const PlotOptions& o) {
  o.Validate();
  if (tables.empty() || tables.size() > 3)
    throw InputError("couplers plot: give 1 to 3 trajectory CSVs (group and/or full model)");
  const std::string stem = StemOr(o, "couplers");
  const std::string title = DefaultTitle(o, "coupler forces (+ tension, − compression)");
  const int panels = static_cast<int>(tables.size());
  const int height = o.height_px ? o.height_px : 420 + 300 * panels;
  Script s("couplers", stem, o.width_px, height, title);
  s.Line(fmt::format("set multiplot title {} font ',13'", Q(title)));
  double lo = 0.0, hi = 0.0, t_end = 0.0;
  std::vector<std::string> plots;
  for (size_t p = 0; p < tables.size(); ++p)
    plots.push_back(CouplerPanel(s, tables[p], fmt::format("c{}", p + 1), lo, hi, t_end));
  const double pad = 0.08 * std::max(1.0, hi - lo);
  s.Line(fmt::format("set xrange [0:{}]; set yrange [{}:{}]", Num(t_end), Num(lo - pad),
                     Num(hi + 2.5 * pad)));
  s.Line("set ylabel 'Coupler force (kN)'");
  s.Line("set key top right horizontal opaque box lc rgb '#bbbbbb' samplen 2.5");
  s.Line("set arrow 1 from graph 0, first 0 to graph 1, first 0 nohead lc rgb '#555555' lw 1 back");
  const double top = 0.90, bottom = 0.09, gap = 0.06;
  const double h = (top - bottom - gap * (panels - 1)) / panels;
  for (int p = 0; p < panels; ++p) {
    const double b = top - (p + 1) * h - p * gap;
    Panel(s, b, b + h);
    const bool last = p + 1 == panels;
    s.Line(last ? "set format x '%g'; set xlabel 'Time (s)'" : "set format x ''; unset xlabel");
    s.Line(plots[static_cast<size_t>(p)]);
  }
  return {stem, s.str()};
}

PlotScript ConvergenceScript(const std::vector<NamedTable>& curves, const PlotOptions& o) {
  o.Validate();
  if (curves.empty()) throw InputError("convergence plot: no input CSV");
  const std::string stem = StemOr(o, "convergence");
  const std::string title = DefaultTitle(o, "learning curve: objective per iteration");
  Script s("convergence", stem, o.width_px, o.height_px ? o.height_px : 680, title);
  std::string plot = "plot ";
  double x_end = 0.0;
  for (size_t c = 0; c < curves.size(); ++c) {
    const CsvTable& t = curves[c].table;
    const auto it = t.Numbers("iteration");
    const auto obj = t.Numbers("objective_kN2");
    if (it.empty()) throw InputError(fmt::format("{}: no rows", t.source));
    const auto ma =
        (o.moving_average_window == 0 && t.Has("moving_average_kN2"))
            ? t.Numbers("moving_average_kN2")
            : MovingAverage(obj, o.moving_average_window ? o.moving_average_window : 100);
    const size_t stride =
        std::max<size_t>(1, (it.size() + static_cast<size_t>(o.max_points_per_curve) - 1) /
                                static_cast<size_t>(o.max_points_per_curve));
    const auto di = Decimated(it, stride), dobj = Decimated(obj, stride),
               dma = Decimated(ma, stride);
    std::vector<std::vector<double>> rows;
    for (size_t i = 0; i < di.size(); ++i)
      rows.push_back({di[i], (o.log_y && dobj[i] <= 0.0) ? NAN : dobj[i], dma[i]});
    const std::string name = fmt::format("curve{}", c + 1);
    s.Block(name,
            fmt::format("{}: iteration objective_kN2 moving_average_kN2 (every {}th row)",
                        curves[c].label, stride),
            rows);
    x_end = std::max(x_end, it.back());
    const std::string color = SeriesColor(c);
    plot += fmt::format(
        "${} using 1:2 with points pt 7 ps 0.35 lc rgb '{}' title {}, "
        "${} using 1:3 with lines lw 2.5 lc rgb '{}' title {}, ",
        name, Faded(color, "A0"), Q(curves[c].label + ": objective per iteration"), name, color,
        Q(fmt::format("{}: moving average (last {} kN²)", curves[c].label,
                      FormatFigure(ma.back()))));
  }
  if (!o.greedy_checks_csv.empty()) {
    const CsvTable checks = ReadCsv(o.greedy_checks_csv);
    const auto at = checks.Numbers("paths");
    const auto obj = checks.Numbers("greedy_objective_kN2");
    const auto legal = checks.Numbers("greedy_legal");
    std::vector<std::vector<double>> legal_rows, illegal_rows;
    for (size_t i = 0; i < at.size(); ++i) {
      const double y = (o.log_y && obj[i] <= 0.0) ? NAN : obj[i];
      (legal[i] > 0.5 ? legal_rows : illegal_rows).push_back({at[i], y});
    }
    auto block = [&](const std::string& name, const std::string& what,
                     std::vector<std::vector<double>>& rows, const char* color, int pt) {
      if (rows.empty()) return;
      s.Block(name, what, rows);
      plot +=
          fmt::format("${} using 1:2 with linespoints lw 1.5 pt {} ps 1.1 lc rgb '{}' title {}, ",
                      name, pt, color, Q(what));
    };
    block("greedy_legal", "greedy trips, fixed evaluation set (legal)", legal_rows, "#1a9850", 9);
    block("greedy_illegal", "greedy trips, fixed evaluation set (breaks a rule)", illegal_rows,
          "#d73027", 11);
  }
  s.Line(fmt::format("set title {} font ',13'", Q(title)));
  if (o.converged_at_iteration > 0.0)
    s.Line(fmt::format(
        "set arrow from {0}, graph 0 to {0}, graph 1 nohead dt 2 lw 1.5 lc rgb '#444444'\n"
        "set label {1} at {0}, graph 0.04 offset 0.5, 0 tc rgb '#444444'",
        Num(o.converged_at_iteration),
        Q(fmt::format("converged at {:.0f}", o.converged_at_iteration))));
  s.Line("set xlabel 'Iteration'; set ylabel 'Trip objective Σ C_t (kN²)'");
  s.Line(fmt::format("set xrange [0:{}]", Num(x_end)));
  s.Line("set format y '%.3g'");
  s.Line("set lmargin 12; set rmargin 4");
  if (o.log_y) s.Line("set logscale y; set mytics 10");
  s.Line("set key top right opaque box lc rgb '#bbbbbb'");
  s.Line(plot.substr(0, plot.size() - 2));
  return {stem, s.str()};
}

PlotScript DistributionScript(const CsvTable& runs, const PlotOptions& o) {
  o.Validate();
  const auto methods = runs.Strings("method");
  const auto objective = runs.Numbers("objective_kN2");
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> values;
  for (size_t i = 0; i < methods.size(); ++i) {
    if (!values.count(methods[i])) order.push_back(methods[i]);
    values[methods[i]].push_back(objective[i]);
  }
  if (order.empty()) throw InputError(fmt::format("{}: no runs", runs.source));
  const std::string stem = StemOr(o, "distribution");
  const size_t n_runs = values[order.front()].size();
  const std::string title =
      DefaultTitle(o, fmt::format("Monte Carlo objective per method ({} runs each)", n_runs));
  Script s("distribution", stem, o.width_px, o.height_px ? o.height_px : 680, title);
  std::string plot = "plot ";
  std::string xtics = "set xtics (";
  std::vector<std::vector<double>> means;
  for (size_t m = 0; m < order.size(); ++m) {
    const auto& v = values[order[m]];
    std::vector<std::vector<double>> rows;
    double sum = 0.0;
    for (size_t i = 0; i < v.size(); ++i) {  // deterministic jitter (golden-ratio sequence)
      const double jitter = std::fmod(0.618033988749895 * static_cast<double>(i), 1.0) - 0.5;
      rows.push_back({static_cast<double>(m + 1) + 0.22 * jitter, v[i]});
      sum += v[i];
    }
    const double mean = sum / static_cast<double>(v.size());
    means.push_back({static_cast<double>(m + 1), mean});
    const std::string name = fmt::format("m{}", m + 1);
    s.Block(name, order[m] + ": jitter_x objective_kN2", rows);
    const std::string color = SeriesColor(m);
    plot += fmt::format(
        "${} using ({}):2 with boxplot lw 1.5 lc rgb '{}' fs transparent solid 0.25 notitle, "
        "${} using 1:2 with points pt 7 ps 0.55 lc rgb '{}' notitle, ",
        name, m + 1, color, name, Faded(color, "70"));
    xtics += fmt::format("{}{} {}", m ? ", " : "", Q(order[m]), m + 1);
    s.Line(fmt::format("set label {} {} at {}, graph 0.97 center font ',10'", m + 1,
                       Q(fmt::format("mean {}\nmin {}  max {}", FormatFigure(mean),
                                     FormatFigure(Min(v)), FormatFigure(Max(v)))),
                       m + 1));
  }
  s.Block("means", "method_index mean_objective_kN2", means);
  plot += "$means using 1:2 with points pt 13 ps 2.2 lc rgb '#111111' title 'mean'";
  s.Line(fmt::format("set title {} font ',13'", Q(title)));
  s.Line(xtics + ")");
  s.Line(fmt::format("set xrange [0.4:{}]", Num(static_cast<double>(order.size()) + 0.6)));
  s.Line("set ylabel 'Trip objective Σ C_t (kN²)'; set xlabel 'Method'");
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& [k, v] : values) lo = std::min(lo, Min(v)), hi = std::max(hi, Max(v));
  // Methods an order of magnitude apart: a log axis keeps every box readable.
  const bool log_y = o.log_y || (lo > 0.0 && hi / lo > 8.0);
  const double pad = 0.06 * std::max(hi - lo, 1e-9 + std::abs(hi));
  if (log_y)
    s.Line(fmt::format("set logscale y; set mytics 10; set grid mytics; set yrange [{}:{}]",
                       Num(lo / 1.25), Num(hi * 3.0)));
  else
    s.Line(fmt::format("set yrange [{}:{}]", Num(lo - pad), Num(hi + 4.0 * pad)));
  s.Line("set format y '%.3g'; set grid noxtics");
  s.Line("set lmargin 12; set rmargin 4");
  s.Line("set style boxplot nooutliers; set boxwidth 0.32");
  s.Line("set key bottom right opaque box lc rgb '#bbbbbb'");
  s.Line(plot);
  return {stem, s.str()};
}

PlotFiles RenderPlot(const PlotScript& script, const PlotOptions& o) {
  namespace fs = std::filesystem;
  const GnuplotInfo& gp = Gnuplot();  // fail before writing anything
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", o.out_dir, ec.message()));
  PlotFiles files;
  files.script = (fs::path(o.out_dir) / (script.stem + ".gp")).string();
  {
    std::ofstream out(files.script);
    if (!out) throw InputError(fmt::format("{}: cannot write", files.script));
    out << script.text;
  }
  if (o.png) {
    RunGnuplotScript(files.script, "png");
    files.images.push_back((fs::path(o.out_dir) / (script.stem + ".png")).string());
  }
  if (o.svg && gp.svg) {
    RunGnuplotScript(files.script, "svg");
    files.images.push_back((fs::path(o.out_dir) / (script.stem + ".svg")).string());
  }
  return files;
}

PlotScript BuildPlot(PlotKind kind, const std::vector<std::string>& paths, const Scenario* sc,
                     const PlotOptions& options, const std::vector<std::string>& labels) {
  if (paths.empty()) throw InputError("plot: no input CSV (--in)");
  PlotOptions o = options;
  if (o.scenario_name.empty() && sc) o.scenario_name = sc->name;
  auto one = [&]() {
    if (paths.size() != 1)
      throw InputError(fmt::format("plot --kind {}: give exactly one --in", PlotKindName(kind)));
    return ReadCsv(paths.front());
  };
  switch (kind) {
    case PlotKind::kTrajectory:
      return TrajectoryScript(one(), sc, o);
    case PlotKind::kDistribution:
      return DistributionScript(one(), o);
    case PlotKind::kCouplers: {
      std::vector<CsvTable> tables;
      for (const auto& p : paths) tables.push_back(ReadCsv(p));
      return CouplersScript(tables, o);
    }
    case PlotKind::kConvergence: {
      if (!labels.empty() && labels.size() != paths.size())
        throw InputError(
            fmt::format("plot: {} labels for {} input files", labels.size(), paths.size()));
      std::vector<NamedTable> curves;
      for (size_t i = 0; i < paths.size(); ++i)
        curves.push_back(
            {labels.empty() ? std::filesystem::path(paths[i]).stem().string() : labels[i],
             ReadCsv(paths[i])});
      return ConvergenceScript(curves, o);
    }
  }
  throw std::logic_error("BuildPlot: unknown kind");
}

PlotFiles PlannedPlotFiles(const std::string& stem, const PlotOptions& o) {
  namespace fs = std::filesystem;
  PlotFiles files;
  files.script = (fs::path(o.out_dir) / (stem + ".gp")).string();
  if (o.png) files.images.push_back((fs::path(o.out_dir) / (stem + ".png")).string());
  if (o.svg) files.images.push_back((fs::path(o.out_dir) / (stem + ".svg")).string());
  return files;
}

PlotFiles MakePlot(PlotKind kind, const std::vector<std::string>& paths, const Scenario* sc,
                   const PlotOptions& options, const std::vector<std::string>& labels) {
  PlotOptions o = options;
  if (o.scenario_name.empty() && sc) o.scenario_name = sc->name;
  return RenderPlot(BuildPlot(kind, paths, sc, o, labels), o);
}

}  // namespace hhadp::report
