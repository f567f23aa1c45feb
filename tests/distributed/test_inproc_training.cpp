// The coordinator and workers over the in-process transport: sync mode gives the
// same table as serial training, whatever the number of workers.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "trainer/distributed/coordinator.h"
#include "trainer/learning/train_config.h"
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

// How paths are leased (the defaults of CoordinatorOptions and WorkerOptions).
struct Leasing {
  std::uint32_t max_lease_paths = CoordinatorOptions{}.max_lease_paths;
  std::uint32_t credit = WorkerOptions{}.credit;
  double credit_s = WorkerOptions{}.credit_s;
  std::uint64_t max_staleness = CoordinatorOptions{}.max_staleness;
  double delta_interval_s = CoordinatorOptions{}.delta_interval_s;
};

std::vector<CellEntry> RunDistributed(const Scenario& s, const TrainConfig& rc, int workers,
                                      std::uint32_t round_paths, const std::string& mode,
                                      CoordinatorSummary* summary = nullptr,
                                      std::vector<WorkerSummary>* worker_summaries = nullptr,
                                      const Interruption& interruption = {},
                                      const Leasing& leasing = {}) {
  auto hub = MakeInProcHub();
  TransportOptions to;
  to.in_process = true;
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
  co.faults.crash_after_paths = interruption.crash_after_paths;
  co.max_lease_paths = leasing.max_lease_paths;
  co.max_staleness = leasing.max_staleness;
  co.delta_interval_s = leasing.delta_interval_s;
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
    opt.credit = leasing.credit;
    opt.credit_s = leasing.credit_s;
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
  // The final stop goes out every 200 ms of stop_linger_s (1 s), not in a flood: the
  // coordinator reads its own Control samples, so a linger loop that waited on the
  // transport woke at once after each copy.
  EXPECT_GE(sum.stops_sent, 1u);
  EXPECT_LE(sum.stops_sent, 6u);
  const double announcements = sum.wall_time_s / 0.05 + 2;
  EXPECT_LT(static_cast<double>(sum.transport.published),
            static_cast<double>(sum.leases_granted + 2 * sum.deltas_sent + sum.stops_sent) +
                2 * announcements + 50);
}

// A delta period longer than the run: the coordinator still sends a delta each time the
// table is max_staleness / 2 versions past the last one, so no result goes stale
// (RunDistributed expects none refused) and the run is not one of re-issued paths.
TEST(InProcTraining, ASlowDeltaPeriodLeavesNoResultStale) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 300);
  CoordinatorSummary sum;
  RunDistributed(s, rc, 2, 8, "async", &sum, nullptr, {}, Leasing{4, 2, 0.0, 128, 5.0});
  EXPECT_EQ(sum.paths_reissued, 0u);
  EXPECT_GE(sum.deltas_sent, 300u / 64 - 1);
}

