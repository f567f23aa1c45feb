// `hhadp report DIR`: a self-contained HTML page and a Markdown twin of a run.
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "common/scenario.h"
#include "report/html_report.h"

namespace hhadp::cli {

RunFn SetupReport(CLI::App& app, GlobalOptions& g) {
  struct Opts {
    std::string dir, scenario, title;
    bool no_plots = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "report", "Write DIR/report.html (self-contained) and DIR/report.md from a run's files");
  sub->footer(
      "Reads whatever DIR holds: summary.json, summary*.txt, evaluation.csv, runs.csv,\n"
      "trajectory*.csv, greedy_trajectory.csv, convergence*.csv and *.png; draws the plots\n"
      "that are missing. The page leads with the key figures and the comparison of methods,\n"
      "then the plots, then the configuration (folded).\n"
      "Example:\n"
      "  hhadp evaluate --scenario scenarios/case2.toml --policies lcs,ics --out eval\n"
      "  hhadp report eval --scenario scenarios/case2.toml   # then open eval/report.html");
  sub->add_option("dir", o->dir, "Run directory")->required()->check(CLI::ExistingDirectory);
  sub->add_option("--scenario", o->scenario, "Scenario TOML (limits and grade in new plots)")
      ->check(CLI::ExistingFile);
  sub->add_option("--title", o->title, "Page title (default: hhadp report: <dir name>)");
  sub->add_flag("--no-plots", o->no_plots, "Do not draw missing plots (no gnuplot needed)");
  AddDryRunFlag(sub, g, "the files it would read, draw and write (JSON)");
  return [o, &g]() -> int {
    const std::optional<Scenario> sc =
        o->scenario.empty() ? std::nullopt : std::optional(LoadScenario(o->scenario));
    report::ReportOptions ro;
    ro.dir = o->dir;
    ro.title = o->title;
    ro.scenario = sc ? &*sc : nullptr;
    ro.make_missing_plots = !o->no_plots;
    if (g.dry_run) {
      const report::ReportPlan plan = report::PlanReport(ro);
      nlohmann::ordered_json j;
      j["command"] = "report";
      j["dir"] = o->dir;
      j["title"] =
          o->title.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(o->title);
      j["scenario"] = sc ? nlohmann::ordered_json{{"path", o->scenario}, {"name", sc->name}}
                         : nlohmann::ordered_json(nullptr);
      j["reads"] = plan.inputs;
      j["draws"] = plan.plots_to_draw;
      j["writes"] = {plan.html, plan.markdown};
      std::cout << j.dump(2) << "\n";
      return kExitOk;
    }
    const auto files = report::WriteReport(ro);
    for (const auto& w : files.warnings) logging::Warn(w);
    if (!g.quiet)
      std::cout << "html      " << files.html << "\nmarkdown  " << files.markdown << "\nimages    "
                << files.images.size() << "\n";
    return kExitOk;
  };
}

}  // namespace hhadp::cli
