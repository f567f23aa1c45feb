#pragma once
// A child process started with posix_spawn (no shell: arguments are passed as they
// are), its output optionally in a log file, reaped when it ends. The one spawner of
// the project: `train --workers N` supervises its workers with it, and the tests and
// benchmarks start `hhadp` processes with it.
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
  };
  // argv[0] is the program's path. Throws std::runtime_error if it cannot start.
  explicit ChildProcess(std::vector<std::string> argv) : ChildProcess(std::move(argv), Options{}) {}
  ChildProcess(std::vector<std::string> argv, Options options);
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
  // What the child wrote to its log (empty without one).
  std::string log() const;
  const std::string& log_path() const { return opt_.log_path; }

 private:
  Options opt_;
  pid_t pid_ = -1;
  bool ended_ = false;
  int exit_code_ = -1;
};

}  // namespace hhadp
