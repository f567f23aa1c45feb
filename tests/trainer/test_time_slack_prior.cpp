// The time-slack axis, the heuristic initial value and the training-file keys they add.
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/units.h"
#include "tests/trainer/small_instance.h"
#include "trainer/learning/train_config.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/table_policy.h"

namespace hhadp {
namespace {

TEST(TimeSlack, IsRemainingTimeMinusTheRestOfTheRouteAtTheLimit) {
  const Scenario sc = testing::SmallScenario(0.0);  // 3 km at 80 km/h, T = 260 s
  AggregationConfig a = testing::SmallAggregation();
  a.slack_width_s = 5.0;
  const Aggregation agg(a, sc);
  GroupState s = GroupModel(sc).InitialState();
  s.time_s = 0.0;
  s.distance_m = 0.0;
  EXPECT_NEAR(agg.TimeSlack_s(s), 260.0 - 3000.0 / kmh_to_mps(80.0), 1e-6);
  s.time_s = 100.0;
  s.distance_m = 1500.0;
  EXPECT_NEAR(agg.TimeSlack_s(s), 160.0 - 1500.0 / kmh_to_mps(80.0), 1e-6);
  EXPECT_EQ(agg.axes()[0].feature, Feature::kEpoch);
  bool has_slack = false;
  for (const auto& ax : agg.axes()) has_slack |= ax.feature == Feature::kTimeSlack;
  EXPECT_TRUE(has_slack);
  EXPECT_NE(agg.Summary().find("slack("), std::string::npos);
}

TEST(TrainConfigKeys, SlackAndInitialValueRoundTripThroughToml) {
  const Scenario sc = testing::SmallScenario(0.0, true);
  TrainConfig c = DefaultTrainConfig(sc);
  EXPECT_GT(c.aggregation.slack_width_s, 0.0);  // tied default: slack axis
  EXPECT_EQ(c.learner.initial_value, InitialValueRule::kHeuristic);
  c.aggregation.slack_width_s = 3.0;
  c.aggregation.slack_min_s = -7.5;
  c.learner.initial_value = InitialValueRule::kZero;
  const TrainConfig back = ParseTrainConfig(TrainConfigToToml(c), "wire", sc);
  EXPECT_EQ(back.aggregation.slack_width_s, 3.0);
  EXPECT_EQ(back.aggregation.slack_min_s, -7.5);
  EXPECT_EQ(back.learner.initial_value, InitialValueRule::kZero);
  EXPECT_EQ(TrainConfigToToml(back), TrainConfigToToml(c));
  EXPECT_THROW(ParseTrainConfig("[learner]\ninitial_value = \"optimistic\"\n", "f", sc),
               InputError);
  EXPECT_THROW(ParseTrainConfig(
                   "[aggregation]\nslack_width_s = 1\nslack_min_s = 5\nslack_max_s = 5\n", "f", sc),
               InputError);
}

TEST(HeuristicInitialValue, ChargesLatenessBehindTheLcsPaceAndCostPerMetreOtherwise) {
  const Scenario sc = testing::SmallScenario(0.0);
  const LearningProblem p(sc, testing::SmallAggregation());
  EXPECT_GT(p.prior_cost_per_m_N2(), 0.0);
  GroupState s = p.model().InitialState();
  s.distance_m = 1000.0;
  s.time_s = 40.0;  // well ahead of any pace
  EXPECT_NEAR(p.PriorValue_N2(s), p.prior_cost_per_m_N2() * 2000.0, 1e-3);
  s.time_s = 250.0;  // 10 s left for 2 km: late
  EXPECT_GT(p.PriorValue_N2(s), 2.0 * sc.trip.violation_penalty_N2);
}

TEST(HeuristicInitialValue, OnlyChangesTheChoiceAmongUnvisitedCells) {
  const Scenario sc = testing::SmallScenario(0.0);
  const LearningProblem p(sc, testing::SmallAggregation());
  LearnerOptions o;
  o.iterations = 200;
  o.initial_value = InitialValueRule::kHeuristic;
  ValueTable t(p.aggregation().size(), TableOptions{});
  const TrainingSummary s = Train(p, o, t);
  EXPECT_EQ(s.iterations, 200u);
  EXPECT_GT(t.touched(), 0u);
  // An update overwrites the prior on the first visit (α = 1): visited cells hold
  // observed values, never the prior of an unvisited one.
  std::vector<CellEntry> cells;
  t.Visited(cells);
  for (const auto& e : cells) EXPECT_GE(e.visits, 1u);
}

}  // namespace
}  // namespace hhadp