// WorkerOptions::credit_s: a worker whose paths are cheap holds as many as take credit_s
// to simulate and asks for what it lacks, so they come in full leases (max_lease_paths),
// not `credit` at a time.
TEST(InProcTraining, ACreditInSecondsGetsCheapPathsInFullLeases) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 320);
  CoordinatorSummary by_count, by_time;
  RunDistributed(s, rc, 1, 8, "async", &by_count, nullptr, {}, Leasing{16, 2, 0.0, 1024});
  // 10 s of simulation is far more than any 16 paths take: every lease after the first
  // (asked for before any path was timed) holds 16 paths.
  RunDistributed(s, rc, 1, 8, "async", &by_time, nullptr, {}, Leasing{16, 2, 10.0, 1024});
  EXPECT_GE(by_count.leases_granted, 320u / 2);
  EXPECT_LE(by_time.leases_granted, 1 + (320u - 2) / 16 + 1);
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
// A worker written by hand: it asks for `credit` paths at a time and answers every lease with
// `answer(lease, leases answered so far)`, until the coordinator's run ends.
using Answer = std::function<wire::ObservationBatch(const wire::Lease&, int)>;
CoordinatorSummary RunHandWorker(const Scenario& s, const TrainConfig& rc, CoordinatorMode mode,
                                 const Answer& answer, ValueTable& table,
                                 std::uint32_t credit = 1) {
  auto hub = MakeInProcHub();
  TransportOptions to;
  to.in_process = true;
  to.run_id = "hand-run";
  to.role = TransportRole::kCoordinator;
  auto ct = MakeInProcTransport(hub, to);
  to.role = TransportRole::kWorker;
  auto wt = MakeInProcTransport(hub, to);
  CoordinatorOptions co;
  co.run_id = "hand-run";
  co.mode = mode;
  co.round_paths = 4;
  co.quiet = true;
  co.announce_interval_s = 0.05;
  co.lease_timeout_ms = 200;
  Coordinator coord(s, rc, table, *ct, co);
  std::atomic<bool> done{false};
  std::thread hand_worker([&] {
    wire::WorkRequest req;
    req.run_id = "hand-run";
    req.worker_id = "hand";
    req.credit = credit;
    req.needs_snapshot = true;
    int answered = 0;
    while (!done.load()) {
      wt->publish(req);
      std::vector<wire::Lease> leases;
      wt->wait(std::chrono::milliseconds(20));
      wt->take(leases);
      for (const auto& l : leases) {
        wire::ObservationBatch b = answer(l, answered++);
        b.run_id = "hand-run";
        b.worker_id = "hand";
        b.lease_id = l.lease_id;
        wt->publish(b);
      }
    }
  });
  const CoordinatorSummary sum = coord.Run();
  done.store(true);
  hand_worker.join();
  return sum;
}

TEST(InProcTraining, APathRefusedEveryTimeEndsTheRunWithItsReason) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 16);
  ValueTable table(TableCells(LearningProblem(s, rc), rc.learner.algorithm), rc.table);
  const CoordinatorSummary sum = RunHandWorker(
      s, rc, CoordinatorMode::kAsync,
      [&](const wire::Lease& l, int) {
        wire::ObservationBatch b;
        for (std::uint64_t p : l.path_ids) {
          wire::PathObservations& o = b.paths.emplace_back();
          o.path_id = p;
          o.table_version = l.table_version;
          o.cells = {table.cells() + 5};  // outside the table
          o.values = {1.0};
        }
        return b;
      },
      table);
  EXPECT_FALSE(sum.completed);
  EXPECT_EQ(sum.paths_applied, 0u);
  EXPECT_GE(sum.refused[Refusal::kBadCell], 3u);
  EXPECT_NE(sum.stop_reason.find("refused 3 times as bad_cell"), std::string::npos)
      << sum.stop_reason;
}

// Results merged per cell (wire::ObservationBatch::merged_*): each path observes cell 0
// at 1e6 N² and cell 1 at 3e6 N², sent as one (cell, count, mean) per cell for the whole
// lease. A batch whose counts do not add up to its paths' observations is refused as a
// whole, its paths handed out again; the others are applied as count observations.
TEST(InProcTraining, AMergedBatchAppliesItsCountsAndStandsOrFallsAsAWhole) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 12);
  auto merged = [](const wire::Lease& l, std::uint32_t count_per_path) {
    wire::ObservationBatch b;
    for (std::uint64_t p : l.path_ids) {
      wire::PathObservations& o = b.paths.emplace_back();
      o.path_id = p;
      o.table_version = l.table_version;
      o.observation_count = 2;
      o.path_objective_N2 = 4.0e6;
    }
    const auto n = static_cast<std::uint32_t>(l.path_ids.size());
    b.merged_cells = {0, 1};
    b.merged_values = {1.0e6, 3.0e6};
    b.merged_counts = {n * count_per_path, n};
    return b;
  };
  ValueTable table(TableCells(LearningProblem(s, rc), rc.learner.algorithm), rc.table);
  std::uint64_t first_lease_paths = 0;
  const CoordinatorSummary sum = RunHandWorker(
      s, rc, CoordinatorMode::kAsync,
      [&](const wire::Lease& l, int answered) {
        if (answered > 0) return merged(l, 1);
        first_lease_paths = l.path_ids.size();
        return merged(l, 2);  // cell 0 claims twice the observations the paths had
      },
      table, /*credit=*/4);
  EXPECT_TRUE(sum.completed) << sum.stop_reason;
  EXPECT_EQ(sum.paths_applied, 12u);
  EXPECT_EQ(sum.observations_applied, 24u);
  ASSERT_GT(first_lease_paths, 1u);  // the whole lease is refused, not one path
  EXPECT_EQ(sum.refused[Refusal::kBadLength], first_lease_paths);
  EXPECT_EQ(sum.refused.total(), sum.refused[Refusal::kBadLength]);
  EXPECT_EQ(table.visits(0), 12u);
  EXPECT_EQ(table.visits(1), 12u);
  EXPECT_DOUBLE_EQ(table.value(0), 1.0e6);
  EXPECT_DOUBLE_EQ(table.value(1), 3.0e6);
  EXPECT_EQ(table.version(), 12u);

  // A sync run applies path by path, in path order: a merged batch is refused there.
  ValueTable sync_table(TableCells(LearningProblem(s, rc), rc.learner.algorithm), rc.table);
  const CoordinatorSummary refused = RunHandWorker(
      s, rc, CoordinatorMode::kSync, [&](const wire::Lease& l, int) { return merged(l, 1); },
      sync_table);
  EXPECT_FALSE(refused.completed);
  EXPECT_EQ(refused.paths_applied, 0u);
  EXPECT_NE(refused.stop_reason.find("as bad_length"), std::string::npos) << refused.stop_reason;
}

