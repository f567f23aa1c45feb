// The coordinator and workers over the in-process transport: sync mode gives the
// same table as serial training, whatever the number of workers.
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <thread>

#include <fmt/format.h>

#include "trainer/coordinator.h"
#include "trainer/train_config.h"
#include "worker/worker.h"

namespace hhadp {
namespace {

Scenario ShortCase1() {
  Scenario s = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml");
  return s;
}

TrainConfig Config(const Scenario& s, std::uint64_t iterations) {
  TrainConfig tc = DefaultTrainConfig(s);
  tc.learner.iterations = iterations;
  tc.learner.seed = 11;
  return tc;
}

// Checkpoints and crashes of a run (all off by default).
struct Interruption {
  std::string checkpoint_dir;
  std::uint64_t checkpoint_every_paths = 0;
  std::uint64_t crash_after_paths = 0;
  bool resume = false;
};

std::vector<CellEntry> RunDistributed(const Scenario& s, const TrainConfig& rc, int workers,
                                      std::uint32_t round_paths, const std::string& mode,
                                      CoordinatorSummary* summary = nullptr,
                                      std::vector<WorkerSummary>* worker_summaries = nullptr,
                                      const Interruption& interruption = {}) {
  auto hub = MakeInProcHub();
  TransportOptions to;
  to.vendor = "inproc";
  to.run_id = "test-run";
  to.role = TransportRole::kCoordinator;
  auto ct = MakeInProcTransport(hub, to);
  LearningProblem probe(s, rc.aggregation);
  ValueTable table(TableCells(probe, rc.learner.algorithm), rc.table);
  CoordinatorOptions co;
  co.run_id = "test-run";
  co.mode = *FromString<CoordinatorMode>(mode);
  co.round_paths = round_paths;
  co.quiet = true;
  co.announce_interval_s = 0.05;
  co.checkpoint_dir = interruption.checkpoint_dir;
  co.checkpoint_every_paths = interruption.checkpoint_every_paths;
  co.crash_after_paths = interruption.crash_after_paths;
  Coordinator coord(s, rc, table, *ct, co);
  if (interruption.resume) {
    EXPECT_TRUE(coord.Resume());
  }
  std::vector<std::unique_ptr<Transport>> wts;
  std::vector<std::unique_ptr<Worker>> ws;
  std::vector<std::thread> threads;
  for (int i = 0; i < workers; ++i) {
    TransportOptions wo = to;
    wo.role = TransportRole::kWorker;
    wts.push_back(MakeInProcTransport(hub, wo));
    WorkerOptions opt;
    opt.worker_id = fmt::format("w{}", i);
    opt.run_id = "test-run";
    opt.quiet = true;
    opt.coordinator_timeout_s = 30;
    ws.push_back(std::make_unique<Worker>(*wts.back(), opt));
  }
  std::vector<WorkerSummary> wsum(ws.size());
  for (std::size_t i = 0; i < ws.size(); ++i)
    threads.emplace_back([&ws, &wsum, i] { wsum[i] = ws[i]->Run(); });
  const CoordinatorSummary sum = coord.Run();
  for (auto& w : ws) w->Stop();
  for (auto& t : threads) t.join();
  if (worker_summaries) *worker_summaries = wsum;
  if (interruption.crash_after_paths == 0) {
    EXPECT_TRUE(sum.completed);
    EXPECT_EQ(sum.paths_applied, rc.learner.iterations);
  }
  EXPECT_EQ(sum.refused.total(), 0u);
  if (summary) *summary = sum;
  std::vector<CellEntry> cells;
  table.Visited(cells);
  return cells;
}

TEST(InProcTraining, SyncRoundOfOneEqualsSerialTrainBitForBit) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 24);
  LearningProblem problem(s, rc.aggregation);
  ValueTable serial(TableCells(problem, rc.learner.algorithm), rc.table);
  Train(problem, rc.learner, serial);
  std::vector<CellEntry> expected;
  serial.Visited(expected);
  ASSERT_GT(expected.size(), 100u);
  EXPECT_EQ(RunDistributed(s, rc, 2, 1, "sync"), expected);
}

TEST(InProcTraining, SyncTableIndependentOfWorkerCount) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 48);
  const auto one = RunDistributed(s, rc, 1, 8, "sync");
  const auto three = RunDistributed(s, rc, 3, 8, "sync");
  ASSERT_FALSE(one.empty());
  EXPECT_EQ(one, three);
}

TEST(InProcTraining, AsyncAppliesEveryPathOnce) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 40);
  CoordinatorSummary sum;
  RunDistributed(s, rc, 2, 8, "async", &sum);
  EXPECT_EQ(sum.objective_N2.size(), 40u);
  EXPECT_LE(sum.max_staleness_seen, 64u);
}

// WorkerOptions::local_apply (default on): in async mode every simulated path is also
// applied to the worker's own replica; in sync mode never (the round's table must stay
// exactly the coordinator's, which the bit-for-bit tests above check).
TEST(InProcTraining, AsyncWorkersApplyTheirOwnPathsToTheirReplicaSyncWorkersDoNot) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 40);
  std::vector<WorkerSummary> ws;
  RunDistributed(s, rc, 2, 8, "async", nullptr, &ws);
  std::uint64_t done = 0, local = 0;
  for (const auto& w : ws) {
    done += w.paths_done;
    local += w.paths_applied_locally;
  }
  EXPECT_GE(done, 40u);
  EXPECT_EQ(local, done);
  RunDistributed(s, rc, 2, 8, "sync", nullptr, &ws);
  done = local = 0;
  for (const auto& w : ws) {
    done += w.paths_done;
    local += w.paths_applied_locally;
  }
  EXPECT_GE(done, 40u);
  EXPECT_EQ(local, 0u);
}

