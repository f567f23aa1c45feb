#include "common/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace hhadp {

ChildProcess::ChildProcess(std::vector<std::string> argv, Options options)
    : opt_(std::move(options)) {
  if (argv.empty()) throw std::runtime_error("ChildProcess: no program");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!opt_.log_path.empty()) {
    const int flags = O_WRONLY | O_CREAT | (opt_.append_log ? O_APPEND : O_TRUNC);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, opt_.log_path.c_str(), flags, 0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  }
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  const int rc = posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  }
}

ChildProcess::~ChildProcess() {
  if (!running()) return;
  ::kill(pid_, SIGCONT);
  ::kill(pid_, opt_.stop_signal);
  if (!WaitFor(std::chrono::milliseconds(static_cast<long>(opt_.grace_s * 1000)))) WaitOrKill({});
}

bool ChildProcess::running() {
  if (pid_ <= 0 || ended_) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    ended_ = true;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  } else if (r < 0) {
    ended_ = true;  // not our child any more (reaped elsewhere)
  }
  return !ended_;
}

std::optional<int> ChildProcess::exit_code() {
  if (running() || pid_ <= 0) return std::nullopt;
  return exit_code_;
}

std::optional<int> ChildProcess::WaitFor(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (running()) {
    if (std::chrono::steady_clock::now() >= end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return exit_code();
}

int ChildProcess::WaitOrKill(std::chrono::milliseconds timeout) {
  if (const auto code = WaitFor(timeout)) return *code;
  ::kill(pid_, SIGKILL);
  int status = 0;
  ::waitpid(pid_, &status, 0);
  ended_ = true;
  exit_code_ = -1;
  return -1;
}

void ChildProcess::Signal(int sig) {
  if (running()) ::kill(pid_, sig);
}

std::string ChildProcess::log() const {
  if (opt_.log_path.empty()) return {};
  std::ifstream in(opt_.log_path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace hhadp
