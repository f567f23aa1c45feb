#include "common/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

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

ChildProcess::ChildProcess(std::vector<std::string> argv, std::string log_path)
    : ChildProcess(std::move(argv), Options{std::move(log_path)}) {}

ChildProcess::~ChildProcess() {
  if (running()) {
    ::kill(pid_, SIGCONT);
    ::kill(pid_, opt_.stop_signal);
    if (!WaitFor(std::chrono::milliseconds(static_cast<long>(opt_.grace_s * 1000)))) WaitOrKill({});
  }
  if (opt_.remove_log && !opt_.log_path.empty()) ::unlink(opt_.log_path.c_str());
}

void ChildProcess::Reaped(int status, const ::rusage& ru) {
  ended_ = true;
  exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  auto s = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
  };
  cpu_s_ = s(ru.ru_utime) + s(ru.ru_stime);
}

bool ChildProcess::running() {
  if (pid_ <= 0 || ended_) return false;
  int status = 0;
  ::rusage ru{};
  const pid_t r = ::wait4(pid_, &status, WNOHANG, &ru);
  if (r == pid_)
    Reaped(status, ru);
  else if (r < 0)
    ended_ = true;  // not our child any more (reaped elsewhere)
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
  ::kill(pid_, SIGCONT);
  ::kill(pid_, SIGKILL);
  int status = 0;
  ::rusage ru{};
  if (::wait4(pid_, &status, 0, &ru) == pid_) Reaped(status, ru);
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

namespace {

// Closes a file descriptor when it goes out of scope.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::string ReadAll(int fd) {
  std::string out;
  char buf[4096];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) {
      out.append(buf, static_cast<size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      return out;
    }
  }
}

}  // namespace

std::optional<std::string> FindOnPath(const std::string& name) {
  if (name.find('/') != std::string::npos)
    return ::access(name.c_str(), X_OK) == 0 ? std::optional(name) : std::nullopt;
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "/usr/local/bin:/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0 && !std::filesystem::is_directory(candidate))
      return candidate;
  }
  return std::nullopt;
}

ProcessResult RunProcess(const std::vector<std::string>& argv, const std::string& cwd) {
  if (argv.empty()) throw std::logic_error("RunProcess: empty argv");
  int pipe_fds[2];
  if (::pipe2(pipe_fds, O_CLOEXEC) != 0)
    throw std::runtime_error(fmt::format("pipe: {}", std::strerror(errno)));
  Fd read_end{pipe_fds[0]}, write_end{pipe_fds[1]};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, write_end.fd, 1);
  posix_spawn_file_actions_adddup2(&actions, write_end.fd, 2);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0)
    throw std::runtime_error(fmt::format("cannot start {}: {}", argv[0], std::strerror(rc)));
  ::close(write_end.fd);
  write_end.fd = -1;
  ProcessResult result;
  result.output = ReadAll(read_end.fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

}  // namespace hhadp