// Workers of an async run send their observations merged per cell (paths of a lease
// repeat each other's cells, so fewer entries than observations go out, even while they
// still explore); those of a sync run send them path by path.
TEST(InProcTraining, AsyncWorkersMergeTheirObservationsSyncWorkersDoNot) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 64);
  for (const std::string mode : {"async", "sync"}) {
    CoordinatorSummary sum;
    std::vector<WorkerSummary> ws;
    RunDistributed(s, rc, 2, 8, mode, &sum, &ws, {}, Leasing{8, 8, 0.0, 256});
    std::uint64_t sent = 0, merged = 0;
    for (const auto& w : ws) {
      sent += w.observations_sent;
      merged += w.merged_cells_sent;
    }
    EXPECT_EQ(sum.observations_applied, sent) << mode;  // nothing refused or dropped
    if (mode == "async") {
      EXPECT_GT(merged, 0u);
      EXPECT_LT(merged, sent);
    } else {
      EXPECT_EQ(merged, 0u);
    }
  }
}

// Another participant (a transport of its own) claims the worker's id and sends what only
// the coordinator may send: plausible results for the worker's live leases, requests and
// heartbeats as the worker, Control "stop", table updates to version 2^64-1, leases for
// paths outside the run and an announcement of another incarnation. The coordinator binds
// the worker id to the participant that first used it and refuses the claims; the
// worker acts only on what the coordinator it joined sends. The run ends with the table
// of an undisturbed one.
TEST(InProcTraining, ClaimsFromAnotherParticipantAreRefusedAndTheTableIsUndisturbed) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 48);
  const auto undisturbed = RunDistributed(s, rc, 1, 8, "sync");
  auto hub = MakeInProcHub();
  TransportOptions to;
  to.in_process = true;
  to.run_id = "bind-run";
  to.role = TransportRole::kCoordinator;
  auto ct = MakeInProcTransport(hub, to);
  to.role = TransportRole::kWorker;
  auto wt = MakeInProcTransport(hub, to);
  auto hostile = MakeInProcTransport(hub, to);
  ValueTable table(TableCells(LearningProblem(s, rc), rc.learner.algorithm), rc.table);
  CoordinatorOptions co;
  co.run_id = "bind-run";
  co.mode = CoordinatorMode::kSync;
  co.round_paths = 8;
  co.quiet = true;
  co.announce_interval_s = 0.05;
  co.no_worker_timeout_s = 20;  // a worker stopped by a forgery fails the run, not the test
  Coordinator coord(s, rc, table, *ct, co);
  WorkerOptions wo;
  wo.worker_id = "w0";
  wo.run_id = "bind-run";
  wo.quiet = true;
  wo.coordinator_timeout_s = 30;
  Worker worker(*wt, wo);
  WorkerSummary ws;
  std::thread worker_thread([&] { ws = worker.Run(); });
  std::atomic<bool> done{false};
  std::uint64_t forgeries = 0;
  std::thread hostile_thread([&] {
    constexpr std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max();
    std::optional<wire::RunAnnouncement> announced;
    std::optional<wire::Lease> lease;  // the latest lease of w0
    while (!done.load()) {
      hostile->wait(std::chrono::milliseconds(2));
      std::vector<wire::RunAnnouncement> anns;
      hostile->take(anns);
      if (!anns.empty()) announced = anns.back();
      std::vector<wire::Lease> leases;
      hostile->take(leases);
      for (auto& l : leases)
        if (l.worker_id == "w0") lease = l;
      std::vector<wire::TableChunk> chunks;
      std::vector<wire::Heartbeat> beats;
      std::vector<wire::Control> ctl;
      hostile->take(chunks);
      hostile->take(beats);
      hostile->take(ctl);
      if (!announced || !lease) continue;  // w0 has joined and holds a lease from here on
      wire::ObservationBatch b;
      b.run_id = "bind-run";
      b.worker_id = "w0";
      b.lease_id = lease->lease_id;
      for (std::uint64_t p : lease->path_ids) {
        wire::PathObservations& o = b.paths.emplace_back();
        o.path_id = p;
        o.table_version = lease->table_version;
        o.cells = {0, 1};
        o.values = {1.0e6, 2.0e6};
        o.path_objective_N2 = 3.0e6;
      }
      b.credit = 4;
      b.table_version = lease->table_version;
      hostile->publish(b);
      wire::WorkRequest req;
      req.run_id = "bind-run";
      req.worker_id = "w0";
      req.credit = 64;
      req.needs_snapshot = true;
      hostile->publish(req);
      wire::Heartbeat hb;
      hb.run_id = "bind-run";
      hb.sender_id = "w0";
      hb.role = "worker";
      hostile->publish(hb);
      wire::Control stop;
      stop.run_id = "bind-run";
      stop.command = "stop";
      hostile->publish(stop);
      for (const bool snapshot : {false, true}) {
        wire::TableChunk c;
        c.run_id = "bind-run";
        c.snapshot = snapshot;
        c.from_version = snapshot ? 0 : lease->table_version;
        c.to_version = kMax;
        c.chunk_count = 1;
        c.cells = {0};
        c.values = {1e12};
        c.visits = {1};
        hostile->publish(c);
      }
      wire::Lease forged = *lease;
      forged.lease_id = kMax - forgeries;
      forged.path_ids = {rc.learner.first_path_id + rc.learner.iterations + 7};
      hostile->publish(forged);
      wire::RunAnnouncement other = *announced;
      other.coordinator_incarnation += 1 + forgeries;
      hostile->publish(other);
      ++forgeries;
    }
  });
  // A worker misled by a forgery may never finish the run: it then fails, not hangs.
  std::mutex ended_mutex;
  std::condition_variable ended;
  std::thread watchdog([&] {
    std::unique_lock lock(ended_mutex);
    ended.wait_for(lock, std::chrono::seconds(60), [&] { return done.load(); });
    coord.Stop();
  });
  const CoordinatorSummary sum = coord.Run();
  {
    std::lock_guard lock(ended_mutex);
    done.store(true);
  }
  ended.notify_all();
  worker.Stop();
  watchdog.join();
  hostile_thread.join();
  worker_thread.join();
  EXPECT_GT(forgeries, 10u);
  EXPECT_TRUE(sum.completed) << sum.stop_reason;
  EXPECT_EQ(sum.paths_applied, rc.learner.iterations);
  EXPECT_EQ(sum.paths_by_worker.at("w0"), rc.learner.iterations);
  EXPECT_GT(sum.refused[Refusal::kWrongSender], 0u);
  // Nothing else was refused: the worker never worked a forged lease or table.
  EXPECT_EQ(sum.refused.total(), sum.refused[Refusal::kWrongSender]);
  EXPECT_EQ(ws.reconnects, 0u);
  EXPECT_GT(ws.foreign_samples, 0u);
  std::vector<CellEntry> cells;
  table.Visited(cells);
  EXPECT_EQ(cells, undisturbed);
}

