// The distributed trainer with real processes of the built `hhadp` binary over DDS:
// a worker killed (SIGKILL) mid-lease, results sent past their lease's deadline, a
// worker started late, the coordinator killed and resumed, bad samples from a separate
// injector process, and async training against serial training. Faults come from the
// test hooks (HHADP_FAULT_INJECTION, common/fault_injection.h) and signals, never from
// timing; every wait is bounded by the test's budget (ProcessTest). Sync-mode runs are checked bit
// for bit against the sync reference computed in this process: a path lost, applied twice, applied
// out of order or a bad sample applied would change the table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <regex>

#include <fmt/format.h>

#include "report/training_products.h"
#include "tests/distributed/process_util.h"

namespace hhadp::dtest {
namespace {

struct RunSpec {
  std::string vendor = "fastdds";
  std::string mode = "sync";
  std::uint64_t iterations = 96;
  std::uint32_t round_paths = 8;
  std::int64_t lease_timeout_ms = 2500;
  double worker_timeout_s = 1.5;
  std::uint64_t seed = 11;
  std::string run = UniqueRun("run");
  int domain = UniqueDomain();
};

std::vector<std::string> CoordinatorArgv(const RunSpec& r, const std::string& out,
                                         std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {kHhadp,
                                "--quiet",
                                "coordinator",
                                "--scenario",
                                kCase1,
                                "--out",
                                out,
                                "--mode",
                                r.mode,
                                "--iterations",
                                std::to_string(r.iterations),
                                "--seed",
                                std::to_string(r.seed),
                                "--lease-timeout-ms",
                                std::to_string(r.lease_timeout_ms),
                                "--worker-timeout-s",
                                fmt::format("{}", r.worker_timeout_s),
                                "--no-plots"};
  if (r.mode == "sync") a.insert(a.end(), {"--round-paths", std::to_string(r.round_paths)});
  for (auto& s : DdsArgs(r.vendor, r.run, r.domain)) a.push_back(s);
  for (auto& s : extra) a.push_back(s);
  return a;
}

std::vector<std::string> WorkerArgv(const RunSpec& r, const std::string& id,
                                    const std::string& vendor = "") {
  // Not --quiet: the worker's closing line (paths, snapshots, reconnects) is asserted on.
  std::vector<std::string> a = {
      kHhadp, "worker",        "--worker-id", id, "--coordinator-timeout-s",
      "120",  "--heartbeat-s", "0.25"};
  for (auto& s : DdsArgs(vendor.empty() ? r.vendor : vendor, r.run, r.domain)) a.push_back(s);
  return a;
}

TrainConfig Config(const RunSpec& r) {
  TrainConfig tc = DefaultTrainConfig(LoadScenario(kCase1));
  tc.learner.iterations = r.iterations;
  tc.learner.seed = r.seed;
  return tc;
}

// "[worker w1] 12 paths, 3400 observations in 6 samples, 5 leases, 7 deltas, 1 snapshots, 0
// reconnects"
struct WorkerLine {
  long paths = -1, snapshots = -1, reconnects = -1;
};
WorkerLine ParseWorkerLine(const std::string& log) {
  static const std::regex re(
      R"(\] (\d+) paths, \d+ observations in \d+ samples, \d+ leases, \d+ deltas, (\d+) snapshots, (\d+) reconnects)");
  WorkerLine w;
  std::smatch m;
  if (std::regex_search(log, m, re)) {
    w.paths = std::stol(m[1]);
    w.snapshots = std::stol(m[2]);
    w.reconnects = std::stol(m[3]);
  }
  return w;
}

void ExpectSameTable(const std::vector<CellEntry>& got, const std::vector<CellEntry>& want) {
  ASSERT_EQ(got.size(), want.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < got.size(); ++i) differ += got[i] == want[i] ? 0 : 1;
  EXPECT_EQ(differ, 0u) << "cells differ from the sync reference";
}

constexpr auto kRunTimeout = 240000ms;

class DistributedProcesses : public ProcessTest {};

TEST_F(DistributedProcesses, WorkerKilledMidLeaseLosesNoPathAndRepeatsNone) {
  const TempDir& dir = dir_;
  RunSpec r;
  r.iterations = 400;
  r.round_paths = 64;
  Proc coord(CoordinatorArgv(r, dir / "out", {"--checkpoint-every-paths", "8"}),
             dir / "coordinator.log");
  // w1 stops working on its 5th lease (the test hook): it holds that lease's paths
  // unworked when it is killed, whatever the timing.
  Proc w1(WithFaults("worker.hang_after_leases=5", WorkerArgv(r, "w1")), dir / "w1.log");
  Proc w2(WorkerArgv(r, "w2"), dir / "w2.log");
  ASSERT_TRUE(WaitFor([&] { return w1.log().find("hanging with lease") != std::string::npos; },
                      Left(120000ms)))
      << w1.log();
  w1.Signal(SIGKILL);
  ASSERT_EQ(coord.WaitOrKill(Left(kRunTimeout)), 0) << coord.log();
  const auto s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"].get<std::uint64_t>(), r.iterations);
  EXPECT_GT(s["paths_reissued"].get<std::uint64_t>(), 0u) << "w1's leased paths were not re-issued";
  EXPECT_GE(s["workers_lost"].get<std::uint64_t>(), 1u);
  EXPECT_GT(s["paths_by_worker"].value("w2", 0), 0);
  ExpectSameTable(ReadTable(dir / "out"),
                  SyncReference(LoadScenario(kCase1), Config(r), r.round_paths));
}

// A result that arrives past its lease's deadline is refused, and the run still applies
// every path once, with the right result: w1 holds the results of its first lease (the
// test hook) until it sees those paths leased again, which the coordinator does only
// once that lease has expired, and sends them then. w1 is the only worker, so the late
// results reach the coordinator before those of the paths' new lease (one writer, in
// order) and so before the run can end.
TEST_F(DistributedProcesses, AResultPastItsLeaseDeadlineIsRefusedAndThePathAppliedOnce) {
  const TempDir& dir = dir_;
  RunSpec r;
  r.iterations = 200;
  r.round_paths = 64;
  r.lease_timeout_ms = 1500;
  Proc coord(CoordinatorArgv(r, dir / "out"), dir / "coordinator.log");
  Proc w1(WithFaults("worker.late_results_of_lease=1", WorkerArgv(r, "w1")), dir / "w1.log");
  ASSERT_EQ(coord.WaitOrKill(Left(kRunTimeout)), 0);
  // "holding the results of lease 1 (2 paths) until ..."
  static const std::regex held(R"(holding the results of lease \d+ \((\d+) paths\))");
  std::smatch m;
  const std::string log = w1.log();
  ASSERT_TRUE(std::regex_search(log, m, held));
  const int late = std::stoi(m[1]);
  EXPECT_NE(log.find("sending the results of lease"), std::string::npos);
  const auto s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"].get<std::uint64_t>(), r.iterations);
  // Each late result is for a path its lease no longer holds: refused, nothing else is.
  EXPECT_EQ(s["refused"]["unknown_lease"].get<int>(), late) << s.dump(2);
  EXPECT_EQ(s["refused"]["total"].get<int>(), late) << s.dump(2);
  EXPECT_GE(s["paths_reissued"].get<int>(), late);
  ExpectSameTable(ReadTable(dir / "out"),
                  SyncReference(LoadScenario(kCase1), Config(r), r.round_paths));
}

// Workers on hosts whose clocks are ten minutes ahead and behind the coordinator's:
// lease deadlines are durations counted from receipt on each host's monotonic clock,
// so no lease is dropped or kept past its time and no path is re-issued.
TEST_F(DistributedProcesses, WorkersWithSkewedClocksLoseNoLease) {
  if (!std::filesystem::exists("/usr/bin/faketime")) GTEST_SKIP() << "faketime not installed";
  const TempDir& dir = dir_;
  RunSpec r;
  r.vendor = "cyclone";
  r.iterations = 160;
  Proc coord(CoordinatorArgv(r, dir / "out"), dir / "coordinator.log");
  auto skewed = [&](const std::string& offset, const std::string& id) {
    std::vector<std::string> a = {
        "/usr/bin/env", "FAKETIME_DONT_FAKE_MONOTONIC=1", "/usr/bin/faketime", "-m", "-f", offset};
    for (auto& s : WorkerArgv(r, id)) a.push_back(s);
    return a;
  };
  Proc ahead(skewed("+10m", "ahead"), dir / "ahead.log");
  Proc behind(skewed("-10m", "behind"), dir / "behind.log");
  ASSERT_EQ(coord.WaitOrKill(Left(kRunTimeout)), 0) << coord.log();
  const auto s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_reissued"].get<std::uint64_t>(), 0u) << s.dump(2);
  EXPECT_EQ(s["refused"]["total"].get<std::uint64_t>(), 0u) << s.dump(2);
  EXPECT_GT(s["paths_by_worker"].value("ahead", 0), 0) << s.dump(2);
  EXPECT_GT(s["paths_by_worker"].value("behind", 0), 0) << s.dump(2);
  ExpectSameTable(ReadTable(dir / "out"),
                  SyncReference(LoadScenario(kCase1), Config(r), r.round_paths));
}

// A worker that joins a running async run takes a snapshot of the table and works: w1
// hangs on its 40th lease (the test hook, after its first paths were applied), so the
// late worker, a Fast DDS process on a Cyclone run (interop), does the rest.
TEST_F(DistributedProcesses, LateWorkerJoinsBySnapshotAndContributes) {
  const TempDir& dir = dir_;
  RunSpec r;
  r.vendor = "cyclone";
  r.mode = "async";
  r.iterations = 1000;
  Proc coord(CoordinatorArgv(r, dir / "out"), dir / "coordinator.log");
  Proc w1(WithFaults("worker.hang_after_leases=40", WorkerArgv(r, "w1")), dir / "w1.log");
  ASSERT_TRUE(WaitFor([&] { return w1.log().find("hanging with lease") != std::string::npos; },
                      Left(120000ms)));
  Proc late(WorkerArgv(r, "late", "fastdds"), dir / "late.log");
  ASSERT_EQ(coord.WaitOrKill(Left(kRunTimeout)), 0);
  ASSERT_EQ(late.WaitOrKill(Left(30000ms)), 0);
  const auto s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"].get<std::uint64_t>(), r.iterations);
  EXPECT_GT(s["paths_by_worker"].value("w1", 0), 0) << s.dump(2);
  EXPECT_GT(s["paths_by_worker"].value("late", 0), 0) << s.dump(2);
  const WorkerLine wl = ParseWorkerLine(late.log());
  EXPECT_GE(wl.snapshots, 1);
  EXPECT_GT(wl.paths, 0);
}

TEST_F(DistributedProcesses, CoordinatorKilledAndResumedReachesTheSameTable) {
  const TempDir& dir = dir_;
  RunSpec r;
  r.iterations = 600;
  const std::vector<std::string> every_round = {"--checkpoint-every-paths", "8"};
  Proc w1(WorkerArgv(r, "w1"), dir / "w1.log");
  Proc w2(WorkerArgv(r, "w2"), dir / "w2.log");
  {
    Proc first(CoordinatorArgv(r, dir / "out", every_round), dir / "coordinator1.log");
    ASSERT_TRUE(
        WaitFor([&] { return CheckpointPaths(dir / "out/checkpoint") >= 200; }, Left(120000ms)))
        << first.log();
    first.Signal(SIGKILL);
    EXPECT_EQ(first.WaitOrKill(Left(10000ms)), 128 + SIGKILL);
  }
  const std::uint64_t checkpointed = CheckpointPaths(dir / "out/checkpoint");
  ASSERT_LT(checkpointed, r.iterations);
  std::vector<std::string> resume = every_round;
  resume.push_back("--resume");
  Proc second(CoordinatorArgv(r, dir / "out", resume), dir / "coordinator2.log");
  ASSERT_EQ(second.WaitOrKill(Left(kRunTimeout)), 0) << second.log();
  const auto s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["resumed"].get<bool>());
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"].get<std::uint64_t>(), r.iterations);
  // The workers found the resumed coordinator by themselves and did its work.
  EXPECT_GT(s["paths_by_worker"].value("w1", 0) + s["paths_by_worker"].value("w2", 0), 0);
  ASSERT_EQ(w1.WaitOrKill(Left(30000ms)), 0);
  EXPECT_GE(ParseWorkerLine(w1.log()).reconnects, 1) << w1.log();
  // The exported table of the resumed run against the uninterrupted sync run,
  // exported and read back the same way.
  const Scenario sc = LoadScenario(kCase1);
  const TrainConfig tc = Config(r);
  LearningProblem problem(sc, tc.aggregation);
  ValueTable ref(TableCells(problem, tc.learner.algorithm), tc.table);
  for (const auto& e : SyncReference(sc, tc, r.round_paths)) ref.Set(e.cell, e.value, e.visits);
  WriteTableFile(dir / "reference.h5",
                 MakeTableFile(problem, tc.learner.algorithm, ref, r.iterations));
  ExpectSameTable(ReadTable(dir / "out"), ReadTableFile(dir / "reference.h5").entries);
}

// A second coordinator started on a run that has one refuses (exit 2, one line, no
// checkpoint); the first goes on and ends with the sync reference table.
TEST_F(DistributedProcesses, ASecondCoordinatorOnARunRefusesAndTheFirstFinishes) {
  const TempDir& dir = dir_;
  RunSpec r;
  Proc first(CoordinatorArgv(r, dir / "out1"), dir / "coordinator1.log");
  std::vector<std::string> probe = {HHADP_INJECT, "--until-announced"};
  for (auto& a : DdsArgs(r.vendor, r.run, r.domain)) probe.push_back(a);
  Proc announced(probe, dir / "probe.log");
  ASSERT_EQ(announced.WaitOrKill(Left(60000ms)), 0) << announced.log();
  Proc second(CoordinatorArgv(r, dir / "out2"), dir / "coordinator2.log");
  EXPECT_EQ(second.WaitOrKill(Left(60000ms)), 2) << second.log();
  EXPECT_NE(second.log().find("already has a coordinator"), std::string::npos) << second.log();
  EXPECT_EQ(CheckpointPaths(dir / "out2/checkpoint"), 0u);
  EXPECT_FALSE(std::filesystem::exists(dir / "out2/value_table.h5"));
  Proc w1(WorkerArgv(r, "w1"), dir / "w1.log");
  Proc w2(WorkerArgv(r, "w2"), dir / "w2.log");
  ASSERT_EQ(first.WaitOrKill(Left(kRunTimeout)), 0) << first.log();
  const auto s = ReadSummary(dir / "out1");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_FALSE(s["rival_coordinator"].get<bool>());
  ExpectSameTable(ReadTable(dir / "out1"),
                  SyncReference(LoadScenario(kCase1), Config(r), r.round_paths));
}

TEST_F(DistributedProcesses, BadSamplesFromAnotherProcessAreRefusedAndNeverApplied) {
  const TempDir& dir = dir_;
  RunSpec r;
  r.iterations = 2000;
  r.lease_timeout_ms = 60000;  // no expiry: every refusal below comes from the injector
  Proc coord(CoordinatorArgv(r, dir / "out"), dir / "coordinator.log");
  // The injector listens before any worker starts, and holds a lease of the round it
  // injects in until the coordinator has read every sample it sent (hhadp_inject).
  std::vector<std::string> inject = {HHADP_INJECT, "--repeat", "3", "--timeout-s",
                                     LeftSeconds(200000ms)};
  for (auto& s : DdsArgs(r.vendor, r.run, r.domain)) inject.push_back(s);
  Proc injector(inject, dir / "inject.log");
  ASSERT_TRUE(
      WaitFor([&] { return injector.log().find("listening") != std::string::npos; }, Left(60000ms)))
      << injector.log();
  Proc w1(WorkerArgv(r, "w1"), dir / "w1.log");
  Proc w2(WorkerArgv(r, "w2"), dir / "w2.log");
  ASSERT_EQ(injector.WaitOrKill(Left(200000ms)), 0) << injector.log();
  EXPECT_NE(injector.log().find("holding a lease"), std::string::npos) << injector.log();
  ASSERT_EQ(coord.WaitOrKill(Left(kRunTimeout)), 0) << coord.log();
  const auto s = ReadSummary(dir / "out");
  const auto& ref = s["refused"];
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"].get<std::uint64_t>(), r.iterations);
  // Every kind claiming the real worker's id, plausible results for its live lease
  // included, comes from another participant than the one the id is bound to: 3 × 15
  // kinds, less the two the transport drops (foreign run, schema).
  EXPECT_GE(ref["wrong_sender"].get<int>(), 1) << s.dump(2);
  EXPECT_LE(ref["wrong_sender"].get<int>(), 3 * 13);
  // The same kinds under the injector's own id reach the content checks: 3 × (out of
  // range + huge) cells, 3 × (NaN, inf, NaN objective), 3 × (mismatch, absurd size, no
  // paths, too many paths).
  EXPECT_GE(ref["bad_cell"].get<int>(), 1) << s.dump(2);
  EXPECT_LE(ref["bad_cell"].get<int>(), 6);
  EXPECT_GE(ref["bad_value"].get<int>(), 1);
  EXPECT_LE(ref["bad_value"].get<int>(), 9);
  EXPECT_GE(ref["bad_length"].get<int>(), 1);
  EXPECT_LE(ref["bad_length"].get<int>(), 12);
  EXPECT_GE(ref["future_version"].get<int>(), 1);
  // Path 0 again (duplicate), the injector's plausible results and the forged lease id,
  // which are refused as not its lease, as another round's, or as a duplicate when the
  // real result came first.
  EXPECT_GE(ref["duplicate"].get<int>(), 1);
  EXPECT_GE(ref["unknown_lease"].get<int>() + ref["stale"].get<int>() + ref["duplicate"].get<int>(),
            2);
  EXPECT_GE(s["transport"]["rejected_foreign_run"].get<int>(), 1);
  EXPECT_GE(s["transport"]["rejected_schema"].get<int>(), 1);
  // Every refusal reason seen is logged with its sender (rate-limited).
  for (const char* reason :
       {"as bad_cell", "as bad_value", "as bad_length", "as future_version", "as wrong_sender"})
    EXPECT_NE(coord.log().find(reason), std::string::npos) << reason << "\n" << coord.log();
  EXPECT_NE(coord.log().find("from '"), std::string::npos) << coord.log();
  EXPECT_NE(coord.log().find("sent by participant "), std::string::npos) << coord.log();
  ExpectSameTable(ReadTable(dir / "out"),
                  SyncReference(LoadScenario(kCase1), Config(r), r.round_paths));
}

// Resident memory of a process, in MiB (0 once it has ended).
double RssMiB(pid_t pid) {
  std::istringstream in(ReadText("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

// A hostile process floods the run (new worker ids, garbage results, checkpoint
// requests, chunks of updates that never complete): the coordinator's and the workers'
// memory stays within a bound, and training ends with the right table.
TEST_F(DistributedProcesses, AFloodFromAHostileProcessLeavesMemoryFlatAndTheTableRight) {
  const TempDir& dir = dir_;
  RunSpec r;
  r.vendor = "cyclone";
  r.iterations = 4000;
  r.lease_timeout_ms = 60000;  // the injector holds its lease until it has flooded
  Proc coord(CoordinatorArgv(r, dir / "out", {"--checkpoint-every-paths", "8"}),
             dir / "coordinator.log");
  // The injector listens before the workers start, and holds a lease (of a round past the
  // first) until the coordinator has read its flood: the run lasts as long as the flood.
  constexpr int kFloodRounds = 3000;
  std::vector<std::string> inject = {HHADP_INJECT,
                                     "--repeat",
                                     "1",
                                     "--flood",
                                     std::to_string(kFloodRounds),
                                     "--timeout-s",
                                     LeftSeconds(kRunTimeout)};
  for (auto& s : DdsArgs(r.vendor, r.run, r.domain)) inject.push_back(s);
  Proc injector(inject, dir / "inject.log");
  ASSERT_TRUE(WaitFor([&] { return injector.log().find("listening") != std::string::npos; },
                      Left(60000ms)));
  Proc w1(WorkerArgv(r, "w1"), dir / "w1.log");
  Proc w2(WorkerArgv(r, "w2"), dir / "w2.log");
  ASSERT_TRUE(WaitFor([&] { return injector.log().find("holding a lease") != std::string::npos; },
                      Left(120000ms)));
  const std::vector<Proc*> procs = {&coord, &w1, &w2};
  std::vector<double> base, peak;
  for (Proc* p : procs) base.push_back(RssMiB(p->pid()));
  peak = base;
  // The run lasts as long as the flood: the injector holds a lease until its end.
  WaitFor(
      [&] {
        for (std::size_t i = 0; i < procs.size(); ++i)
          peak[i] = std::max(peak[i], RssMiB(procs[i]->pid()));
        return !coord.running();
      },
      Left(kRunTimeout));
  ASSERT_EQ(coord.WaitOrKill(Left(10000ms)), 0) << coord.log();
  ASSERT_EQ(injector.WaitOrKill(Left(60000ms)), 0) << injector.log();
  // Its report is the one JSON line; progress lines go to the same log.
  const std::string log = injector.log();
  const std::size_t report = log.rfind("\n{", log.size() - 2);
  const nlohmann::json sent =
      nlohmann::json::parse(log.substr(report == std::string::npos ? 0 : report + 1));
  EXPECT_EQ(sent["sent"]["flood_rounds"].get<int>(), kFloodRounds) << injector.log();
  for (std::size_t i = 0; i < procs.size(); ++i) {
    std::printf("flood: process %zu RSS %.1f MiB before, peak %.1f MiB\n", i, base[i], peak[i]);
    EXPECT_LT(peak[i] - base[i], 128.0) << "process " << i;
  }
  const auto s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"].get<std::uint64_t>(), r.iterations);
  EXPECT_GT(s["refused"]["total"].get<std::uint64_t>(), 100u);
  ExpectSameTable(ReadTable(dir / "out"),
                  SyncReference(LoadScenario(kCase1), Config(r), r.round_paths));
}

// Case 1's path objectives are of two kinds: a legal trip (≈ 3.84e4 kN^2 once learned,
// all legal trips of a learned table within 0.1 % of each other) and a trip that breaks a
// rule (≈ 2.04e6 kN^2, the rule penalty). Serial training itself keeps alternating
// between stretches of legal and of penalized paths long after it first reaches legal
// trips (docs/DISTRIBUTED.md), so the median of the last paths flips between the two levels
// and is no sound "converged objective". The tail is split instead: which fraction of
// it is legal, and the median of its legal trips (the objective of the learned policy).
constexpr double kLegalBelow_N2 = 1e11;  // 1e5 kN^2: far above a legal trip, far below a penalty

struct TailStats {
  double legal_fraction = 0.0;
  double legal_median_N2 = std::nan("");
};

TailStats Tail(const std::vector<double>& v, std::size_t tail) {
  const std::size_t n = std::min(tail, v.size());
  std::vector<double> legal;
  for (std::size_t i = v.size() - n; i < v.size(); ++i)
    if (v[i] < kLegalBelow_N2) legal.push_back(v[i]);
  TailStats t;
  t.legal_fraction = n ? static_cast<double>(legal.size()) / static_cast<double>(n) : 0.0;
  if (!legal.empty()) {
    std::nth_element(legal.begin(), legal.begin() + static_cast<std::ptrdiff_t>(legal.size() / 2),
                     legal.end());
    t.legal_median_N2 = legal[legal.size() / 2];
  }
  return t;
}

std::vector<double> ConvergenceObjectives(const std::string& out_dir) {
  std::ifstream in(out_dir + "/convergence.csv");
  std::string line;
  std::getline(in, line);  // header
  std::vector<double> obj;
  while (std::getline(in, line)) {
    const auto a = line.find(','), b = line.find(',', a + 1);
    obj.push_back(std::stod(line.substr(a + 1, b - a - 1)) * 1e6);  // kN^2 -> N^2
  }
  return obj;
}

// The bound: async training's converged objective within 2 % of serial on Case 1 with
// a fixed budget (40 000 paths, `hhadp train --workers 2`: its loopback preset, async).
// With the arrival look-ahead no path of either ends late after the first 10 %, the
// tails' medians are within 2 %, and the exported (final) tables are legal and within
// 2 % of each other.
TEST_F(DistributedProcesses, AsyncTwoWorkersConvergeWithinTwoPercentOfSerial) {
  const TempDir& dir = dir_;
  RunSpec r;
  r.iterations = 40000;
  // The loopback preset of `train --workers N` (app/training.cpp ApplyLocalPreset): Cyclone,
  // 2 ms deltas, leases of up to 16 paths asked for with a credit of at least 8 paths and
  // of 2 ms of simulation, results up to 256 paths behind, a 0.5 ms coordinator loop.
  Proc coord({kHhadp, "--quiet", "train", "--scenario", kCase1, "--workers", "2", "--run-id", r.run,
              "--domain", std::to_string(r.domain), "--iterations", std::to_string(r.iterations),
              "--seed", std::to_string(r.seed), "--no-plots", "--out", dir / "out"},
             dir / "train.log");
  ASSERT_EQ(coord.WaitOrKill(Left(kRunTimeout)), 0) << coord.log();
  // Serial training with the same budget, after the distributed run (2 cores).
  const Scenario sc = LoadScenario(kCase1);
  const TrainConfig tc = Config(r);
  const LearningProblem problem(sc, tc);
  ValueTable table(TableCells(problem, tc.learner.algorithm), tc.table);
  const TrainingSummary serial = Train(problem, tc.learner, table, {});
  const auto s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"].get<std::uint64_t>(), r.iterations);
  EXPECT_EQ(s["mode"], "async");
  ASSERT_EQ(s["paths_by_worker"].size(), 2u) << s.dump(2);
  for (const auto& [id, paths] : s["paths_by_worker"].items()) EXPECT_GT(paths.get<int>(), 0) << id;
  const auto dist = ConvergenceObjectives(dir / "out");
  ASSERT_EQ(dist.size(), r.iterations);
  const std::size_t after_first_tenth = r.iterations - r.iterations / 10;
  const TailStats want = Tail(serial.objective_N2, after_first_tenth);
  const TailStats got = Tail(dist, after_first_tenth);
  const std::string both = fmt::format(
      "async: {:.2f} % legal, legal median {:.6g} kN^2; serial: {:.2f} % legal, legal median "
      "{:.6g} kN^2; mean staleness {}",
      100 * got.legal_fraction, got.legal_median_N2 * 1e-6, 100 * want.legal_fraction,
      want.legal_median_N2 * 1e-6, s["mean_staleness"].dump());
  std::cout << both << "\n";  // the figures, also when the test passes
  EXPECT_EQ(want.legal_fraction, 1.0) << both;
  EXPECT_EQ(got.legal_fraction, 1.0) << both;
  EXPECT_NEAR(got.legal_median_N2 / want.legal_median_N2, 1.0, 0.02) << both;
  // The exported policies: the final tables, legal, and within 2 % of each other.
  const GreedyCheck serial_policy = RunGreedyTrips(problem, table, tc.learner.algorithm, 1);
  std::ifstream in(dir / "out/summary.json");
  const auto products = nlohmann::json::parse(in);
  const auto& greedy = products["greedy"];
  EXPECT_EQ(products["exported_table"]["source"], "final");
  ASSERT_TRUE(BreaksNoRule(serial_policy)) << both;
  EXPECT_EQ(greedy["rule_violations"].get<long>(), 0);
  EXPECT_EQ(greedy["speed_violation_epochs"].get<int>(), 0);
  EXPECT_NEAR(greedy["objective_mean_kN2"].get<double>() * 1e6 / serial_policy.objective_mean_N2,
              1.0, 0.02);
}

}  // namespace
}  // namespace hhadp::dtest
