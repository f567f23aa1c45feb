// The dynamic-brake rules and the learner's dynamic-brake choices (MODEL.md §9,
// docs/LEARNING.md "Distributed power").
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "common/error.h"
#include "common/full_model.h"
#include "common/rule_policies.h"
#include "common/simulator.h"
#include "trainer/learning/aggregation.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/train_config.h"
#include "trainer/learning/value_table.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/greedy_check.h"
#include "trainer/policies/registry.h"
#include "trainer/policies/rule_tuning.h"

namespace hhadp {
namespace {

Scenario Load(const std::string& name) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name);
}

// The damped fence's trip on `model` with the scenario's own disturbance seed.
TripSummary DampedFenceTrip(const GroupModel& model) {
  RulePolicy damped(RuleKind::kLcsFenceDamped, RulePolicyOptions{});
  TripOptions o;
  o.seed = model.scenario().trip.seed;
  o.keep_records = false;
  return RunTrip(model, damped, o);
}

TEST(DynamicBrakeRules, AreRefusedWhenTheScenarioHoldsTheBrakeAtMax) {
  const Scenario c2 = Load("case2.toml");
  for (const char* rule : {"lcs_fence", "lcs_const_db", "lcs_sync_db", "lcs_fence_damped"})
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
  FenceCommands(m, x, 0.5 * f_max, {}, false, clipped);
  FenceCommands(m, x, 0.5 * f_max, {}, true, kept);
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
  FenceCommands(m, x, f_max, {}, true, full);
  for (int g = 0; g < 4; ++g) EXPECT_NEAR(full.dynamic_brake_N[g], f_max, 1.0);
}

// With keep_total the commands are clip(t_i + λ, 0, top_i) with one shift λ and their
// sum the wanted total, also where some clip at 0 or at their envelope.
TEST(DynamicBrakeRules, KeptTotalsAreExactWhereTheEnvelopesClip) {
  FenceFrame f;
  f.groups = 4;
  f.f_max_N = 323e3;
  f.line_N = {-90e3, 40e3, 10e3, 120e3};
  f.damper_N = {5e3, -20e3, 10e3, 5e3};
  for (int g = 0; g < 4; ++g) f.mean_line_N += f.line_N[g] / 4;
  f.top_N = {323e3, 200e3, 323e3, 150e3};
  for (int g = 0; g < 4; ++g) f.top_sum_N += f.top_N[g];
  for (const double base : {0.0, 20e3, 60e3, 120e3, 200e3, 240e3, 249e3, 323e3}) {
    NotchAction a;
    FenceCommands(f, base, /*keep_total=*/true, a);
    double sum = 0.0, shift = NAN;
    for (int g = 0; g < 4; ++g) {
      const double d = a.dynamic_brake_N[g];
      EXPECT_GE(d, 0.0);
      EXPECT_LE(d, f.top_N[g]);
      sum += d;
      const double target = base + f.line_N[g] - f.mean_line_N + f.damper_N[g];
      if (d > 0.0 && d < f.top_N[g]) {  // unclipped: all share one shift
        if (std::isnan(shift)) shift = d - target;
        EXPECT_NEAR(d - target, shift, 1e-6) << base;
      }
    }
    EXPECT_NEAR(sum, std::min(4 * base, f.top_sum_N), 1e-6) << base;
  }
}

