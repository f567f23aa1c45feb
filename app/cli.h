#pragma once
// Shared pieces of the `hhadp` command line: exit codes, common options, the
// registry each subcommand file adds itself to.
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace hhadp::cli {

// Documented exit codes (README, `hhadp --help`).
inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntime = 1;
inline constexpr int kExitInput = 2;

struct GlobalOptions {
  bool quiet = false;
  std::string log_level = "info";
  bool dry_run = false;
};

// A subcommand: `setup` adds it to the app and returns the function to run.
using RunFn = std::function<int()>;
using SetupFn = std::function<RunFn(CLI::App& app, GlobalOptions& global)>;

// Each cmd_*.cpp defines one of these.
RunFn SetupSimulate(CLI::App& app, GlobalOptions& g);
RunFn SetupSteep(CLI::App& app, GlobalOptions& g);
RunFn SetupPlot(CLI::App& app, GlobalOptions& g);      // cmd_plot.cpp
RunFn SetupReport(CLI::App& app, GlobalOptions& g);    // cmd_report.cpp
RunFn SetupEvaluate(CLI::App& app, GlobalOptions& g);  // cmd_evaluate.cpp
RunFn SetupTrain(CLI::App& app, GlobalOptions& g);     // cmd_train.cpp
RunFn SetupExport(CLI::App& app, GlobalOptions& g);
RunFn SetupDrive(CLI::App& app, GlobalOptions& g);        // cmd_drive.cpp
RunFn SetupCoordinator(CLI::App& app, GlobalOptions& g);  // cmd_distributed.cpp
RunFn SetupWorker(CLI::App& app, GlobalOptions& g);  // cmd_distributed.cpp    // cmd_export.cpp

}  // namespace hhadp::cli
