// `hhadp simulate`: one trip of a schedule or a rule on the group or full model.
#include <iostream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "app/cli.h"
#include "common/error.h"
#include "common/full_model.h"
#include "common/group_model.h"
#include "common/rule_policies.h"
#include "common/scenario.h"
#include "common/simulator.h"

namespace hhadp::cli {

RunFn SetupSimulate(CLI::App& app, GlobalOptions& g) {
  struct Opts {
    std::string scenario, schedule, rule, model = "group", out, substeps_out;
    std::uint64_t seed = 0;
    bool seed_set = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("simulate", "Simulate one trip under a schedule or a rule");
  sub->footer(
      "Examples:\n"
      "  hhadp simulate --scenario scenarios/case1.toml --schedule sched.csv --out traj.csv\n"
      "  hhadp simulate --scenario scenarios/case2.toml --rule lcs --model full --seed 7");
  sub->add_option("--scenario", o->scenario, "Scenario TOML file")
      ->required()
      ->check(CLI::ExistingFile);
  auto* sched =
      sub->add_option("--schedule", o->schedule, "Notch schedule CSV (time_s,notch_kPa[_gN]...)")
          ->check(CLI::ExistingFile);
  auto* rule = sub->add_option("--rule", o->rule, "Rule strategy instead of a schedule")
                   ->check(CLI::IsMember(EnumNameList<RuleKind>()));
  sched->excludes(rule);
  sub->add_option("--model", o->model, "Train model")->check(CLI::IsMember({"group", "full"}));
  sub->add_option("--seed", o->seed, "Disturbance seed (default: the scenario's case.seed)");
  sub->add_option("--out", o->out, "Write the per-epoch trajectory CSV here");
  sub->add_option("--substeps-out", o->substeps_out,
                  "Write the per-sub-step trace CSV here (group model)");
  AddDryRunFlag(sub, g, "the resolved scenario (TOML, defaults included)");
  return [o, sub, &g]() -> int {
    if (o->schedule.empty() && o->rule.empty())
      throw InputError(fmt::format("simulate: give --schedule FILE or --rule {}",
                                   fmt::join(EnumNameList<RuleKind>(), "|")));
    Scenario sc = LoadScenario(o->scenario);
    if (sub->count("--seed")) sc.trip.seed = o->seed;
    if (g.dry_run) {
      if (!o->schedule.empty()) LoadScheduleCsv(o->schedule, sc);  // checked, not run
      if (!o->rule.empty()) MakeRulePolicy(o->rule, sc);
      std::cout << fmt::format("# hhadp simulate: {}, {} model, seed {}{}{}\n",
                               o->schedule.empty() ? "rule " + o->rule : "schedule " + o->schedule,
                               o->model, sc.trip.seed, o->out.empty() ? "" : ", out " + o->out,
                               o->substeps_out.empty() ? "" : ", substeps " + o->substeps_out);
      std::cout << ScenarioToToml(sc);
      return kExitOk;
    }
    const GroupModel model(sc);
    std::unique_ptr<Policy> policy;
    if (!o->schedule.empty())
      policy = std::make_unique<SchedulePolicy>(LoadScheduleCsv(o->schedule, sc), "schedule");
    else
      policy = MakeRulePolicy(o->rule, sc);
    TripOptions topt;
    topt.seed = sc.trip.seed;
    topt.keep_substeps = !o->substeps_out.empty();
    const TripSummary s = o->model == "full" ? RunTripFull(FullModel(sc), model, *policy, topt)
                                             : RunTrip(model, *policy, topt);
    if (!o->out.empty()) WriteTrajectoryCsv(o->out, s, sc);
    if (!o->substeps_out.empty()) WriteSubstepCsv(o->substeps_out, s, sc.train.groups());
    std::cout << fmt::format("scenario               {} ({})\n", sc.name, sc.hash.substr(0, 12));
    std::cout << FormatSummary(s);
    // An illegal schedule is an input error: name the first broken rule and epoch.
    if (!o->schedule.empty()) {
      for (const auto& v : s.violations)
        if (v.rule != Rule::kSpeedLimit && v.rule != Rule::kArrival)
          throw InputError(fmt::format("{}: illegal schedule at epoch {} (t = {} s): {}: {}",
                                       o->schedule, v.epoch, v.epoch * sc.trip.decision_step_s,
                                       RuleName(v.rule), v.detail));
    }
    return kExitOk;
  };
}

}  // namespace hhadp::cli