// The modal damper pushes on its own mode only: no net force, none on the other modes,
// and more brake where the mode moves the groups forward.
TEST(DynamicBrakeRules, ModalDamperDrivesOnlyItsMode) {
  const Scenario s = Load("case2_dp.toml");
  const GroupModel m(s);
  ASSERT_EQ(m.modes().size(), 3u);
  GroupState x = m.InitialState();
  const auto& slow = m.modes()[0].shape;
  for (int g = 0; g < 4; ++g) x.speed_mps[g] += 0.3 * slow[g] + 0.2 * m.modes()[1].shape[g];
  const std::vector<double> gains = {7e5};
  const FenceFrame plain = MakeFenceFrame(m, x, {});
  const FenceFrame damped = MakeFenceFrame(m, x, gains);
  double net = 0.0, on_second = 0.0, on_first = 0.0;
  for (int g = 0; g < 4; ++g) {
    EXPECT_EQ(plain.damper_N[g], 0.0);
    EXPECT_EQ(damped.line_N[g], plain.line_N[g]);
    net += damped.damper_N[g];
    on_first += damped.damper_N[g] * slow[g];
    on_second += damped.damper_N[g] * m.modes()[1].shape[g];
  }
  EXPECT_NEAR(net, 0.0, 1e-6);
  EXPECT_NEAR(on_second, 0.0, 1e-6);
  // Equal groups: q̇ = 0.3 m/s on the slow mode, so the lead's extra brake is c · 0.3.
  EXPECT_NEAR(damped.damper_N[0], 7e5 * 0.3, 1.0);
  EXPECT_GT(on_first, 0.0);
  // A damper that reaches the commands: the lead brakes more than without it.
  NotchAction a_plain, a_damped;
  FenceCommands(plain, 0.5 * s.train.rheostatic_brake_max_N, true, a_plain);
  FenceCommands(damped, 0.5 * s.train.rheostatic_brake_max_N, true, a_damped);
  EXPECT_GT(a_damped.dynamic_brake_N[0], a_plain.dynamic_brake_N[0] + 1e5);
}