// A worker id bound to a participant passes to another one only once the coordinator has
// lost the first (its leases went back to the queue): a worker restarted under its id
// rejoins, and nobody takes over a live worker's id.
TEST(InProcTraining, AWorkerIdPassesToAnotherParticipantOnlyOnceItsHolderIsLost) {
  const Scenario s = ShortCase1();
  const TrainConfig rc = Config(s, 1000);
  auto hub = MakeInProcHub();
  TransportOptions to;
  to.in_process = true;
  to.run_id = "rebind-run";
  to.role = TransportRole::kCoordinator;
  auto ct = MakeInProcTransport(hub, to);
  to.role = TransportRole::kWorker;
  auto first = MakeInProcTransport(hub, to);
  auto second = MakeInProcTransport(hub, to);
  ValueTable table(TableCells(LearningProblem(s, rc), rc.learner.algorithm), rc.table);
  CoordinatorOptions co;
  co.run_id = "rebind-run";
  co.mode = CoordinatorMode::kAsync;
  co.quiet = true;
  co.worker_timeout_s = 2.0;
  co.lease_timeout_ms = 100000;
  co.announce_interval_s = 0.05;  // its heartbeats mark its passes (below)
  Coordinator coord(s, rc, table, *ct, co);
  CoordinatorSummary sum;
  std::thread run([&] { sum = coord.Run(); });
  wire::WorkRequest req;
  req.run_id = "rebind-run";
  req.worker_id = "wx";
  req.credit = 1;
  req.needs_snapshot = true;
  // The lease ids granted to "wx" (both participants read every lease).
  auto leases_for_wx = [](Transport& t) {
    std::vector<wire::Lease> leases;
    t.take(leases);
    std::set<std::uint64_t> ids;
    for (const auto& l : leases)
      if (l.worker_id == "wx") ids.insert(l.lease_id);
    return ids;
  };
  auto until = [](double seconds) {
    return std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  };
  std::set<std::uint64_t> granted;
  first->publish(req);  // binds "wx" to the first participant; one request, one lease
  for (auto end = until(5); granted.empty() && std::chrono::steady_clock::now() < end;) {
    first->wait(std::chrono::milliseconds(20));
    granted = leases_for_wx(*first);
  }
  ASSERT_EQ(granted.size(), 1u);
  // Leases for "wx" other than the first's (which reaches the second too, possibly after
  // the first took it).
  auto others = [&](const std::set<std::uint64_t>& ids) {
    return std::count_if(ids.begin(), ids.end(), [&](auto id) { return !granted.count(id); });
  };
  // While the first keeps "wx" alive, the second's requests as "wx" get nothing. The
  // second asks until it has seen three heartbeats of the coordinator, one per pass that
  // announces: the pass before the third has read its first request (and any lease for
  // it is published).
  wire::Heartbeat alive;
  alive.run_id = "rebind-run";
  alive.sender_id = "wx";
  alive.role = "worker";
  int passes = 0;
  for (auto end = until(20); passes < 3 && std::chrono::steady_clock::now() < end;) {
    first->publish(alive);
    second->publish(req);
    second->wait(std::chrono::milliseconds(20));
    std::vector<wire::Heartbeat> beats;
    second->take(beats);
    for (const auto& b : beats) passes += b.sender_id == "coordinator" ? 1 : 0;
  }
  EXPECT_GE(passes, 3);
  EXPECT_EQ(others(leases_for_wx(*second)), 0u);
  // Once the first is silent past the worker timeout, the id is the second's.
  long second_leases = 0;
  for (auto end = until(30); second_leases == 0 && std::chrono::steady_clock::now() < end;) {
    second->publish(req);
    second->wait(std::chrono::milliseconds(20));
    second_leases = others(leases_for_wx(*second));
  }
  coord.Stop();
  run.join();
  EXPECT_GT(second_leases, 0);
  EXPECT_GT(sum.refused[Refusal::kWrongSender], 0u);
  EXPECT_GE(sum.workers_lost, 1u);
}

INSTANTIATE_TEST_SUITE_P(Stepsizes, ResumeWithEveryStepsize,
                         ::testing::Values(StepsizeRule::kHarmonic, StepsizeRule::kOneOverN,
                                           StepsizeRule::kConstant, StepsizeRule::kBakf),
                         [](const auto& p) { return std::string(ToString(p.param)); });

}  // namespace
}  // namespace hhadp
