#include "report/gnuplot.h"

#include "common/child_process.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <sstream>

#include <fmt/format.h>

namespace hhadp::report {
namespace {

bool IsControl(char c) {
  const auto u = static_cast<unsigned char>(c);
  return u < 0x20 || u == 0x7f;
}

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
  // "./name": a script whose name starts with '-' is not taken for an option.
  const ProcessResult r = RunProcess({Gnuplot().executable, "-e", "term = " + GnuplotString(term),
                                      "./" + script.filename().string()},
                                     script.parent_path().string());
  if (r.exit_code != 0)
    throw std::runtime_error(fmt::format("gnuplot failed (exit {}) on {}: {}", r.exit_code,
                                         script.string(), FirstLines(r.output, 4)));
}

std::string GnuplotString(std::string_view text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\n')
      out += "'.\"\\n\".'";
    else if (c == '\'')
      out += "''";
    else
      out += IsControl(c) ? ' ' : c;
  }
  return out + "'";
}

std::string GnuplotComment(std::string_view text) {
  std::string out;
  for (char c : text) out += IsControl(c) ? ' ' : c;
  while (!out.empty() && (out.back() == '\\' || out.back() == ' ')) out.pop_back();
  return out;
}

}  // namespace hhadp::report
