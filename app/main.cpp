// hhadp: learn and evaluate air-brake policies for heavy-haul trains on long descents.
#include <cstdio>
#include <iostream>
#include <map>

#include "app/cli.h"
#include "common/error.h"
#include "common/version.h"

namespace {

int Main(int argc, char** argv) {
  using namespace hhadp::cli;
  CLI::App app{
      "hhadp: approximate dynamic programming for heavy-haul train braking on long "
      "descents (Wang, Tang & He 2017, and beyond)",
      "hhadp"};
  app.set_version_flag("--version", std::string("hhadp ") + hhadp::kVersion);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 done, 1 runtime failure, 2 bad input or usage.\n"
      "Example: hhadp simulate --scenario scenarios/case1.toml --rule lcs --out traj.csv");
  GlobalOptions global;
  app.add_flag("-q,--quiet", global.quiet, "Print only errors and the final summary");
  app.add_option("--log-level", global.log_level, "trace|debug|info|warn|error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  std::map<CLI::App*, RunFn> runs;
  for (auto setup : {SetupSimulate, SetupSteep, SetupPlot, SetupReport, SetupEvaluate, SetupTrain,
                     SetupDrive, SetupExport, SetupCoordinator, SetupWorker}) {
    CLI::App* before = nullptr;
    RunFn run = setup(app, global);
    before = app.get_subcommands({}).back();
    runs[before] = std::move(run);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "hhadp: " << e.what() << " (see hhadp --help)\n";
    return kExitInput;
  }
  for (auto& [sub, run] : runs)
    if (sub->parsed()) return run();
  return kExitInput;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Main(argc, argv);
  } catch (const hhadp::InputError& e) {
    std::cerr << "hhadp: error: " << e.what() << "\n";
    return hhadp::cli::kExitInput;
  } catch (const std::exception& e) {
    std::cerr << "hhadp: failure: " << e.what() << "\n";
    return hhadp::cli::kExitRuntime;
  }
}
