// `hhadp plot`: gnuplot figures of trajectories, coupler forces, learning curves and
// Monte Carlo distributions from the CSV files hhadp writes.
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "common/error.h"
#include "common/scenario.h"
#include "report/plots.h"

namespace hhadp::cli {

namespace {

struct PlotCommandOptions {
  std::string kind, scenario, out = ".", stem, title, formats = "png,svg";
  std::vector<std::string> in, labels;
  bool log_y = false;
  int window = 0;
  int width_px = 1280, height_px = 0;
};

CLI::App* AddPlotCommand(CLI::App& app, GlobalOptions& g, PlotCommandOptions& o) {
  CLI::App* sub = app.add_subcommand("plot",
                                     "Draw trajectory, coupler, convergence or "
                                     "Monte Carlo plots (PNG + SVG + .gp script)");
  sub->footer(
      "Kinds and inputs:\n"
      "  trajectory    one trajectory CSV (hhadp simulate --out); --scenario adds limits, grade\n"
      "  couplers      the group-model trajectory CSV and/or the full-model one\n"
      "  convergence   one or more CSVs iteration,objective_kN2[,moving_average_kN2]\n"
      "  distribution  runs.csv of hhadp evaluate\n"
      "Examples:\n"
      "  hhadp plot --kind trajectory --in traj.csv --scenario scenarios/case2.toml --out plots\n"
      "  hhadp plot --kind convergence --in adp.csv --in q.csv --labels ADP,Q-learning --log-y\n"
      "  hhadp plot --kind distribution --in eval/runs.csv --out eval");
  sub->add_option("--kind", o.kind, "trajectory|couplers|convergence|distribution")
      ->required()
      ->check(CLI::IsMember({"trajectory", "couplers", "convergence", "distribution"}));
  sub->add_option("--in", o.in, "Input CSV (repeat for several)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--scenario", o.scenario, "Scenario TOML (speed limits, grade, name)")
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o.out, "Output directory (default: .)");
  sub->add_option("--name", o.stem, "File name stem (default: the kind)");
  sub->add_option("--title", o.title, "Plot title (default: kind and scenario name)");
  sub->add_option("--labels", o.labels, "Legend labels of the --in files (convergence)")
      ->delimiter(',');
  sub->add_flag("--log-y", o.log_y, "Logarithmic objective axis (convergence)");
  sub->add_option("--window", o.window,
                  "Moving-average window in iterations (convergence; 0: the CSV's column)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--format", o.formats, "png,svg | png | svg");
  sub->add_option("--width", o.width_px, "Image width in pixels")->check(CLI::Range(200, 8000));
  sub->add_option("--height", o.height_px, "Image height in pixels (0: by kind)");
  AddDryRunFlag(sub, g, "the resolved plot (inputs checked, files it would write) as JSON");
  return sub;
}

report::PlotOptions ToPlotOptions(const PlotCommandOptions& o) {
  if (o.formats != "png" && o.formats != "svg" && o.formats != "png,svg" && o.formats != "svg,png")
    throw InputError(fmt::format("--format {}: must be png, svg or png,svg", o.formats));
  report::PlotOptions po;
  po.out_dir = o.out;
  po.stem = o.stem;
  po.title = o.title;
  po.log_y = o.log_y;
  po.moving_average_window = o.window;
  po.width_px = o.width_px;
  po.height_px = o.height_px;
  po.png = o.formats.find("png") != std::string::npos;
  po.svg = o.formats.find("svg") != std::string::npos;
  return po;
}

// Reads and checks the inputs and builds the script; writes and runs nothing.
void PrintPlotDryRun(const PlotCommandOptions& o, report::PlotKind kind, const Scenario* sc,
                     const report::PlotOptions& po) {
  const report::PlotScript script = report::BuildPlot(kind, o.in, sc, po, o.labels);
  const report::PlotFiles planned = report::PlannedPlotFiles(script.stem, po);
  nlohmann::ordered_json j;
  j["command"] = "plot";
  j["kind"] = o.kind;
  j["in"] = o.in;
  j["labels"] = o.labels;
  j["scenario"] = sc ? nlohmann::ordered_json{{"path", o.scenario}, {"name", sc->name}}
                     : nlohmann::ordered_json(nullptr);
  j["out"] = o.out;
  j["stem"] = script.stem;
  j["title"] = o.title.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(o.title);
  j["formats"] = o.formats;
  j["width_px"] = o.width_px;
  j["height_px"] = o.height_px;
  j["log_y"] = o.log_y;
  j["window"] = o.window;
  j["writes"] = {planned.script};
  for (const auto& f : planned.images) j["writes"].push_back(f);
  std::cout << j.dump(2) << "\n";
}

int RunPlot(const PlotCommandOptions& o, const GlobalOptions& g) {
  const report::PlotOptions po = ToPlotOptions(o);
  const std::optional<Scenario> sc =
      o.scenario.empty() ? std::nullopt : std::optional(LoadScenario(o.scenario));
  const report::PlotKind kind = report::ParsePlotKind(o.kind);
  if (g.dry_run) {
    PrintPlotDryRun(o, kind, sc ? &*sc : nullptr, po);
    return kExitOk;
  }
  const auto files = report::MakePlot(kind, o.in, sc ? &*sc : nullptr, po, o.labels);
  if (!g.quiet) {
    std::cout << "script  " << files.script << "\n";
    for (const auto& f : files.images) std::cout << "image   " << f << "\n";
  }
  return kExitOk;
}

}  // namespace

RunFn SetupPlot(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<PlotCommandOptions>();
  AddPlotCommand(app, g, *o);
  return [o, &g]() -> int { return RunPlot(*o, g); };
}

}  // namespace hhadp::cli
