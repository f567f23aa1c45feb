// Training products (report/training_products.h) and loading their directory as a policy.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/units.h"
#include "report/training_products.h"
#include "tests/trainer/small_instance.h"
#include "trainer/learning/train_config.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/registry.h"
#include "trainer/policies/table_policy.h"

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
  EXPECT_EQ(j["config"]["learner"]["initial_value"], "heuristic");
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
  const auto policy = StandardPolicies().Make("adp:" + dir.string(), sc);
  EXPECT_EQ(policy->name(), "adp");
  EXPECT_THROW(StandardPolicies().Make("adp:" + (dir / "nope").string(), sc), InputError);
  EXPECT_THROW(StandardPolicies().Make("q:", sc), InputError);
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
