#pragma once
// Shared pieces of the `hhadp` command line: exit codes, common options, the
// registry each subcommand file adds itself to. Conventions (docs/FORMATS.md
// "Command line"): every subcommand has an example in --help and --dry-run (print
// the resolved configuration, exit 0, do no work); defaults < files < flags.
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "common/progress.h"

namespace hhadp::cli {

// Documented exit codes (README, `hhadp --help`, docs/FORMATS.md).
inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntime = 1;
inline constexpr int kExitInput = 2;

struct GlobalOptions {
  bool quiet = false;
  std::string log_level = "info";
  std::string log_format = "text";
  bool dry_run = false;
};

// A subcommand: `setup` adds it to the app and returns the function to run.
using RunFn = std::function<int()>;
using SetupFn = std::function<RunFn(CLI::App& app, GlobalOptions& global)>;

// Each cmd_*.cpp defines one of these.
RunFn SetupSimulate(CLI::App& app, GlobalOptions& g);     // cmd_simulate.cpp
RunFn SetupSteep(CLI::App& app, GlobalOptions& g);        // cmd_steep.cpp
RunFn SetupPlot(CLI::App& app, GlobalOptions& g);         // cmd_plot.cpp
RunFn SetupReport(CLI::App& app, GlobalOptions& g);       // cmd_report.cpp
RunFn SetupEvaluate(CLI::App& app, GlobalOptions& g);     // cmd_evaluate.cpp
RunFn SetupTune(CLI::App& app, GlobalOptions& g);         // cmd_tune.cpp
RunFn SetupTrain(CLI::App& app, GlobalOptions& g);        // cmd_train.cpp
RunFn SetupExport(CLI::App& app, GlobalOptions& g);       // cmd_export.cpp
RunFn SetupDrive(CLI::App& app, GlobalOptions& g);        // cmd_drive.cpp
RunFn SetupDp(CLI::App& app, GlobalOptions& g);           // cmd_dp.cpp
RunFn SetupCoordinator(CLI::App& app, GlobalOptions& g);  // cmd_distributed.cpp
RunFn SetupWorker(CLI::App& app, GlobalOptions& g);       // cmd_distributed.cpp

// The `--dry-run` flag of a subcommand, bound to g.dry_run.
inline CLI::Option* AddDryRunFlag(CLI::App* sub, GlobalOptions& g, const std::string& what) {
  return sub->add_flag("--dry-run", g.dry_run, "Print " + what + " and exit (no work done)");
}

// Progress options that follow --quiet and --log-level (live line on a terminal,
// plain lines every `plain_interval_s` otherwise), for train, evaluate, the DP and
// the coordinator:  Progress p(ProgressFor(g, "train", iterations));
inline ProgressOptions ProgressFor(const GlobalOptions& g, std::string label, long total,
                                   double plain_interval_s = 10.0) {
  ProgressOptions o;
  o.label = std::move(label);
  o.total = total;
  o.quiet = g.quiet;
  o.log_level = g.log_level;
  o.plain_interval_s = plain_interval_s;
  return o;
}

}  // namespace hhadp::cli
