// The dynamic-brake rules and the learner's dynamic-brake choices (MODEL.md §9,
// docs/LEARNING.md "Distributed power").
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "common/error.h"
#include "common/full_model.h"
#include "common/simulator.h"
#include "trainer/aggregation.h"
#include "trainer/learning_problem.h"
#include "trainer/rule_policies.h"
#include "trainer/rule_tuning.h"

namespace hhadp {
namespace {

Scenario Load(const std::string& name) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name);
}

TEST(DynamicBrakeRules, AreRefusedWhenTheScenarioHoldsTheBrakeAtMax) {
  const Scenario c2 = Load("case2.toml");
  for (const char* rule : {"lcs_fence", "lcs_const_db", "lcs_sync_db"})
    EXPECT_THROW(MakeRulePolicy(rule, c2), InputError) << rule;
  EXPECT_NO_THROW(MakeRulePolicy("lcs", c2));
  EXPECT_THROW(MakeRulePolicy("lcs_magic", c2), InputError);
  EXPECT_THROW(TunedKey(RuleKind::kLcs), InputError);
}

TEST(DynamicBrakeRules, FenceOffsetsEachLocomotiveByItsGroupsLineForce) {
  const Scenario s = Load("case2_dp.toml");
  const GroupModel m(s);
  GroupState x = m.InitialState();
  x.distance_m = 3500.0;  // the train spans −12 ‰ and the −6 ‰ ahead
  const double f_max = s.train.rheostatic_brake_max_N;
  NotchAction clipped, kept;
  FenceCommands(m, x, 0.5 * f_max, 0.0, false, clipped);
  FenceCommands(m, x, 0.5 * f_max, 0.0, true, kept);
  double sum = 0.0;
  for (int g = 0; g < 4; ++g) {
    EXPECT_GE(kept.dynamic_brake_N[g], 0.0);
    EXPECT_LE(kept.dynamic_brake_N[g], f_max);
    sum += kept.dynamic_brake_N[g];
  }
  EXPECT_NEAR(sum, 2.0 * f_max, 1.0);  // n · base
  // The lead group is on the gentler grade: it brakes least.
  EXPECT_LT(clipped.dynamic_brake_N[0], clipped.dynamic_brake_N[3]);
  EXPECT_LT(kept.dynamic_brake_N[0], kept.dynamic_brake_N[3]);
  // A base of F_max is every locomotive at its envelope.
  NotchAction full;
  FenceCommands(m, x, f_max, 0.0, true, full);
  for (int g = 0; g < 4; ++g) EXPECT_NEAR(full.dynamic_brake_N[g], f_max, 1.0);
}

TEST(DynamicBrakeRules, RulesSetTheirDynamicBrake) {
  const Scenario s = Load("case2_dp.toml");
  const GroupModel m(s);
  const BrakeRules rules(s.rules, 4, 3, s.trip.decision_step_s);
  const GroupState x = m.InitialState();
  RuleState rs;
  std::vector<NotchAction> allowed;
  rules.Enumerate(rs, x.time_s, x.speed_mps, allowed);
  const DecisionContext ctx{m, rules, x, rs, 0, allowed};
  auto decide = [&](const char* name) { return MakeRulePolicy(name, s)->Decide(ctx); };
  const NotchAction konst = decide("lcs_const_db");
  for (int g = 0; g < 4; ++g)
    EXPECT_DOUBLE_EQ(konst.dynamic_brake_N[g],
                     s.baselines.const_db_fraction * s.train.rheostatic_brake_max_N);
  const NotchAction lcs = decide("lcs");
  for (int g = 0; g < 4; ++g)
    EXPECT_DOUBLE_EQ(lcs.dynamic_brake_N[g], s.train.rheostatic_brake_max_N);
  // Released at 50 km/h under an 80 km/h limit: synchronous DP at the envelope.
  const NotchAction sync = decide("lcs_sync_db");
  EXPECT_EQ(sync.notch[0], 0);
  EXPECT_DOUBLE_EQ(sync.dynamic_brake_N[0], s.train.rheostatic_brake_max_N);
}

