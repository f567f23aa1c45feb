#pragma once
// Running gnuplot as a child process (common/child_process.h), output captured, exit
// code checked.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/child_process.h"

namespace hhadp::report {

// gnuplot is not installed (or HHADP_GNUPLOT points nowhere): a runtime failure
// of the environment, not bad input. what() says how to install it.
class GnuplotMissing : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using hhadp::FindOnPath;
using hhadp::ProcessResult;
using hhadp::RunProcess;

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
