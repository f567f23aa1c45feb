#pragma once
// Running gnuplot as a child process (common/child_process.h), output captured, exit
// code checked.
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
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

// Runs `gnuplot -e "term='<term>'" ./<script file>` in the script's directory; throws
// std::runtime_error with gnuplot's first lines of output when it fails.
void RunGnuplotScript(const std::string& script_path, const std::string& term);

// Every string of a script that comes from outside the program (titles, labels,
// method names, file names) goes through these two, so that gnuplot never runs any of
// it. gnuplot substitutes `command` output inside double-quoted strings and unquoted
// text, and @macros outside quotes; inside single quotes it substitutes nothing and
// processes no backslash escape ('' is the only escape: one quote).

// A gnuplot string expression whose value is `text`: single-quoted pieces with each '
// doubled, joined by ."\n". at each newline (a single-quoted string cannot hold one).
// Other control characters (tab, carriage return, NUL, ...) become spaces. The
// scripts also switch enhanced-text markup off, so the value is drawn as written.
std::string GnuplotString(std::string_view text);

// `text` for the rest of a '#' comment line: control characters become spaces, and
// trailing backslashes and blanks are dropped (a line ending in a backslash continues
// onto the next one, which would turn that command into comment too).
std::string GnuplotComment(std::string_view text);

}  // namespace hhadp::report
