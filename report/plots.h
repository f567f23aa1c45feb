#pragma once
// Engineering plots of trips, learning curves and Monte Carlo results, drawn by
// gnuplot. Each plot is one self-contained script <out_dir>/<stem>.gp holding its
// data as inline datablocks, kept next to the images so users can tweak and
// re-render it:  gnuplot <stem>.gp  (PNG)  or  gnuplot -e "term='svg'" <stem>.gp.
//
//   trajectory    speed vs position with the speed limits, grade profile, notch chart
//                 (paper Figs 2, 4-6)
//   couplers      inter-group coupler forces vs time (group model), and for the
//                 220-vehicle model its inter-group couplers with the envelope of all
//   convergence   objective vs iteration with a moving average (paper Figs 3, 7)
//   distribution  Monte Carlo objective per method as box plots (paper Table 2)
#include <optional>
#include <string>
#include <vector>

#include "common/scenario.h"
#include "report/csv_table.h"

namespace hhadp::report {

enum class PlotKind { kTrajectory, kCouplers, kConvergence, kDistribution };
PlotKind ParsePlotKind(const std::string& name);  // InputError on an unknown kind
const char* PlotKindName(PlotKind kind);

struct PlotOptions {
  std::string out_dir = ".";
  std::string stem;           // file name without extension; default: the kind's name
  std::string title;          // default: a title naming the kind, scenario and method
  std::string scenario_name;  // shown in the title (the scenario's name when one is given)
  bool png = true;
  bool svg = true;
  bool log_y = false;               // convergence: logarithmic objective axis
  int moving_average_window = 0;    // convergence: 0 = use the CSV's moving_average_kN2
  int max_points_per_curve = 4000;  // convergence: raw points kept per curve (evenly)
  // convergence: the convergence tests' CSV (greedy_checks.csv), drawn as the greedy
  // trips' objective on the fixed evaluation set; empty: none.
  std::string greedy_checks_csv;
  double converged_at_iteration = 0.0;  // convergence: > 0 draws "converged" there
  int width_px = 1280;
  int height_px = 0;      // 0: a height that suits the kind
  void Validate() const;  // throws InputError naming the bad field
};

// A generated gnuplot script, before it is written and run.
struct PlotScript {
  std::string stem;
  std::string text;
};

// What was written (absolute or out_dir-relative paths as given in out_dir).
struct PlotFiles {
  std::string script;
  std::vector<std::string> images;  // PNG first, then SVG
};

// One convergence curve: a CSV with iteration,objective_kN2[,moving_average_kN2].
struct NamedTable {
  std::string label;  // legend entry, e.g. "ADP" or "Q-learning"
  CsvTable table;
};

// Script builders (pure: no files, no processes). `scenario` may be null; with it the
// trajectory plot is drawn against the lead locomotive's position with the speed
// limits, the lowest limit over the train, the grade profile and the curves.
PlotScript TrajectoryScript(const CsvTable& trajectory, const Scenario* scenario,
                            const PlotOptions& options);
PlotScript CouplersScript(const std::vector<CsvTable>& trajectories, const PlotOptions& options);
PlotScript ConvergenceScript(const std::vector<NamedTable>& curves, const PlotOptions& options);
// `runs`: runs.csv of `hhadp evaluate` (method, objective_kN2 columns).
PlotScript DistributionScript(const CsvTable& runs, const PlotOptions& options);

// Writes <out_dir>/<stem>.gp and renders the requested formats. Throws GnuplotMissing
// without gnuplot and std::runtime_error when gnuplot fails.
PlotFiles RenderPlot(const PlotScript& script, const PlotOptions& options);

// Reads the CSV files and builds the script, without writing or running anything
// (`hhadp plot --dry-run` checks its inputs with it). Inputs as MakePlot.
PlotScript BuildPlot(PlotKind kind, const std::vector<std::string>& csv_paths,
                     const Scenario* scenario, const PlotOptions& options,
                     const std::vector<std::string>& labels = {});
// The files RenderPlot would write for `stem` (script first, then PNG, SVG as asked).
PlotFiles PlannedPlotFiles(const std::string& stem, const PlotOptions& options);

// Convenience: read the CSV files, build and render. Used by `hhadp plot` and by
// train/drive/evaluate at the end of their run. Input files of `trajectory` and
// `distribution`: exactly one; `couplers`: the group-model CSV and/or the full-model
// CSV; `convergence`: one or more (labels default to the file stems).
PlotFiles MakePlot(PlotKind kind, const std::vector<std::string>& csv_paths,
                   const Scenario* scenario, const PlotOptions& options,
                   const std::vector<std::string>& labels = {});

// The peak |coupler force| of a trip, one definition for the trajectory and coupler
// plot titles and the report: the largest `peak_coupler_kN` of the trajectory CSV,
// which is the largest |f| over every coupler of the model (the N - 1 inter-group
// couplers of the group model, all couplers of the full model) and every integration
// sub-step. The `coupler_kN_cK` columns are samples at the epoch ends only, so their
// largest |f| can be well below it; a CSV without `peak_coupler_kN` falls back to them
// and says so in `definition`.
struct PeakCouplerForce {
  double kN = 0.0;
  std::string definition;  // e.g. "max over all couplers and integration sub-steps"
};
PeakCouplerForce TripPeakCouplerForce(const CsvTable& trajectory);
// "peak |coupler force| 130.4 kN (max over all couplers and integration sub-steps)"
std::string PeakCouplerText(const PeakCouplerForce& peak);

// A figure for people: 4 significant digits ("130.4", "0.1235"), every digit of the
// integer part from 1000 on ("47313"), and from 10⁵ on and below 10⁻³ a power of ten
// ("5.871×10⁶", "2.5×10⁻⁴").
std::string FormatFigure(double value);

// Moving average over the last `window` values (shorter at the start).
std::vector<double> MovingAverage(const std::vector<double>& values, int window);

}  // namespace hhadp::report
