// Rollout over a base policy (trainer/rollout_policy.h, docs/LEARNING.md "Rollout").
#include <gtest/gtest.h>

#include <string>

#include "common/error.h"
#include "common/simulator.h"
#include "trainer/evaluation.h"
#include "trainer/learning_problem.h"
#include "trainer/rollout_policy.h"
#include "trainer/rule_policies.h"
#include "trainer/train_config.h"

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

// On a deterministic trip of the group model the rollout is never worse than its base
// (the base's action is always scored, with the base's own cost-to-go), and here it is
// better; the cost-to-go from the start is the base's trip as the simulator runs it.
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
}

// A rollout needs a training directory, and a scenario without disturbance.
TEST(Rollout, PoliciesNeedATrainingDirectoryAndACalmScenario) {
  const Scenario s = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1_dp.toml");
  for (const char* spec : {"rollout", "rollout_rule", "rollout:/nonexistent/dir"})
    EXPECT_THROW(PolicyFactory::Global().Make(spec, s), InputError) << spec;
  const Scenario windy = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case2_dp.toml");
  ASSERT_GT(windy.trip.disturbance_max_mps2, 0.0);
  try {
    PolicyFactory::Global().Make("rollout_rule:/any/dir", windy);
    ADD_FAILURE() << "a disturbed scenario was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("without disturbance"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hhadp
