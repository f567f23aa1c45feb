// `hhadp drive`: the online controller (paper "online part"). A learned table drives
// one trip in closed loop with the simulator: at every decision epoch the action is
// looked up from the table (TablePolicy: greedy over the legal candidates whose cells
// were visited in training); a state outside the table falls back to LCS and is
// counted (docs/LEARNING.md "Driving with a table"). `--controller rollout` improves
// the table online by rollouts on the model it drives (trainer/policies/rollout_policy.h).
#include <filesystem>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "common/error.h"
#include "common/full_model.h"
#include "common/scenario.h"
#include "common/simulator.h"
#include "report/plots.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/rollout_policy.h"
#include "trainer/policies/table_policy.h"

namespace hhadp::cli {

namespace {

namespace fs = std::filesystem;

struct DriveOptions {
  std::string policy, scenario, model = "group", controller = "table", out;
  std::uint64_t seed = 0, path_id = kEvaluationPathBase;
  bool no_plots = false;
};

CLI::App* AddDriveCommand(CLI::App& app, GlobalOptions& g, DriveOptions& o) {
  CLI::App* sub = app.add_subcommand(
      "drive", "Drive one trip with a learned table (online controller, closed loop)");
  sub->footer(
      "Each epoch the greedy action of the table is taken; when no legal candidate leads to\n"
      "a visited cell the learner's base rule decides (LCS, or lcs_fence_damped with a\n"
      "controlled dynamic brake: a fallback, counted and reported).\n"
      "The table must have been learned for this scenario (hash) with its train.toml.\n"
      "Writes DIR/trajectory.csv and the plots trajectory.png, couplers.png (+ .svg).\n"
      "With --controller rollout each decision scores the table's candidates by running the\n"
      "table to the end of the trip from each (docs/LEARNING.md \"Rollout\"): about 0.3 s\n"
      "per decision on the full model. ADP tables only; the speed margin is DIR's\n"
      "train.toml [controller] speed_margin_kmh.\n"
      "Example:\n"
      "  hhadp drive --policy runs/case1 --scenario scenarios/case1.toml --model full --out "
      "drive1");
  sub->add_option("--policy", o.policy, "Policy directory (the --out DIR of `hhadp train`)")
      ->required();
  sub->add_option("--scenario", o.scenario, "Scenario TOML file")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--model", o.model, "Train model")->check(CLI::IsMember({"group", "full"}));
  sub->add_option("--controller", o.controller,
                  "table: the table's greedy action; rollout: one step of policy improvement "
                  "over it, rolling out on the --model driven (calm scenarios only)")
      ->check(CLI::IsMember({"table", "rollout"}));
  sub->add_option("--seed", o.seed, "Disturbance seed (default: the scenario's case.seed)");
  sub->add_option("--path-id", o.path_id,
                  "Disturbance path id (default 2^40: the first held-out evaluation path)");
  sub->add_option("--out", o.out, "Output directory (default: DIR/drive_<model>)");
  sub->add_flag("--no-plots", o.no_plots, "Skip the plots (no gnuplot needed)");
  AddDryRunFlag(sub, g, "the resolved trip (table loaded and checked) as JSON");
  return sub;
}

void PrintDriveDryRun(const DriveOptions& o, const Scenario& sc, const LoadedTablePolicy& table,
                      const fs::path& out) {
  nlohmann::ordered_json j;
  j["command"] = "drive";
  j["policy"] = {{"dir", o.policy},
                 {"algorithm", ToString(table.algorithm())},
                 {"visited_cells", table.table().touched()}};
  j["controller"] = o.controller;
  j["scenario"] = {{"path", o.scenario}, {"name", sc.name}, {"hash", sc.hash}};
  j["model"] = o.model;
  j["seed"] = sc.trip.seed;
  j["path_id"] = o.path_id;
  j["out"] = out.string();
  j["plots"] = !o.no_plots;
  j["writes"] = {(out / "trajectory.csv").string()};
  if (!o.no_plots)
    for (const char* f : {"trajectory.png", "trajectory.svg", "couplers.png", "couplers.svg"})
      j["writes"].push_back((out / f).string());
  std::cout << j.dump(2) << "\n";
}

// The trajectory and coupler plots of the trip in `csv`; `driver` names the controller
// in their titles. A plot that cannot be drawn warns.
void DrawDrivePlots(const fs::path& out, const fs::path& csv, const Scenario& sc,
                    const std::string& driver, const std::string& model) {
  report::PlotOptions po;
  po.out_dir = out.string();
  po.scenario_name = sc.name;
  auto attempt = [&](report::PlotKind kind, const std::string& stem, const std::string& what) {
    po.stem = stem;
    po.title = fmt::format("{} — {} driving ({} model): {}", sc.name, driver, model, what);
    try {
      report::MakePlot(kind, {csv.string()}, &sc, po);
    } catch (const std::exception& e) {
      logging::Warn(fmt::format("{}.png not drawn: {}", stem, e.what()));
    }
  };
  attempt(report::PlotKind::kTrajectory, "trajectory", "speed, grade and notches");
  attempt(report::PlotKind::kCouplers, "couplers", "coupler forces");
}

int RunDrive(const DriveOptions& o, bool seed_given, const GlobalOptions& g) {
  Scenario sc = LoadScenario(o.scenario);
  if (seed_given) sc.trip.seed = o.seed;
  // The rollout (rollout:DIR, or rollout_full:DIR on the full model) over the table.
  const bool use_rollout = o.controller == "rollout";
  const char* rollout_name = o.model == "full" ? "rollout_full" : "rollout";
  if (use_rollout) CheckRolloutScenario(sc, fmt::format("{}:{}", rollout_name, o.policy));
  LoadedTablePolicy table(o.policy, sc,
                          use_rollout ? std::optional(Algorithm::kAdp) : std::nullopt);
  std::optional<RolloutPolicy> rollout;
  if (use_rollout)
    rollout.emplace(table.problem(), table, rollout_name,
                    o.model == "full" ? RolloutModel::kFull : RolloutModel::kGroup);
  Policy& policy = rollout ? static_cast<Policy&>(*rollout) : table;
  const fs::path out = o.out.empty() ? fs::path(o.policy) / ("drive_" + o.model) : fs::path(o.out);
  if (g.dry_run) {
    PrintDriveDryRun(o, sc, table, out);
    return kExitOk;
  }
  fs::create_directories(out);
  TripOptions topt;
  topt.seed = sc.trip.seed;
  topt.path_id = o.path_id;
  const GroupModel model(sc);
  TripSummary s = o.model == "full" ? RunTripFull(FullModel(sc), model, policy, topt)
                                    : RunTrip(model, policy, topt);
  s.policy = policy.name();
  const fs::path csv = out / "trajectory.csv";
  WriteTrajectoryCsv(csv.string(), s, sc);
  std::cout << fmt::format("scenario               {} ({})\n", sc.name, sc.hash.substr(0, 12));
  std::cout << fmt::format("policy                 {} ({} table, {} visited cells)\n", o.policy,
                           ToString(table.algorithm()), table.table().touched());
  std::cout << FormatSummary(s);
  if (rollout)
    std::cout << fmt::format("controller             rollout over the table on the {} model\n",
                             o.model);
  else
    std::cout << fmt::format("fallbacks              {} of {} decisions (LCS decided)\n",
                             s.fallbacks, s.epochs);
  if (!o.no_plots)
    DrawDrivePlots(
        out, csv, sc,
        rollout ? fmt::format("{} over the {} table", s.policy, table.name()) : s.policy + " table",
        o.model);
  std::cout << fmt::format("wrote                  {}/trajectory.csv{}\n", out.string(),
                           o.no_plots ? "" : ", trajectory.png, couplers.png");
  return kExitOk;
}

}  // namespace

RunFn SetupDrive(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<DriveOptions>();
  CLI::App* sub = AddDriveCommand(app, g, *o);
  return [o, sub, &g]() -> int { return RunDrive(*o, sub->count("--seed") > 0, g); };
}

}  // namespace hhadp::cli
