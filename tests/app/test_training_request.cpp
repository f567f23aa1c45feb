// ResolveTrainingRequest: defaults < training file < presets < flags, the same for
// `train` (serial or local workers) and `coordinator`.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <utility>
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
  // --dry-run prints the same request: the preset's user options are in it (its tuning,
  // delta_interval_s and loop_period_s, is no user option).
  const auto j = preset.ToJson();
  EXPECT_EQ(j["coordinator"]["max_staleness"], 256);
  EXPECT_EQ(j["worker"]["credit"], 8);
  // Flags win over the preset.
  const TrainingRequest flags = Resolve(
      Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d", "--mode", "sync",
                                 "--max-lease-paths", "8", "--credit", "3", "--credit-s", "0.01"});
  EXPECT_EQ(flags.coordinator.mode, CoordinatorMode::kSync);
  EXPECT_EQ(flags.coordinator.max_lease_paths, 8u);
  EXPECT_EQ(flags.worker.credit, 3u);
  EXPECT_DOUBLE_EQ(flags.worker.credit_s, 0.01);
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
      Resolve(Execution::kLocalWorkers, {"--scenario", kCase1, "--out", "d", "--credit", "0"}),
      InputError);
}

// The help text of a training command.
std::string Help(Execution execution) {
  CLI::App app;
  TrainingFlags flags;
  AddTrainingFlags(&app, flags, execution);
  return app.help();
}

// Test hooks (common/fault_injection.h) and the tuning of the benchmarks are no flags:
// not in --help, not accepted, not in --dry-run.
TEST(TrainingRequest, TestHooksAndTuningAreNoFlags) {
  const std::vector<std::string> gone = {
      "--crash-after-paths", "--hang-after-leases", "--local-apply",      "--merge-observations",
      "--batch-paths",       "--loop-period-s",     "--delta-interval-s", "--stop-linger-s"};
  for (const Execution e : {Execution::kLocalWorkers, Execution::kCoordinator}) {
    const std::string help = Help(e);
    EXPECT_NE(help.find("--max-lease-paths"), std::string::npos) << help;
    for (const std::string& flag : gone) {
      EXPECT_EQ(help.find(flag.substr(2)), std::string::npos) << flag << "\n" << help;
      EXPECT_THROW(Resolve(e, {"--scenario", kCase1, "--out", "d", flag, "1"}), CLI::ParseError)
          << flag;
    }
    const std::string dry = Resolve(e, {"--scenario", kCase1, "--out", "d"}).ToJson().dump();
    for (const char* key :
         {"crash_after_paths", "hang_after_leases", "local_apply", "merge_observations",
          "batch_paths", "loop_period_s", "delta_interval_s", "stop_linger_s"})
      EXPECT_EQ(dry.find(key), std::string::npos) << key << "\n" << dry;
  }
}

// Process tests set the hooks through HHADP_FAULT_INJECTION; a malformed value is refused.
TEST(TrainingRequest, FaultsComeFromTheEnvironmentOnly) {
  ASSERT_EQ(setenv("HHADP_FAULT_INJECTION", "coordinator.crash_after_paths=7", 1), 0);
  const TrainingRequest r = Resolve(Execution::kCoordinator, {"--scenario", kCase1});
  EXPECT_EQ(r.coordinator.faults.crash_after_paths, 7u);
  ASSERT_EQ(setenv("HHADP_FAULT_INJECTION", "coordinator.crash_after=7", 1), 0);
  EXPECT_THROW(Resolve(Execution::kCoordinator, {"--scenario", kCase1}), InputError);
  unsetenv("HHADP_FAULT_INJECTION");
  EXPECT_EQ(Resolve(Execution::kCoordinator, {"--scenario", kCase1}).coordinator.faults.any(),
            false);
}

// The one line a refused request gives ("" when it is accepted).
std::string RefusalOf(Execution e, std::vector<std::string> extra) {
  std::vector<std::string> args = {"--scenario", kCase1};
  args.insert(args.end(), extra.begin(), extra.end());
  try {
    Resolve(e, args);
  } catch (const InputError& err) {
    return err.what();
  }
  return "";
}

// A flag that does not apply to the execution or mode asked for would change nothing the
// user believes it changes: it is refused in one line naming it.
TEST(TrainingRequest, FlagsThatDoNotApplyAreRefused) {
  const Execution kTrain = Execution::kLocalWorkers, kCoord = Execution::kCoordinator;
  struct Case {
    Execution execution;
    std::vector<std::string> args;
    std::string flag;  // the one the line names first
  };
  const std::vector<Case> refused = {
      {kTrain, {"--out", "d", "--threads", "--dds", "fastdds"}, "--dds"},
      {kTrain, {"--out", "d", "--threads", "--domain", "3"}, "--domain"},
      {kTrain, {"--out", "d", "--threads", "--worker-restarts", "5"}, "--worker-restarts"},
      {kTrain, {"--out", "d", "--workers", "0", "--mode", "async"}, "--mode"},
      {kTrain, {"--out", "d", "--workers", "0", "--credit", "4"}, "--credit"},
      {kTrain, {"--out", "d", "--workers", "0", "--domain", "3"}, "--domain"},
      {kTrain, {"--out", "d", "--workers", "0", "--worker-restarts", "1"}, "--worker-restarts"},
      {kTrain, {"--out", "d", "--worker-id", "w7"}, "--worker-id"},
      {kTrain, {"--out", "d", "--round-paths", "8"}, "--round-paths"},  // the preset is async
      {kCoord, {"--mode", "sync", "--max-staleness", "128"}, "--max-staleness"},
      {kCoord, {"--mode", "async", "--round-paths", "8"}, "--round-paths"},
      {kCoord, {"--csv"}, "--csv"},
      {kCoord, {"--eval-trips", "3"}, "--eval-trips"},
      {kCoord, {"--dds", "cyclone", "--participant-profile", "p"}, "--participant-profile"},
      {kCoord, {"--dds", "fastdds", "--cyclone-config", "file:///x.xml"}, "--cyclone-config"},
      {kCoord, {"--security-identity", "worker"}, "--security-identity"},
  };
  for (const Case& c : refused) {
    const std::string why = RefusalOf(c.execution, c.args);
    EXPECT_EQ(why.rfind(c.flag + ": ", 0), 0u) << ::testing::PrintToString(c.args) << ": " << why;
    EXPECT_EQ(why.find('\n'), std::string::npos) << why;
  }
  EXPECT_NE(RefusalOf(kTrain, {"--out", "d", "--workers", "0", "--mode", "async"})
                .find("does not apply to serial training"),
            std::string::npos);
  // What does apply passes.
  const std::vector<Case> accepted = {
      {kTrain, {"--out", "d", "--threads", "--run-id", "r1", "--credit", "4"}, ""},
      {kTrain, {"--out", "d", "--workers", "0", "--iterations", "10", "--csv"}, ""},
      {kTrain, {"--out", "d", "--mode", "sync", "--round-paths", "8"}, ""},
      {kCoord, {"--mode", "async", "--max-staleness", "128"}, ""},
      {kCoord, {"--out", "d", "--csv"}, ""},
      {kCoord, {"--dds", "fastdds", "--participant-profile", "p"}, ""}};
  for (const Case& c : accepted)
    EXPECT_EQ(RefusalOf(c.execution, c.args), "") << ::testing::PrintToString(c.args);
}

}  // namespace
}  // namespace hhadp::cli
