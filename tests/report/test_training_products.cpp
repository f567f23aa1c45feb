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

// The small scenario's table after `iterations` training paths.
struct SmallRun {
  static TrainConfig Config(const Scenario& sc, std::uint64_t iterations, int window) {
    TrainConfig cfg = DefaultTrainConfig(sc);
    cfg.learner.iterations = iterations;
    cfg.learner.moving_average_window = window;
    return cfg;
  }
  SmallRun(std::uint64_t iterations, int window)
      : cfg(Config(sc, iterations, window)),
        problem(sc, cfg.aggregation),
        table(TableCells(problem, cfg.learner.algorithm), cfg.table),
        ts(Train(problem, cfg.learner, table)) {}
  const Scenario sc = testing::SmallScenario(0.0, true);
  const TrainConfig cfg;
  LearningProblem problem;
  ValueTable table;
  const TrainingSummary ts;
};

TEST(TrainingProducts, WritesEveryFileWithTheSummaryFields) {
  SmallRun run(50, 10);
  const Scenario& sc = run.sc;
  const TrainConfig& cfg = run.cfg;
  const LearningProblem& problem = run.problem;
  const ValueTable& table = run.table;
  const TrainingSummary& ts = run.ts;
  const fs::path dir = FreshDir("products");
  ProductOptions po;
  po.csv = true;
  po.plots = false;
  po.scenario_path = "small.toml";
  const GreedyRun greedy =
      RunGreedy(problem, table, cfg.learner.algorithm, GreedyTrips(sc, 0), true);
  EXPECT_EQ(greedy.check.trips, 1);
  WriteTrainingProducts(dir.string(), sc, cfg, problem, table, greedy, ts.objective_N2,
                        {{"workers", 3}}, po);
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

// The products state the greedy trips the caller ran; a run without trip 0's records
// (no greedy trajectory to write) is refused.
TEST(TrainingProducts, WriteTheGreedyRunTheyAreGiven) {
  SmallRun run(20, 10);
  const Algorithm alg = run.cfg.learner.algorithm;
  const fs::path dir = FreshDir("given_run");
  ProductOptions po;
  po.plots = false;
  const GreedyRun greedy = RunGreedy(run.problem, run.table, alg, 3, true);
  WriteTrainingProducts(dir.string(), run.sc, run.cfg, run.problem, run.table, greedy,
                        run.ts.objective_N2, {}, po);
  const auto j = nlohmann::json::parse(ReadAll(dir / "summary.json"));
  EXPECT_EQ(j["greedy"]["trips"], 3);
  EXPECT_DOUBLE_EQ(j["greedy"]["objective_mean_kN2"].get<double>(),
                   greedy.check.objective_mean_N2 * 1e-6);
  EXPECT_EQ(ReadAll(dir / "policy.csv")
                .rfind("# greedy policy over pre-decision cells met in 3 "
                       "greedy trips\n",
                       0),
            0u);
  const GreedyRun no_records = RunGreedy(run.problem, run.table, alg, 3, false);
  EXPECT_THROW(WriteTrainingProducts(dir.string(), run.sc, run.cfg, run.problem, run.table,
                                     no_records, run.ts.objective_N2, {}, po),
               std::logic_error);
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
