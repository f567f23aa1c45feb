#pragma once
// Running gnuplot (and other helper programs) as child processes: posix_spawn,
// output captured, exit code checked.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace hhadp::report {

// gnuplot is not installed (or HHADP_GNUPLOT points nowhere): a runtime failure
// of the environment, not bad input. what() says how to install it.
class GnuplotMissing : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ProcessResult {
  int exit_code = -1;  // 128 + signal number when killed by a signal
  std::string output;  // stdout and stderr, interleaved
};

// Runs argv[0] (looked up on PATH) in `cwd` (empty: the current directory) with
// stdin from /dev/null and waits. Throws std::runtime_error if it cannot start.
ProcessResult RunProcess(const std::vector<std::string>& argv, const std::string& cwd = "");

// The full path of an executable found on PATH, or nullopt.
std::optional<std::string> FindOnPath(const std::string& name);

struct GnuplotInfo {
  std::string executable;
  bool pngcairo = false;  // anti-aliased PNG; else the libgd "png" terminal
  bool svg = false;
};

// $HHADP_GNUPLOT if set, else gnuplot on PATH, and the terminals it has. Probed once
// per process. Throws GnuplotMissing.
const GnuplotInfo& Gnuplot();
bool GnuplotAvailable();

// Runs `gnuplot -e 'term="<term>"' <script>` in the script's directory; throws
// std::runtime_error with gnuplot's first lines of output when it fails.
void RunGnuplotScript(const std::string& script_path, const std::string& term);

}  // namespace hhadp::report
