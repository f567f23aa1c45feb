// Training products (trainer/products.h), the time-slack axis, the heuristic initial
// value, the training-file keys they add, and loading a policy directory.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/units.h"
#include "tests/trainer/small_instance.h"
#include "trainer/evaluation.h"
#include "trainer/products.h"
#include "trainer/table_policy.h"
#include "trainer/train_config.h"

namespace hhadp {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "hhadp_products_tests" / name;
  fs::remove_all(dir);
  return dir;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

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

TEST(TrainingProducts, WritesEveryFileWithTheSummaryFields) {
  const Scenario sc = testing::SmallScenario(0.0, true);
  TrainConfig cfg = DefaultTrainConfig(sc);
  cfg.learner.iterations = 50;
  cfg.learner.moving_average_window = 10;
  LearningProblem problem(sc, cfg.aggregation);
  ValueTable table(TableCells(problem, cfg.learner.algorithm), cfg.table);
  const TrainingSummary ts = Train(problem, cfg.learner, table);
  const fs::path dir = FreshDir("products");
  ProductOptions po;
  po.csv = true;
  po.plots = false;
  po.scenario_path = "small.toml";
  const GreedyCheck g = WriteTrainingProducts(dir.string(), sc, cfg, problem, table,
                                              ts.objective_N2, {{"workers", 3}}, po);
  EXPECT_EQ(g.trips, 1);
  for (const char* f : {"value_table.h5", "value_table.csv", "policy.csv", "convergence.csv",
                        "summary.json", "train.toml", "greedy_trajectory.csv"})
    EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;
  const std::string conv = ReadAll(dir / "convergence.csv");
  EXPECT_EQ(conv.rfind("iteration,objective_kN2,moving_average_kN2\n", 0), 0u);
  EXPECT_EQ(std::count(conv.begin(), conv.end(), '\n'), 51);
  const auto j = nlohmann::json::parse(ReadAll(dir / "summary.json"));
  EXPECT_EQ(j["scenario"]["hash"], sc.hash);
  EXPECT_EQ(j["iterations"], 50);
  EXPECT_EQ(j["training"]["workers"], 3);
  EXPECT_TRUE(j.contains("hhadp_version"));
  EXPECT_EQ(j["aggregation"], problem.aggregation().Describe(sc));
  EXPECT_EQ(j["options"]["initial_value"], "heuristic");
  EXPECT_EQ(j["greedy"]["trips"], 1);
  // train.toml reads back to the same configuration.
  EXPECT_EQ(TrainConfigToToml(LoadTrainConfig((dir / "train.toml").string(), sc)),
            TrainConfigToToml(cfg));

  // The directory is a policy: adp:DIR loads, q:DIR and another scenario are refused.
  LoadedTablePolicy loaded(dir.string(), sc, Algorithm::kAdp);
  EXPECT_EQ(loaded.table().touched(), table.touched());
  EXPECT_THROW(LoadedTablePolicy(dir.string(), sc, Algorithm::kQLearning), InputError);
  const Scenario other = testing::SmallScenario(0.01, true);
  try {
    LoadedTablePolicy(dir.string(), other, std::nullopt);
    ADD_FAILURE() << "a table of another scenario loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("learned for scenario"), std::string::npos) << e.what();
  }
  const auto policy = PolicyFactory::Global().Make("adp:" + dir.string(), sc);
  EXPECT_EQ(policy->name(), "adp");
  EXPECT_THROW(PolicyFactory::Global().Make("adp:" + (dir / "nope").string(), sc), InputError);
  EXPECT_THROW(PolicyFactory::Global().Make("q:", sc), InputError);
}

TEST(TrainingProducts, ConvergenceCsvMovingAverageIsTrailing) {
  const fs::path dir = FreshDir("conv");
  fs::create_directories(dir);
  WriteConvergenceCsv((dir / "c.csv").string(), {1e6, 3e6, 5e6}, 2);
  EXPECT_EQ(ReadAll(dir / "c.csv"),
            "iteration,objective_kN2,moving_average_kN2\n1,1,1\n2,3,2\n3,5,4\n");
}

}  // namespace
}  // namespace hhadp
