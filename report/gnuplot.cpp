#include "report/gnuplot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <sstream>

#include <fmt/format.h>

extern char** environ;

namespace hhadp::report {
namespace {

// Closes a file descriptor when it goes out of scope.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::string FirstLines(const std::string& text, int max_lines) {
  std::istringstream in(text);
  std::string line, out;
  for (int i = 0; i < max_lines && std::getline(in, line);) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (!out.empty()) out += " | ";
    out += line;
    ++i;
  }
  return out;
}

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

GnuplotInfo Probe() {
  GnuplotInfo info;
  if (const char* env = std::getenv("HHADP_GNUPLOT"); env && *env) {
    if (::access(env, X_OK) != 0)
      throw GnuplotMissing(fmt::format("HHADP_GNUPLOT={}: not an executable", env));
    info.executable = env;
  } else if (auto found = FindOnPath("gnuplot")) {
    info.executable = *found;
  } else {
    throw GnuplotMissing(
        "gnuplot not found on PATH: install it (apt-get install gnuplot-nox) or set "
        "HHADP_GNUPLOT=/path/to/gnuplot");
  }
  auto has = [&](const char* term) {
    return RunProcess({info.executable, "-e", fmt::format("set terminal {}", term)}).exit_code == 0;
  };
  info.pngcairo = has("pngcairo");
  info.svg = has("svg");
  if (!info.pngcairo && !has("png"))
    throw GnuplotMissing(
        fmt::format("{}: has neither the pngcairo nor the png terminal", info.executable));
  return info;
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

const GnuplotInfo& Gnuplot() {
  static std::mutex mutex;
  static std::optional<GnuplotInfo> info;
  std::lock_guard lock(mutex);
  if (!info) info = Probe();
  return *info;
}

bool GnuplotAvailable() {
  try {
    Gnuplot();
    return true;
  } catch (const GnuplotMissing&) {
    return false;
  }
}

void RunGnuplotScript(const std::string& script_path, const std::string& term) {
  const std::filesystem::path script = std::filesystem::absolute(script_path);
  const ProcessResult r = RunProcess(
      {Gnuplot().executable, "-e", fmt::format("term='{}'", term), script.filename().string()},
      script.parent_path().string());
  if (r.exit_code != 0)
    throw std::runtime_error(fmt::format("gnuplot failed (exit {}) on {}: {}", r.exit_code,
                                         script.string(), FirstLines(r.output, 4)));
}

}  // namespace hhadp::report
