#pragma once
// Helpers of the distributed tests that run real `hhadp` processes: a child
// process with its output in a log file, unique run ids and DDS domains, the
// loopback transport arguments, reading the coordinator's summary and tables,
// and the sync-mode reference table computed in the test process.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "trainer/learner.h"
#include "trainer/table_io.h"
#include "trainer/train_config.h"

extern char** environ;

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

inline bool WaitFor(const std::function<bool()>& cond, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return cond();
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A child process; stdout and stderr go to `log_path`. The destructor ends it
// (SIGCONT in case it was stopped, then SIGTERM, then SIGKILL).
class Proc {
 public:
  Proc(std::vector<std::string> argv, std::string log_path) : log_(std::move(log_path)) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Proc() {
    if (!running()) return;
    ::kill(pid_, SIGCONT);
    ::kill(pid_, SIGTERM);
    WaitFor([&] { return !running(); }, 5000ms);
    if (running()) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;

  pid_t pid() const { return pid_; }
  bool running() {
    if (pid_ <= 0 || exited_) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    return !exited_;
  }
  void Signal(int sig) {
    if (running()) ::kill(pid_, sig);
  }
  // Exit code, or -1 when still running at the timeout (it is then killed).
  int Wait(std::chrono::milliseconds timeout) {
    WaitFor([&] { return !running(); }, timeout);
    if (running()) {
      ::kill(pid_, SIGCONT);
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
      exited_ = true;
      return -1;
    }
    return exit_code_;
  }
  // True once the main thread is on a CPU (simulating a path rather than waiting
  // for messages): a signal sent now lands mid-path with high probability.
  bool MainThreadRunning() const {
    const std::string stat = ReadText("/proc/" + std::to_string(pid_) + "/stat");
    const auto close = stat.rfind(')');
    return close != std::string::npos && close + 2 < stat.size() && stat[close + 2] == 'R';
  }
  std::string log() const { return ReadText(log_); }

 private:
  std::string log_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int exit_code_ = -1;
};

// A scratch directory per test, removed at the end unless HHADP_KEEP_TEST_DIRS is set.
class TempDir {
 public:
  explicit TempDir(const std::string& tag)
      : path_(std::filesystem::temp_directory_path() / UniqueRun(tag)) {
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    if (std::getenv("HHADP_KEEP_TEST_DIRS")) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline nlohmann::json ReadSummary(const std::string& out_dir) {
  return nlohmann::json::parse(ReadText(out_dir + "/coordinator_summary.json"));
}

inline std::vector<CellEntry> ReadTable(const std::string& out_dir) {
  return ReadTableFile(out_dir + "/value_table.h5").entries;
}

// The table sync mode must produce: rounds of `round_paths` paths, each simulated on
// the table after the previous round, applied in path-id order. Computed here without
// any messaging, so a distributed run that loses, repeats or reorders a path differs.
inline std::vector<CellEntry> SyncReference(const Scenario& s, const TrainConfig& tc,
                                            std::uint64_t round_paths) {
  LearningProblem problem(s, tc.aggregation);
  problem.set_disturbance_levels(tc.disturbance_levels);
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
