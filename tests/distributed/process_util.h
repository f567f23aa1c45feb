#pragma once
// Helpers of the distributed tests that run real `hhadp` processes (ChildProcess,
// tests/support/process.h): the fixture that bounds their waits and prints their logs on
// failure, unique run ids and DDS domains, the loopback transport arguments, test faults,
// reading the coordinator's summary and tables, and the sync-mode reference table
// computed in the test process.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "trainer/learning/learner.h"
#include "trainer/learning/table_io.h"
#include "trainer/learning/train_config.h"

#include "tests/support/process.h"
#include "tests/support/unique_ids.h"

namespace hhadp::dtest {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

inline const std::string kHhadp = std::string(HHADP_BINARY_DIR) + "/hhadp";
inline const std::string kCase1 = std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml";
inline const std::string kDdsDir = std::string(HHADP_SOURCE_DIR) + "/deploy/dds";

inline std::string UniqueRun(const std::string& tag) {
  return test::UniqueRunId("d", tag);
}

// Domains 120..229 (the transport tests use 20..219; a clash only costs discovery
// traffic, the run id partition keeps the data apart).
inline int UniqueDomain() {
  return test::UniqueDomainId(120, 110);
}

// The shipped loopback profiles: UDP only for Fast DDS (no /dev/shm segments left by
// the processes a test kills), the loopback config for Cyclone.
inline std::vector<std::string> DdsArgs(const std::string& vendor, const std::string& run,
                                        int domain) {
  std::vector<std::string> a = {"--dds",    vendor, "--domain", std::to_string(domain),
                                "--run-id", run};
  if (vendor == "fastdds") {
    a.insert(a.end(), {"--participant-profiles", kDdsDir + "/fastdds-loopback.xml",
                       "--participant-profile", "hhadp_loopback"});
  } else {
    a.insert(a.end(), {"--cyclone-config", "file://" + kDdsDir + "/cyclone-loopback.xml"});
  }
  return a;
}

// `argv` run with the test faults `faults` (common/fault_injection.h), e.g.
// "worker.hang_after_leases=5": HHADP_FAULT_INJECTION in its environment.
inline std::vector<std::string> WithFaults(const std::string& faults,
                                           const std::vector<std::string>& argv) {
  std::vector<std::string> a = {"/usr/bin/env", "HHADP_FAULT_INJECTION=" + faults};
  a.insert(a.end(), argv.begin(), argv.end());
  return a;
}

using test::ReadText;
using test::TempDir;
using test::WaitFor;
using Proc = ChildProcess;

// A test of real processes: a scratch directory for their logs and outputs (dir_), a
// budget of time that ends well before the CTest timeout (HHADP_TEST_TIMEOUT_S), and,
// when the test fails, the logs of every process it started (each *.log below dir_).
class ProcessTest : public ::testing::Test {
 protected:
  ProcessTest()
      : dir_(::testing::UnitTest::GetInstance()->current_test_info()->name()),
        end_(Clock::now() + std::chrono::seconds(HHADP_TEST_TIMEOUT_S) - kMargin) {}

  // The least of `at_most` and what is left of the budget: every wait takes it, so a
  // slow failure ends the test (with its logs) before CTest would kill it silently.
  std::chrono::milliseconds Left(std::chrono::milliseconds at_most) const {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end_ - Clock::now());
    return std::max(std::chrono::milliseconds(0), std::min(at_most, left));
  }
  // Left() in seconds, for the --timeout-s of a helper process.
  std::string LeftSeconds(std::chrono::milliseconds at_most) const {
    return std::to_string(Left(at_most).count() / 1000);
  }

  void TearDown() override {
    if (!HasFailure()) return;
    std::error_code ec;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir_.path(), ec)) {
      if (e.path().extension() != ".log") continue;
      std::string text = ReadText(e.path().string());
      if (text.size() > kLogTail) text = "[...]\n" + text.substr(text.size() - kLogTail);
      std::printf("---- %s ----\n%s\n", e.path().string().c_str(), text.c_str());
    }
  }

  TempDir dir_;

 private:
  // Time kept for stopping the processes and printing the logs.
  static constexpr std::chrono::seconds kMargin{45};
  static constexpr std::size_t kLogTail = 16000;  // characters of each log printed
  Clock::time_point end_;
};

inline nlohmann::json ReadSummary(const std::string& out_dir) {
  return nlohmann::json::parse(ReadText(out_dir + "/coordinator_summary.json"));
}

inline std::vector<CellEntry> ReadTable(const std::string& out_dir) {
  return ReadTableFile(out_dir + "/value_table.h5").entries;
}

// paths_applied recorded in the checkpoint header (0 when there is none yet).
inline std::uint64_t CheckpointPaths(const std::string& dir) {
  std::ifstream in(dir + "/checkpoint.bin", std::ios::binary);
  char magic[8];
  std::uint64_t len = 0;
  if (!in.read(magic, 8) || !in.read(reinterpret_cast<char*>(&len), sizeof len) || len > (1u << 30))
    return 0;
  std::string header(len, '\0');
  if (!in.read(header.data(), static_cast<std::streamsize>(len))) return 0;
  return nlohmann::json::parse(header).value("paths_applied", std::uint64_t{0});
}

// The table sync mode must produce: rounds of `round_paths` paths, each simulated on
// the table after the previous round, applied in path-id order. Computed here without
// any messaging, so a distributed run that loses, repeats or reorders a path differs.
inline std::vector<CellEntry> SyncReference(const Scenario& s, const TrainConfig& tc,
                                            std::uint64_t round_paths) {
  const LearningProblem problem(s, tc);
  ValueTable table(TableCells(problem, tc.learner.algorithm), tc.table);
  const std::uint64_t first = tc.learner.first_path_id;
  const std::uint64_t end = first + tc.learner.iterations;
  for (std::uint64_t r = first; r < end; r += round_paths) {
    std::vector<PathResult> round;
    for (std::uint64_t p = r; p < std::min(end, r + round_paths); ++p)
      round.push_back(SimulatePath(problem, table, p, tc.learner));
    for (const auto& res : round) ApplyObservations(table, res, tc.learner);
  }
  std::vector<CellEntry> cells;
  table.Visited(cells);
  return cells;
}

}  // namespace hhadp::dtest
