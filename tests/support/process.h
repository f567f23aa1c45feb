#pragma once
// What tests need around child processes (common/child_process.h, the project's one
// spawner): scratch directories and log paths, reading a file, waiting for a condition.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>

#include "common/child_process.h"
#include "tests/support/unique_ids.h"

namespace hhadp::test {

using namespace std::chrono_literals;

inline bool WaitFor(const std::function<bool()>& cond, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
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

// A scratch directory per test, removed at the end unless HHADP_KEEP_TEST_DIRS is set.
class TempDir {
 public:
  explicit TempDir(const std::string& tag)
      : path_(std::filesystem::temp_directory_path() / UniqueRunId("t", tag)) {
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

// Options of a helper process whose output goes to a scratch log removed at the end;
// SIGINT first (DDS processes and fast-discovery-server shut down cleanly on it).
inline ChildProcess::Options ScratchLog(const std::string& tag) {
  ChildProcess::Options o;
  o.log_path =
      (std::filesystem::temp_directory_path() / (UniqueRunId("log", tag) + ".out")).string();
  o.remove_log = true;
  o.stop_signal = SIGINT;
  o.grace_s = 3.0;
  return o;
}

}  // namespace hhadp::test
