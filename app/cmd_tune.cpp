// `hhadp tune`: the best legal setting of a dynamic-brake rule on a scenario.
#include <iostream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "app/cli.h"
#include "common/error.h"
#include "common/scenario.h"
#include "trainer/policies/rule_tuning.h"

namespace hhadp::cli {

RunFn SetupTune(CLI::App& app, GlobalOptions& g) {
  struct Opts {
    std::string scenario, rule, model = "full";
    std::vector<double> values;
    int runs = 10;
    std::uint64_t seed = 0;
    bool no_disturbance = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "tune", "Sweep a dynamic-brake rule's [baselines] setting and report the best legal value");
  sub->footer(
      "Rules and settings: lcs_fence and lcs_fence_damped (fence_base_fraction), lcs_const_db\n"
      "(const_db_fraction), lcs_sync_db (sync_db_margin_kmh). Legal: every run on time, under\n"
      "every limit, no rule broken. Runs use the evaluation's disturbance paths (2^40 + r).\n"
      "Example:\n"
      "  hhadp tune --scenario scenarios/case2_dp.toml --rule lcs_fence --model full --runs 10");
  sub->add_option("--scenario", o->scenario, "Scenario TOML file")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--rule", o->rule, "Rule to tune")
      ->required()
      ->check(CLI::IsMember({"lcs_fence", "lcs_fence_damped", "lcs_const_db", "lcs_sync_db"}));
  sub->add_option(
      "--values", o->values,
      "Values to try (default: fractions 0.10..1.00 by 0.05; margins 0..10 km/h by 0.5)");
  sub->add_option("--runs", o->runs, "Runs per value")->check(CLI::Range(1, 100000));
  sub->add_option("--seed", o->seed, "Disturbance seed (default: the scenario's case.seed)");
  sub->add_option("--model", o->model, "Train model")->check(CLI::IsMember({"group", "full"}));
  sub->add_flag("--no-disturbance", o->no_disturbance, "Drive every run with w = 0");
  AddDryRunFlag(sub, g, "the rule, the grid and the scenario checked");
  return [o, sub, &g]() -> int {
    const Scenario sc = LoadScenario(o->scenario);
    const RuleKind rule = *FromString<RuleKind>(o->rule);
    MakeRulePolicy(o->rule, sc);  // refuses a scenario that holds the dynamic brake at max
    const std::vector<double> values = o->values.empty() ? DefaultTuningGrid(rule) : o->values;
    EvaluationOptions eo;
    eo.runs = o->runs;
    eo.seed = sub->count("--seed") ? o->seed : sc.trip.seed;
    eo.model = ParseEvaluationModel(o->model);
    eo.no_disturbance = o->no_disturbance;
    eo.keep_first_trajectory = false;
    if (g.dry_run) {
      std::cout << fmt::format("# hhadp tune: {} ({}) on {}, values {}, {} runs, {} model\n",
                               o->rule, TunedKey(rule), sc.name, fmt::join(values, ", "), eo.runs,
                               o->model);
      return kExitOk;
    }
    const TuningResult r = TuneRule(sc, rule, values, eo);
    std::cout << FormatTuningMarkdown(sc, r, eo);
    return kExitOk;
  };
}

}  // namespace hhadp::cli