// The tuned settings of the shipped scenarios are legal on the full model.
TEST(DynamicBrakeRules, TunedRulesAreLegalOnTheShippedScenarios) {
  for (const char* file : {"case1_dp.toml", "case2_dp.toml"}) {
    const Scenario s = Load(file);
    const GroupModel gm(s);
    const FullModel fm(s);
    for (const char* rule : {"lcs_fence", "lcs_const_db", "lcs_sync_db"}) {
      auto policy = MakeRulePolicy(rule, s);
      TripOptions o;
      o.seed = s.trip.seed;
      o.keep_records = false;
      const TripSummary t = RunTripFull(fm, gm, *policy, o);
      EXPECT_TRUE(t.legal()) << file << " " << rule << ": "
                             << (t.violations.empty() ? "" : t.violations.front().detail);
      EXPECT_GT(t.dynamic_brake_energy_J, 0.0);
    }
  }
}

TEST(DynamicBrakeRules, TuningKeepsTheBestLegalValue) {
  const Scenario s = Load("case1_dp.toml");
  EvaluationOptions o;
  o.runs = 1;
  o.keep_first_trajectory = false;
  const TuningResult r = TuneRule(s, RuleKind::kLcsFence, {0.1, 0.35, 1.0}, o);
  ASSERT_EQ(r.points.size(), 3u);
  EXPECT_EQ(r.key, "baselines.fence_base_fraction");
  EXPECT_FALSE(r.points[0].legal);  // 10 % of F_max: the air rule alone arrives late
  ASSERT_GE(r.best, 0);
  for (const TuningPoint& p : r.points) {
    EXPECT_EQ(p.legal, p.stats.late_runs == 0 && p.stats.runs_with_speed_violation == 0 &&
                           p.stats.rule_violations == 0);
    if (p.legal) {
      EXPECT_LE(r.points[r.best].stats.mean_objective_N2, p.stats.mean_objective_N2);
    }
  }
  EXPECT_NE(FormatTuningMarkdown(s, r, o).find("fence_base_fraction = "), std::string::npos);
  EXPECT_THROW(TuneRule(s, RuleKind::kLcsFence, {1.5}, o), InputError);  // not a fraction
}

TEST(DynamicBrakeLearner, PairsEveryAirActionWithEachLevel) {
  const Scenario s = Load("case2_dp.toml");
  AggregationConfig agg;
  agg.tie_groups = true;
  agg.dynamic_brake_levels = {0.3, 0.6, 1.0};
  const LearningProblem p(s, agg);
  EXPECT_EQ(p.action_count(), 3 * 3);  // tied notches × levels
  EXPECT_EQ(p.aggregation().axes().back().feature, Feature::kRuleTimer);
  bool has_axis = false;
  for (const Axis& a : p.aggregation().axes())
    has_axis |= a.feature == Feature::kDynamicBrake && a.bins == 3;
  EXPECT_TRUE(has_axis);
  std::vector<NotchAction> allowed;
  std::vector<Candidate> cand;
  const GroupState x = p.model().InitialState();
  p.EvaluateCandidates(x, RuleState{}, 0, allowed, cand, /*with_lookahead=*/false);
  ASSERT_EQ(cand.size(), 3u * 3u);  // released at t = 0: every notch, every level
  std::set<int> codes;
  std::set<std::uint64_t> cells;
  for (const Candidate& c : cand) {
    codes.insert(p.ActionCode(c.action));
    cells.insert(c.cell);
    // The code's inverse gives back the notches and the choice (policy.csv reads it).
    const NotchAction back = p.ActionOfCode(p.ActionCode(c.action));
    EXPECT_TRUE(back.SameNotches(c.action, 4));
    EXPECT_EQ(back.dynamic_brake_option, c.action.dynamic_brake_option);
  }
  EXPECT_EQ(codes.size(), cand.size());
  EXPECT_EQ(cells.size(), cand.size());  // the choice in force is part of the cell
  // The paper's setting: no expansion, no axis.
  const LearningProblem paper(Load("case2.toml"), agg);
  EXPECT_EQ(paper.action_count(), 3);
  // Per-group notches: every one of the 81 codes decodes to itself.
  const LearningProblem free(Load("case2.toml"), AggregationConfig{});
  for (int code = 0; code < free.action_count(); ++code)
    EXPECT_EQ(free.ActionCode(free.ActionOfCode(code)), code);
}

}  // namespace
}  // namespace hhadp
