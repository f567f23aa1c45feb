#include "trainer/policies/rule_tuning.h"

#include <fmt/format.h>

#include "common/error.h"
#include "common/units.h"

namespace hhadp {

namespace {

// The [baselines] setting of each rule that has one: its key and its field.
struct TunedSetting {
  RuleKind rule;
  const char* key;
  double BaselineParams::*field;
};
constexpr TunedSetting kTunedSettings[] = {
    {RuleKind::kLcsFence, "fence_base_fraction", &BaselineParams::fence_base_fraction},
    {RuleKind::kLcsFenceDamped, "fence_base_fraction", &BaselineParams::fence_base_fraction},
    {RuleKind::kLcsConstDb, "const_db_fraction", &BaselineParams::const_db_fraction},
    {RuleKind::kLcsSyncDb, "sync_db_margin_kmh", &BaselineParams::sync_db_margin_kmh},
};

const TunedSetting& Setting(RuleKind rule) {
  for (const auto& t : kTunedSettings)
    if (t.rule == rule) return t;
  throw InputError(
      fmt::format("rule '{}' has no setting to tune (lcs_fence, lcs_fence_damped, lcs_const_db, "
                  "lcs_sync_db have)",
                  ToString(rule)));
}

}  // namespace

std::string TunedKey(RuleKind rule) {
  return std::string("baselines.") + Setting(rule).key;
}

std::vector<double> DefaultTuningGrid(RuleKind rule) {
  std::vector<double> grid;
  if (rule == RuleKind::kLcsSyncDb) {
    for (int k = 0; k <= 20; ++k) grid.push_back(0.5 * k);
  } else {
    for (int k = 2; k <= 20; ++k) grid.push_back(0.05 * k);
  }
  return grid;
}

TuningResult TuneRule(const Scenario& scenario, RuleKind rule, const std::vector<double>& values,
                      const EvaluationOptions& options) {
  TuningResult result;
  result.rule = rule;
  result.key = TunedKey(rule);
  if (values.empty()) throw InputError("tune: no values to try");
  const std::string name(ToString(rule));
  PolicyFactory rules;
  RegisterRulePolicies(rules);
  for (double value : values) {
    Scenario s = scenario;
    s.baselines.*Setting(rule).field = value;
    s.Validate(fmt::format("tune: {} = {}", result.key, value));
    const EvaluationResult r = Evaluate(s, {name}, rules, options);
    TuningPoint p;
    p.value = value;
    p.stats = r.methods.front();
    p.legal = p.stats.rule_violations == 0 && p.stats.late_runs == 0 &&
              p.stats.runs_with_speed_violation == 0;
    result.points.push_back(p);
    const auto i = static_cast<int>(result.points.size()) - 1;
    if (p.legal && (result.best < 0 ||
                    p.stats.mean_objective_N2 < result.points[result.best].stats.mean_objective_N2))
      result.best = i;
  }
  return result;
}

std::string FormatTuningMarkdown(const Scenario& scenario, const TuningResult& res,
                                 const EvaluationOptions& options) {
  std::string out = fmt::format(
      "## Tuning {} on {} ({} model, {} runs per value, seed {}{})\n\n| {} | mean objective "
      "(kN²) | peak coupler (kN) | worst margin (km/h) | latest arrival (s) | legal |\n"
      "|---:|---:|---:|---:|---:|---|\n",
      ToString(res.rule), scenario.name, EvaluationModelName(options.model), options.runs,
      options.seed, options.no_disturbance ? ", without disturbance" : "", res.key);
  for (size_t i = 0; i < res.points.size(); ++i) {
    const TuningPoint& p = res.points[i];
    out += fmt::format("| {:g} | {:.4g} | {:.1f} | {:.2f} | {:.1f} | {}{} |\n", p.value,
                       N2_to_kN2(p.stats.mean_objective_N2), N_to_kN(p.stats.max_peak_coupler_N),
                       mps_to_kmh(p.stats.min_speed_margin_mps), p.stats.max_arrival_time_s,
                       p.legal ? "yes" : "no", static_cast<int>(i) == res.best ? " (best)" : "");
  }
  const std::string key = res.key.substr(res.key.find('.') + 1);
  if (res.best >= 0)
    out += fmt::format("\nBest legal value: put `{} = {:g}` in the scenario's [baselines].\n", key,
                       res.points[res.best].value);
  else
    out += "\nNo value of the grid is legal in every run.\n";
  return out;
}

}  // namespace hhadp
