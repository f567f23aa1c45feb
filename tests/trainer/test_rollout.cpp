// Rollout over a base policy (trainer/policies/rollout_policy.h, docs/LEARNING.md "Rollout").
#include <gtest/gtest.h>

#include <string>

#include "common/error.h"
#include "common/full_model.h"
#include "common/rule_policies.h"
#include "common/simulator.h"
#include "common/units.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/train_config.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/registry.h"
#include "trainer/policies/rollout_policy.h"

namespace hhadp {
namespace {

// Case 1 DP cut to its first 3 km (85 epochs), calm, with the shipped training file's
// dynamic-brake choices: short enough for the sanitizer build.
struct ShortCase1Dp {
  Scenario scenario;
  TrainConfig config;
  ShortCase1Dp() {
    scenario = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1_dp.toml");
    scenario.trip.route_length_m = 3000.0;
    scenario.trip.trip_time_s = 170.0;
    config = LoadTrainConfig(std::string(HHADP_SOURCE_DIR) + "/scenarios/train/case1_dp.train.toml",
                             scenario);
  }
};

TripSummary CalmTrip(const GroupModel& model, Policy& policy) {
  TripOptions o;
  o.no_disturbance = true;
  o.keep_records = false;
  return RunTrip(model, policy, o);
}

// On a deterministic trip of the group model, where its base keeps the speed margin, the
// rollout costs no more than its base (the base's action is always scored, with the
// base's own cost-to-go), and here it costs less; the cost-to-go from the start is the base's trip
// as the simulator runs it.
TEST(Rollout, OnACalmGroupTripCostsNoMoreThanItsBaseAndHereLess) {
  const ShortCase1Dp c;
  const LearningProblem p(c.scenario, c.config);
  RulePolicy base(RuleKind::kLcsFenceDamped, RulePolicyOptions{});
  RolloutPolicy rollout(p, base, "rollout");
  const TripSummary b = CalmTrip(p.model(), base);
  ASSERT_TRUE(b.arrived);
  ASSERT_TRUE(b.violations.empty());
  EXPECT_NEAR(rollout.CostToGo_N2(p.model().InitialState(), RuleState{}, 0), b.objective_N2,
              1e-9 * b.objective_N2);
  const TripSummary r = CalmTrip(p.model(), rollout);
  EXPECT_TRUE(r.arrived);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front().detail;
  EXPECT_LE(r.objective_N2, b.objective_N2 * (1.0 + 1e-9));
  EXPECT_LT(r.objective_N2, 0.99 * b.objective_N2);
  // Epochs within the controller's speed margin of a limit rank before cost: where its base
  // keeps that margin, so does the rollout's trip.
  const double margin_mps = kmh_to_mps(c.config.controller.speed_margin_kmh);
  ASSERT_GT(margin_mps, 0.0);
  ASSERT_GE(b.min_speed_margin_mps, margin_mps);
  EXPECT_GE(r.min_speed_margin_mps, margin_mps);
}

// Rolling out on the full model from the full train's state: on a deterministic trip of
// the full model, where its base keeps the speed margin, the rollout costs no more than
// the base there, and here it costs less.
// A 1.5 km cut with three of the file's dynamic-brake choices, short for the sanitizer.
TEST(Rollout, OnTheFullModelCostsNoMoreThanItsBaseThereAndHereLess) {
  ShortCase1Dp c;
  c.scenario.trip.route_length_m = 1500.0;
  c.scenario.trip.trip_time_s = 90.0;
  c.config.aggregation.dynamic_brake_levels = {0.3, 0.35, 0.4};
  const LearningProblem p(c.scenario, c.config);
  const FullModel full(c.scenario);
  TripOptions o;
  o.no_disturbance = true;
  o.keep_records = false;
  RulePolicy base(RuleKind::kLcsFenceDamped, RulePolicyOptions{});
  RolloutPolicy rollout(p, base, "rollout_full", RolloutModel::kFull);
  const TripSummary b = RunTripFull(full, p.model(), base, o);
  ASSERT_TRUE(b.arrived);
  ASSERT_TRUE(b.violations.empty()) << b.violations.front().detail;
  // The base keeps the rollout's speed margin, so the rollout need not spend force on it.
  ASSERT_GE(b.min_speed_margin_mps, kmh_to_mps(c.config.controller.speed_margin_kmh));
  const TripSummary r = RunTripFull(full, p.model(), rollout, o);
  EXPECT_TRUE(r.arrived);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front().detail;
  EXPECT_LE(r.objective_N2, b.objective_N2 * (1.0 + 1e-9));
  EXPECT_LT(r.objective_N2, 0.99 * b.objective_N2);
  // It needs the full train's state: a trip of the group model is refused.
  EXPECT_THROW(CalmTrip(p.model(), rollout), InputError);
}

// A rollout never buys force with a violation, lateness or its speed margin, whatever
// the scenario's penalty: violations first, then lateness, then the margin, then cost.
TEST(Rollout, ScoresPutViolationsThenLatenessBeforeCost) {
  RolloutScore legal, late, later, missed;
  legal.cost_N2 = 1e20;
  late.violations = 1;
  late.late_s = 0.3;
  later = late;
  later.late_s = 26.0;
  later.cost_N2 = -1e20;
  missed.NotArrived(10.0);
  EXPECT_LT(legal, late);
  EXPECT_LT(late, later);
  EXPECT_LT(later, missed);
  EXPECT_FALSE(legal < legal);
  RolloutScore cheaper = legal;
  cheaper.cost_N2 = 1.0;
  EXPECT_LT(cheaper, legal);
  // The margin ranks below lateness: never late for a few epochs clear of a limit.
  RolloutScore close_but_on_time = legal;
  close_but_on_time.near_limit = 50;
  EXPECT_LT(close_but_on_time, late);
  EXPECT_LT(legal, close_but_on_time);
}

// With a penalty far below the trip's cost a summed score would buy force with
// lateness. Here T is 30 s before the base arrives, so every rollout is late: the
// rollout must arrive no later than its base, and not over a limit.
TEST(Rollout, NeverTradesLatenessForForce) {
  ShortCase1Dp c;
  RulePolicy base(RuleKind::kLcsFenceDamped, RulePolicyOptions{});
  {
    const LearningProblem p(c.scenario, c.config);
    const TripSummary b = CalmTrip(p.model(), base);
    ASSERT_TRUE(b.violations.empty());
    c.scenario.trip.trip_time_s = b.arrival_time_s - 30.0;
  }
  c.scenario.trip.violation_penalty_N2 = 1.0;
  const LearningProblem p(c.scenario, c.config);
  RolloutPolicy rollout(p, base, "rollout");
  const TripSummary b = CalmTrip(p.model(), base);
  const TripSummary r = CalmTrip(p.model(), rollout);
  ASSERT_TRUE(r.arrived);
  EXPECT_LE(r.arrival_time_s, b.arrival_time_s + 1e-9);
  EXPECT_EQ(r.speed_violation_epochs, 0);
}

// A rollout needs a training directory, and a scenario without disturbance.
TEST(Rollout, PoliciesNeedATrainingDirectoryAndACalmScenario) {
  const Scenario s = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1_dp.toml");
  for (const char* spec : {"rollout", "rollout_rule", "rollout:/nonexistent/dir", "rollout_full",
                           "rollout_rule_full:/nonexistent/dir"})
    EXPECT_THROW(StandardPolicies().Make(spec, s), InputError) << spec;
  const Scenario windy = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case2_dp.toml");
  ASSERT_GT(windy.trip.disturbance_max_mps2, 0.0);
  try {
    StandardPolicies().Make("rollout_rule_full:/any/dir", windy);
    ADD_FAILURE() << "a disturbed scenario was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("without disturbance"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hhadp
