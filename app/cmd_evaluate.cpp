// `hhadp evaluate`: Monte Carlo comparison of policies on common disturbance paths
// (paper Table 2), with tables, per-run CSV and plots.
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "common/error.h"
#include "common/progress.h"
#include "common/scenario.h"
#include "report/gnuplot.h"
#include "report/plots.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/registry.h"

namespace hhadp::cli {
namespace {

namespace fs = std::filesystem;

// Distribution plot and, per method, the trajectory and coupler plots of run 0.
// Plots are a bonus to the tables: a failure is a warning, not a failed evaluation.
void DrawEvaluationPlots(const EvaluationResult& res, const Scenario& sc, const fs::path& out) {
  report::PlotOptions po;
  po.out_dir = out.string();
  po.scenario_name = sc.name;
  auto attempt = [&](report::PlotKind kind, const fs::path& csv, const std::string& stem) {
    po.stem = stem;
    try {
      report::MakePlot(kind, {csv.string()}, &sc, po);
    } catch (const std::exception& e) {
      logging::Warn(fmt::format("{}.png not drawn: {}", stem, e.what()));
    }
  };
  attempt(report::PlotKind::kDistribution, out / "runs.csv", "distribution");
  for (const auto& trip : res.first_trips) {
    po.title =
        fmt::format("{} — {} (evaluation run 0): speed, grade and notches", sc.name, trip.policy);
    attempt(report::PlotKind::kTrajectory, out / ("trajectory_" + trip.policy + ".csv"),
            "trajectory_" + trip.policy);
    po.title = fmt::format("{} — {} (evaluation run 0): coupler forces", sc.name, trip.policy);
    attempt(report::PlotKind::kCouplers, out / ("trajectory_" + trip.policy + ".csv"),
            "couplers_" + trip.policy);
  }
}

struct EvaluateOptions {
  std::string scenario, policies = "lcs,ics", model = "group", out, progress_log;
  int runs = 100;
  std::uint64_t seed = 0;
  bool no_plots = false;
  bool no_disturbance = false;
};

CLI::App* AddEvaluateCommand(CLI::App& app, GlobalOptions& g, EvaluateOptions& o) {
  CLI::App* sub = app.add_subcommand(
      "evaluate", "Monte Carlo evaluation of policies on common disturbance paths (Table 2)");
  sub->footer(fmt::format(
      "Policies: {} (learners add adp:DIR, q:DIR).\n"
      "Run r uses disturbance path id 2^40 + r: never a training path (ids < 2^40).\n"
      "Writes DIR/evaluation.md, evaluation.csv, runs.csv, trajectory_<method>.csv (run 0)\n"
      "and the plots distribution.png, trajectory_<method>.png, couplers_<method>.png.\n"
      "Example:\n"
      "  hhadp evaluate --scenario scenarios/case2.toml --policies lcs,ics --runs 100 --out eval",
      fmt::join(StandardPolicies().Usages(), ", ")));
  sub->add_option("--scenario", o.scenario, "Scenario TOML file")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--policies", o.policies, "Comma-separated policy specs (default: lcs,ics)");
  sub->add_option("--runs", o.runs, "Monte Carlo runs per policy")->check(CLI::Range(1, 1000000));
  sub->add_option("--seed", o.seed, "Disturbance seed (default: the scenario's case.seed)");
  sub->add_option("--model", o.model, "Train model")->check(CLI::IsMember({"group", "full"}));
  sub->add_option("--out", o.out, "Output directory")->required();
  sub->add_option("--progress-log", o.progress_log,
                  "Also write progress as JSON lines here (even with --quiet)");
  sub->add_flag("--no-plots", o.no_plots, "Skip the plots (no gnuplot needed)");
  sub->add_flag("--no-disturbance", o.no_disturbance,
                "Drive every run with w = 0: the part of the objective the disturbance does not "
                "cause (the policies still plan for the scenario's disturbance)");
  AddDryRunFlag(sub, g, "the resolved evaluation (policies checked) as JSON");
  return sub;
}

// Every policy is made (tables loaded and checked against the scenario); no trip runs.
void PrintEvaluateDryRun(const EvaluateOptions& o, const Scenario& sc, const EvaluationOptions& eo,
                         const std::vector<std::string>& specs, const fs::path& out) {
  const std::vector<std::string> labels = PolicyLabels(specs);
  nlohmann::ordered_json policies = nlohmann::ordered_json::array();
  std::vector<std::string> writes;
  for (const char* f : {"evaluation.md", "evaluation.csv", "runs.csv"})
    writes.push_back((out / f).string());
  for (size_t i = 0; i < specs.size(); ++i) {
    const auto policy = StandardPolicies().Make(specs[i], sc);
    CheckPolicyModel(*policy, specs[i], eo.model);
    policies.push_back({{"spec", specs[i]}, {"label", labels[i]}, {"policy", policy->name()}});
    writes.push_back((out / ("trajectory_" + labels[i] + ".csv")).string());
  }
  nlohmann::ordered_json j;
  j["command"] = "evaluate";
  j["scenario"] = {{"path", o.scenario}, {"name", sc.name}, {"hash", sc.hash}};
  j["policies"] = policies;
  j["runs"] = eo.runs;
  j["seed"] = eo.seed;
  j["path_ids"] = fmt::format("{}..{}", eo.first_path_id,
                              eo.first_path_id + static_cast<std::uint64_t>(eo.runs) - 1);
  j["model"] = o.model;
  j["no_disturbance"] = eo.no_disturbance;
  j["out"] = out.string();
  j["plots"] = !o.no_plots;
  j["progress_log"] = o.progress_log.empty() ? nlohmann::ordered_json(nullptr)
                                             : nlohmann::ordered_json(o.progress_log);
  j["writes"] = writes;
  std::cout << j.dump(2) << "\n";
}

int RunEvaluate(const EvaluateOptions& o, bool seed_given, const GlobalOptions& g) {
  const Scenario sc = LoadScenario(o.scenario);
  EvaluationOptions eo;
  eo.runs = o.runs;
  eo.seed = seed_given ? o.seed : sc.trip.seed;
  eo.model = ParseEvaluationModel(o.model);
  eo.no_disturbance = o.no_disturbance;
  const auto specs = SplitPolicySpecs(o.policies);
  const fs::path out(o.out);
  if (g.dry_run) {
    PrintEvaluateDryRun(o, sc, eo, specs, out);
    return kExitOk;
  }
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory: {}", o.out, ec.message()));

  // A live line on a terminal, plain lines every 5 s otherwise; the JSON log besides.
  ProgressOptions popt = ProgressFor(g, "evaluate", static_cast<long>(specs.size()) * o.runs, 5.0);
  popt.objective_name = "trip objective";
  popt.json_path = o.progress_log;
  logging::Debug(fmt::format("evaluate: {} policies x {} runs, seed {}, {} model, out {}",
                             specs.size(), eo.runs, eo.seed, o.model, out.string()));
  Progress progress(popt);
  const EvaluationResult res = Evaluate(sc, specs, StandardPolicies(), eo, &progress);
  progress.Finish();

  const std::string md = FormatEvaluationMarkdown(res);
  std::ofstream(out / "evaluation.md") << md;
  WriteEvaluationCsv((out / "evaluation.csv").string(), res);
  WriteRunsCsv((out / "runs.csv").string(), res);
  for (const auto& trip : res.first_trips)
    WriteTrajectoryCsv((out / ("trajectory_" + trip.policy + ".csv")).string(), trip, sc);
  std::cout << md;
  if (!o.no_plots) DrawEvaluationPlots(res, sc, out);
  if (!g.quiet) std::cout << fmt::format("\nresults in {}/\n", out.string());
  return kExitOk;
}

}  // namespace

RunFn SetupEvaluate(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<EvaluateOptions>();
  CLI::App* sub = AddEvaluateCommand(app, g, *o);
  return [o, sub, &g]() -> int { return RunEvaluate(*o, sub->count("--seed") > 0, g); };
}

}  // namespace hhadp::cli