// A coordinator that crashes (no final checkpoint) and resumes from its last periodic
// checkpoint reaches the table of the uninterrupted run, bit for bit, whatever the
// stepsize rule: the checkpoint holds every piece of learner state (BAKF's included).
class ResumeWithEveryStepsize : public ::testing::TestWithParam<StepsizeRule> {};

TEST_P(ResumeWithEveryStepsize, CrashAndResumeReachTheUninterruptedTable) {
  const Scenario s = ShortCase1();
  TrainConfig rc = Config(s, 96);
  rc.learner.stepsize = GetParam();
  rc.table.bakf = GetParam() == StepsizeRule::kBakf;
  const auto uninterrupted = RunDistributed(s, rc, 2, 8, "sync");
  const auto dir = std::filesystem::temp_directory_path() /
                   fmt::format("hhadp-resume-{}-{}", ToString(GetParam()), ::getpid());
  std::filesystem::remove_all(dir);
  Interruption crash;
  crash.checkpoint_dir = dir.string();
  crash.checkpoint_every_paths = 8;
  crash.crash_after_paths = 44;  // mid-round: the checkpoint holds 40 paths
  CoordinatorSummary crashed;
  RunDistributed(s, rc, 2, 8, "sync", &crashed, nullptr, crash);
  EXPECT_FALSE(crashed.completed);
  Interruption resume;
  resume.checkpoint_dir = dir.string();
  resume.resume = true;
  CoordinatorSummary resumed;
  EXPECT_EQ(RunDistributed(s, rc, 2, 8, "sync", &resumed, nullptr, resume), uninterrupted);
  EXPECT_TRUE(resumed.resumed);
  std::filesystem::remove_all(dir);
}

// A checkpoint that cannot be written (here: every write goes to /dev/full) is a
// warning: the run goes on, tries again every period, and ends with the right table.
TEST(InProcTraining, CheckpointsOnAFullDiskWarnAndTheRunCompletes) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 48);
  const auto dir =
      std::filesystem::temp_directory_path() / fmt::format("hhadp-fulldisk-{}", ::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::create_symlink("/dev/full", dir / "checkpoint.bin.tmp");
  Interruption full;
  full.checkpoint_dir = dir.string();
  full.checkpoint_every_paths = 8;
  CoordinatorSummary sum;
  const auto cells = RunDistributed(s, rc, 2, 8, "sync", &sum, nullptr, full);
  EXPECT_TRUE(sum.completed);
  EXPECT_GE(sum.checkpoint_failures, 5u);
  EXPECT_EQ(sum.checkpoints_written, 0u);
  EXPECT_FALSE(std::filesystem::exists(dir / "checkpoint.bin"));
  EXPECT_EQ(cells, RunDistributed(s, rc, 1, 8, "sync"));
  std::filesystem::remove_all(dir);
}

// A worker whose every result for a path is refused (here: a cell outside the table)
// would have that path re-issued forever; the coordinator stops and says why.
TEST(InProcTraining, APathRefusedEveryTimeEndsTheRunWithItsReason) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 16);
  auto hub = MakeInProcHub();
  TransportOptions to;
  to.vendor = "inproc";
  to.run_id = "bad-run";
  to.role = TransportRole::kCoordinator;
  auto ct = MakeInProcTransport(hub, to);
  to.role = TransportRole::kWorker;
  auto wt = MakeInProcTransport(hub, to);
  ValueTable table(TableCells(LearningProblem(s, rc), rc.learner.algorithm), rc.table);
  CoordinatorOptions co;
  co.run_id = "bad-run";
  co.mode = CoordinatorMode::kAsync;
  co.quiet = true;
  co.announce_interval_s = 0.05;
  co.lease_timeout_ms = 200;
  Coordinator coord(s, rc, table, *ct, co);
  std::atomic<bool> done{false};
  std::thread broken_worker([&] {
    wire::WorkRequest req;
    req.run_id = "bad-run";
    req.worker_id = "broken";
    req.credit = 1;
    req.needs_snapshot = true;
    while (!done.load()) {
      wt->publish(req);
      std::vector<wire::Lease> leases;
      wt->wait(std::chrono::milliseconds(20));
      wt->take(leases);
      for (const auto& l : leases) {
        wire::ObservationBatch b;
        b.run_id = "bad-run";
        b.worker_id = "broken";
        b.lease_id = l.lease_id;
        for (std::uint64_t p : l.path_ids) {
          wire::PathObservations& o = b.paths.emplace_back();
          o.path_id = p;
          o.table_version = l.table_version;
          o.cells = {table.cells() + 5};  // outside the table
          o.values = {1.0};
        }
        wt->publish(b);
      }
    }
  });
  const CoordinatorSummary sum = coord.Run();
  done.store(true);
  broken_worker.join();
  EXPECT_FALSE(sum.completed);
  EXPECT_EQ(sum.paths_applied, 0u);
  EXPECT_GE(sum.refused.bad_cell, 3u);
  EXPECT_NE(sum.stop_reason.find("refused 3 times as bad_cell"), std::string::npos)
      << sum.stop_reason;
}

INSTANTIATE_TEST_SUITE_P(Stepsizes, ResumeWithEveryStepsize,
                         ::testing::Values(StepsizeRule::kHarmonic, StepsizeRule::kOneOverN,
                                           StepsizeRule::kConstant, StepsizeRule::kBakf),
                         [](const auto& p) { return std::string(ToString(p.param)); });

}  // namespace
}  // namespace hhadp
