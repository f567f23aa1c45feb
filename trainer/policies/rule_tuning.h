#pragma once
// Tuning a dynamic-brake rule's [baselines] setting on a scenario (MODEL.md §9: "tuned
// per scenario to the best legal value"): the rule is evaluated at every value of a
// grid on common disturbance paths, and the best value is the one with the lowest mean
// objective among those whose every run is legal (on time, under every limit, no rule
// broken).
#include <string>
#include <vector>

#include "common/rule_policies.h"
#include "common/scenario.h"
#include "trainer/policies/evaluation.h"

namespace hhadp {

struct TuningPoint {
  double value = 0.0;
  MethodStatistics stats;
  bool legal = false;
};

struct TuningResult {
  RuleKind rule = RuleKind::kLcsFence;
  std::string key;  // "baselines.fence_base_fraction", ...
  std::vector<TuningPoint> points;
  int best = -1;  // index into points, −1 when no value is legal
};

// The [baselines] key a rule reads; InputError for a rule without one (lcs, ics).
std::string TunedKey(RuleKind rule);
// The default grid of a rule's setting: fractions 0.10 .. 1.00 by 0.05, margins 0 .. 10
// km/h by 0.5.
std::vector<double> DefaultTuningGrid(RuleKind rule);
// Evaluates `rule` at every value (InputError for a value the scenario would refuse).
TuningResult TuneRule(const Scenario& scenario, RuleKind rule, const std::vector<double>& values,
                      const EvaluationOptions& options);
// Markdown table of the sweep and the line to put in the scenario's [baselines].
std::string FormatTuningMarkdown(const Scenario& scenario, const TuningResult& result,
                                 const EvaluationOptions& options);

}  // namespace hhadp