// Damping the slow modes is the lever the disturbance leaves (docs/RESULTS.md): on Case 2
// DP the damped fence is far below the fence over the same disturbance paths (2 here;
// 100 in docs/RESULTS.md).
TEST(DynamicBrakeRules, DampedFenceCutsTheDisturbancesPart) {
  Scenario s = Load("case2_dp.toml");
  ASSERT_FALSE(s.baselines.fence_mode_damping_Ns_per_m.empty());
  EvaluationOptions o;
  o.runs = 2;
  o.keep_first_trajectory = false;
  const auto stats = [&](const char* rule) {
    return Evaluate(s, {rule}, StandardPolicies(), o).methods.front();
  };
  const auto fence = stats("lcs_fence");
  const auto damped = stats("lcs_fence_damped");
  EXPECT_EQ(damped.runs_with_speed_violation, 0);
  EXPECT_EQ(damped.late_runs, 0);
  EXPECT_LT(damped.mean_objective_N2, 0.6 * fence.mean_objective_N2)
      << damped.mean_objective_N2 << " vs " << fence.mean_objective_N2;
  // Without gains the damped fence is the fence.
  s.baselines.fence_mode_damping_Ns_per_m.clear();
  o.runs = 1;
  EXPECT_EQ(stats("lcs_fence_damped").mean_objective_N2, stats("lcs_fence").mean_objective_N2);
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
    for (const char* rule : {"lcs_fence", "lcs_const_db", "lcs_sync_db", "lcs_fence_damped"}) {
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

// Where the table knows nothing, a learned policy runs the damped fence, the rule its
// choices split along, and not the paper's LCS at F_max (which would also leave the
// states the table was trained on).
TEST(DynamicBrakeLearner, AnEmptyTableFallsBackToTheDampedFence) {
  const Scenario s = Load("case2_dp.toml");
  EXPECT_EQ(LearnerBaseRule(GroupModel(s)), RuleKind::kLcsFenceDamped);
  EXPECT_EQ(LearnerBaseRule(GroupModel(Load("case2.toml"))), RuleKind::kLcs);
  AggregationConfig agg;
  agg.tie_groups = true;
  agg.dynamic_brake_levels = {0.3, 0.45, 1.0};
  const LearningProblem p(s, agg);
  ValueTable empty(p.aggregation().size(), TableOptions{});
  const GreedyRun run = RunGreedy(p, empty, Algorithm::kAdp, 1, false);
  const TripSummary rule = DampedFenceTrip(p.model());
  EXPECT_GT(run.check.fallbacks, 100);
  EXPECT_NEAR(run.check.objective_mean_N2, rule.objective_N2, 1e-6 * rule.objective_N2);
}

// A guided path of the shipped Case 1 DP training is the damped fence's trip: the
// arrival check's fastest running holds the least dynamic brake the choices command,
// not F_max, so it does not call the rule's own on-time actions late.
TEST(DynamicBrakeLearner, AGuidedPathIsTheDampedFencesTrip) {
  const Scenario s = Load("case1_dp.toml");
  const TrainConfig c =
      LoadTrainConfig(std::string(HHADP_SOURCE_DIR) + "/scenarios/train/case1_dp.train.toml", s);
  ASSERT_GT(c.learner.guided_paths, 0u);
  const LearningProblem p(s, c);
  ValueTable table(p.aggregation().size(), TableOptions{});
  const PathResult guided = SimulatePath(p, table, 0, c.learner);
  const TripSummary rule = DampedFenceTrip(p.model());
  EXPECT_EQ(guided.penalty_N2, 0.0);
  EXPECT_NEAR(guided.objective_N2, rule.objective_N2, 1e-6 * rule.objective_N2);
  // With F_max in the fastest running (the default) the check calls the rule late.
  TrainConfig max_db = c;
  max_db.lookahead.arrival_least_dynamic_brake = false;
  const LearningProblem q(s, max_db);
  EXPECT_GT(SimulatePath(q, table, 0, c.learner).objective_N2, 1.1 * rule.objective_N2);
}

// dynamic_brake_prediction = "shared" (the shipped Case 2 DP file): the same candidates
// in the same order as "exact", the choice in force predicted exactly, the others
// within a small fraction of what the choices change, along a path.
TEST(DynamicBrakeLearner, SharedPredictionsGiveTheExactCandidatesClosely) {
  const Scenario s = Load("case2_dp.toml");
  const TrainConfig shipped =
      LoadTrainConfig(std::string(HHADP_SOURCE_DIR) + "/scenarios/train/case2_dp.train.toml", s);
  ASSERT_EQ(shipped.aggregation.dynamic_brake_prediction, DynamicBrakePrediction::kShared);
  TrainConfig exact_config = shipped;
  exact_config.aggregation.dynamic_brake_prediction = DynamicBrakePrediction::kExact;
  const LearningProblem shared(s, shipped), exact(s, exact_config);
  std::vector<NotchAction> allowed;
  std::vector<Candidate> a, b;
  GroupState x = exact.model().InitialState();
  RuleState rs;
  int epochs = 0, same_cells = 0, cells = 0;
  double cost_err = 0.0, speed_err = 0.0;
  for (int t = 0; t < exact.horizon_epochs() && x.distance_m < exact.route_m(); ++t) {
    shared.EvaluateCandidates(x, rs, t, allowed, a, /*with_lookahead=*/false);
    exact.EvaluateCandidates(x, rs, t, allowed, b, /*with_lookahead=*/false);
    ASSERT_EQ(a.size(), b.size()) << "epoch " << t;
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].action, b[i].action);
      if (a[i].action.dynamic_brake_option == x.dynamic_brake_option) {
        EXPECT_EQ(a[i].step_cost_N2, b[i].step_cost_N2);
        EXPECT_EQ(a[i].post.speed_mps, b[i].post.speed_mps);
      }
      cost_err = std::max(cost_err, std::abs(a[i].step_cost_N2 / b[i].step_cost_N2 - 1.0));
      for (int g = 0; g < 4; ++g)
        speed_err = std::max(speed_err, std::abs(a[i].post.speed_mps[g] - b[i].post.speed_mps[g]));
      same_cells += a[i].cell == b[i].cell ? 1 : 0;
      ++cells;
    }
    ++epochs;
    // On along the choices in turn, with the air notch of the first candidate.
    const Candidate& next = b[static_cast<size_t>(t) % b.size()];
    if (next.terminal) break;
    x = next.post;
    rs = next.rules;
    exact.model().ApplyDisturbance(exact.Disturbance(1, 0, t), x);
  }
  EXPECT_GT(epochs, 100);
  EXPECT_LT(cost_err, 1e-3);
  EXPECT_LT(speed_err, 1e-4);
  EXPECT_GT(same_cells, 0.99 * cells);
}

}  // namespace
}  // namespace hhadp
