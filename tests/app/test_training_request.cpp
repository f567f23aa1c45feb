// ResolveTrainingRequest: defaults < training file < presets < flags, the same for
// `train` (serial or local workers) and `coordinator`.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "app/training.h"
#include "common/error.h"

namespace hhadp::cli {
namespace {

const std::string kCase1 = std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml";
const std::string kCase2Train = std::string(HHADP_SOURCE_DIR) + "/scenarios/train/case2.train.toml";

// Parses `args` as the flags of a training command and resolves them.
TrainingRequest Resolve(Execution execution, std::vector<std::string> args) {
  CLI::App app;
  TrainingFlags flags;
  AddTrainingFlags(&app, flags, execution);
  std::reverse(args.begin(), args.end());  // CLI11 parses a vector back to front
  app.parse(args);
  return ResolveTrainingRequest(flags, execution);
}

TEST(TrainingRequest, FlagsOverrideTheTrainingFileForEveryExecution) {
  const std::string case2 = std::string(HHADP_SOURCE_DIR) + "/scenarios/case2.toml";
  for (const Execution e : {Execution::kLocalWorkers, Execution::kCoordinator}) {
    const TrainingRequest r =
        Resolve(e, {"--scenario", case2, "--config", kCase2Train, "--iterations", "64", "--seed",
                    "9", "--algorithm", "qlearning", "--out", "/tmp/hhadp-unused"});
    EXPECT_EQ(r.config.learner.iterations, 64u) << ToString(e);
    EXPECT_EQ(r.config.learner.seed, 9u);
    EXPECT_EQ(r.config.learner.algorithm, Algorithm::kQLearning);
    // The rest comes from the file: its stepsize, not the default.
    EXPECT_EQ(r.config.learner.stepsize, StepsizeRule::kBakf);
    // What train.toml and the workers' announcement will carry.
    EXPECT_NE(TrainConfigToToml(r.config).find("iterations = 64"), std::string::npos);
  }
}

TEST(TrainingRequest, OneConvergenceTestForEveryExecution) {
  const std::vector<std::string> flags = {"--until-converged", "--cost-tolerance", "0.02",
                                          "--convergence-every-paths", "500"};
  for (const Execution e : {Execution::kLocalWorkers, Execution::kCoordinator}) {
    std::vector<std::string> args = {"--scenario", kCase1, "--out", "/tmp/hhadp-unused"};
    const TrainingRequest plain = Resolve(e, args);
    EXPECT_FALSE(plain.config.convergence.until_converged) << ToString(e);
    EXPECT_EQ(plain.config.convergence.cost_tolerance, ConvergenceOptions{}.cost_tolerance);
    args.insert(args.end(), flags.begin(), flags.end());
    const TrainingRequest r = Resolve(e, args);
    EXPECT_TRUE(r.config.convergence.until_converged) << ToString(e);
    EXPECT_EQ(r.config.convergence.cost_tolerance, 0.02);
    EXPECT_EQ(r.config.convergence.convergence_every_paths, 500u);
    EXPECT_NE(TrainConfigToToml(r.config).find("until_converged = true"), std::string::npos);
  }
  // A tolerance outside [0, 1] is refused, naming the key.
  try {
    Resolve(Execution::kLocalWorkers,
            {"--scenario", kCase1, "--out", "d", "--policy-tolerance", "1.5"});
    FAIL() << "accepted policy_tolerance = 1.5";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("convergence.policy_tolerance"), std::string::npos)
        << e.what();
  }
}

TEST(TrainingRequest, LocalWorkersGetTheLoopbackPresetBelowTheFlags) {
  const TrainingRequest preset =
      Resolve(Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d", "--workers", "2"});
  ASSERT_EQ(preset.execution, Execution::kLocalWorkers);
  EXPECT_EQ(preset.coordinator.mode, CoordinatorMode::kAsync);
  EXPECT_DOUBLE_EQ(preset.coordinator.delta_interval_s, 0.002);
  EXPECT_EQ(preset.coordinator.max_lease_paths, 16u);
  EXPECT_EQ(preset.coordinator.max_staleness, 256u);
  EXPECT_DOUBLE_EQ(preset.coordinator.loop_period_s, 0.0005);
  EXPECT_EQ(preset.worker.credit, 8u);
  EXPECT_DOUBLE_EQ(preset.worker.credit_s, 0.002);
  EXPECT_NE(preset.dds.cyclone_config_uri.find("<CycloneDDS"), std::string::npos);
  EXPECT_NE(preset.dds.cyclone_config_uri.find("<MaxAutoParticipantIndex>99<"), std::string::npos);
  // --dry-run prints the same request: the preset is in it.
  const auto j = preset.ToJson();
  EXPECT_EQ(j["coordinator"]["delta_interval_s"], 0.002);
  EXPECT_EQ(j["worker"]["credit"], 8);
  // Flags win over the preset.
  const TrainingRequest flags = Resolve(
      Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d", "--mode", "sync",
                                 "--max-lease-paths", "8", "--credit", "3", "--no-local-apply"});
  EXPECT_EQ(flags.coordinator.mode, CoordinatorMode::kSync);
  EXPECT_EQ(flags.coordinator.max_lease_paths, 8u);
  EXPECT_EQ(flags.worker.credit, 3u);
  EXPECT_FALSE(flags.worker.local_apply);
  EXPECT_DOUBLE_EQ(flags.coordinator.delta_interval_s, 0.002);  // still the preset's
}

// --threads: local workers as threads; meaningless without workers or with DDS-Security.
TEST(TrainingRequest, WorkerThreadsNeedWorkersAndNoSecurity) {
  const TrainingRequest r =
      Resolve(Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d", "--threads"});
  EXPECT_TRUE(r.worker_threads);
  EXPECT_EQ(r.ToJson()["worker_threads"], true);
  EXPECT_FALSE(
      Resolve(Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d"}).worker_threads);
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"--threads", "--workers", "0"},
        std::vector<std::string>{"--threads", "--security-dir", "/nonexistent"}}) {
    std::vector<std::string> args = {"--scenario", kCase1, "--out", "d"};
    args.insert(args.end(), bad.begin(), bad.end());
    try {
      Resolve(Execution::kLocalWorkers, args);
      FAIL() << "accepted " << bad[1];
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--threads"), std::string::npos) << e.what();
    }
  }
}

TEST(TrainingRequest, ACoordinatorHasNoLoopbackPresetAndAUniqueRunId) {
  const TrainingRequest a = Resolve(Execution::kCoordinator, {"--scenario", kCase1});
  const TrainingRequest b = Resolve(Execution::kCoordinator, {"--scenario", kCase1});
  EXPECT_EQ(a.coordinator.mode, CoordinatorOptions{}.mode);
  EXPECT_DOUBLE_EQ(a.coordinator.delta_interval_s, CoordinatorOptions{}.delta_interval_s);
  EXPECT_TRUE(a.dds.cyclone_config_uri.empty());
  EXPECT_FALSE(a.dds.run_id.empty());
  EXPECT_EQ(a.coordinator.run_id, a.dds.run_id);
  const TrainingRequest named =
      Resolve(Execution::kCoordinator, {"--scenario", kCase1, "--run-id", "r7"});
  EXPECT_EQ(named.coordinator.run_id, "r7");
  EXPECT_NE(a.dds.run_id, b.dds.run_id);
}

TEST(TrainingRequest, WorkersZeroIsSerial) {
  const TrainingRequest r =
      Resolve(Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d", "--workers", "0"});
  EXPECT_EQ(r.execution, Execution::kSerial);
  EXPECT_FALSE(r.ToJson().contains("coordinator"));
}

TEST(TrainingRequest, BadValuesAreInputErrors) {
  EXPECT_THROW(Resolve(Execution::kCoordinator, {"--scenario", kCase1, "--round-paths", "0"}),
               InputError);
  EXPECT_THROW(Resolve(Execution::kCoordinator, {"--scenario", kCase1, "--domain", "400"}),
               InputError);
  EXPECT_THROW(Resolve(Execution::kCoordinator, {"--scenario", kCase1, "--resume"}), InputError);
  EXPECT_THROW(
      Resolve(Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d", "--batch-paths", "0"}),
      InputError);
}

}  // namespace
}  // namespace hhadp::cli
