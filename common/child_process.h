#pragma once
// A child process started with posix_spawn (no shell: arguments are passed as they
// are), its output optionally in a log file, reaped when it ends. The one spawner of
// the project: `train --workers N` supervises its workers with it, and the tests and
// benchmarks start `hhadp` processes with it.
#include <sys/resource.h>
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace hhadp {

class ChildProcess {
 public:
  struct Options {
    // stdout and stderr both go here (created or truncated); empty: inherited.
    std::string log_path;
    bool append_log = false;  // keep what the file already holds
    // Signal the destructor sends first, then SIGKILL if the child outlives grace_s.
    int stop_signal = 15;  // SIGTERM
    double grace_s = 5.0;
    bool remove_log = false;  // delete the log file in the destructor (scratch logs)
  };
  // argv[0] is the program's path. Throws std::runtime_error if it cannot start.
  explicit ChildProcess(std::vector<std::string> argv) : ChildProcess(std::move(argv), Options{}) {}
  ChildProcess(std::vector<std::string> argv, Options options);
  // Output to `log_path`, the other options as default.
  ChildProcess(std::vector<std::string> argv, std::string log_path);
  // Ends the child if it still runs (SIGCONT, stop_signal, then SIGKILL) and reaps it.
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // Reaps the child if it has ended. False once it has.
  bool running();
  // Its exit code once ended: the status it exited with, or 128 + the signal that ended it.
  std::optional<int> exit_code();
  // Waits up to `timeout` for the child to end; its exit code, or nothing if it runs on.
  std::optional<int> WaitFor(std::chrono::milliseconds timeout);
  // Waits up to `timeout`; kills it (SIGKILL) if it is still running then. Exit code or -1.
  int WaitOrKill(std::chrono::milliseconds timeout);
  void Signal(int sig);
  // CPU time (user + system, every thread) of the child once it has ended, in seconds.
  double cpu_s() const { return cpu_s_; }
  // What the child wrote to its log (empty without one).
  std::string log() const;
  const std::string& log_path() const { return opt_.log_path; }

 private:
  Options opt_;
  pid_t pid_ = -1;
  bool ended_ = false;
  int exit_code_ = -1;
  double cpu_s_ = 0.0;
  void Reaped(int status, const ::rusage& usage);
};

struct ProcessResult {
  int exit_code = -1;  // 128 + signal number when killed by a signal
  std::string output;  // stdout and stderr, interleaved
};

// Runs argv[0] (looked up on PATH) in `cwd` (empty: the current directory) with stdin
// from /dev/null, captures its output and waits. Throws std::runtime_error if it
// cannot start.
ProcessResult RunProcess(const std::vector<std::string>& argv, const std::string& cwd = "");

// The full path of an executable found on PATH, or nullopt.
std::optional<std::string> FindOnPath(const std::string& name);

}  // namespace hhadp
