// hhadp: learn and evaluate air-brake policies for heavy-haul trains on long descents.
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "app/cli.h"
#include "common/error.h"
#include "common/progress.h"
#include "common/version.h"

namespace {

using namespace hhadp::cli;

// One line for a usage error: the subcommand, what was wrong, where help is.
// CLI11 checks required options before leftover arguments, so an unknown flag is
// looked for first: "--scenario is required" would hide the typo the user made.
std::string UsageError(const CLI::App& app, const CLI::ParseError& e) {
  const std::vector<CLI::App*> parsed = app.get_subcommands();
  const CLI::App* sub = parsed.empty() ? nullptr : parsed.front();
  const std::string where = sub ? "hhadp " + sub->get_name() : "hhadp";
  const std::vector<std::string> extras = app.remaining(true);
  std::string what;
  if (!extras.empty()) {
    const std::string& x = extras.front();
    if (x.size() > 1 && x[0] == '-' && !(x[1] >= '0' && x[1] <= '9')) {
      what = fmt::format("unknown option {}", x);
    } else if (sub == nullptr) {
      std::vector<std::string> names;
      for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; }))
        names.push_back(s->get_name());
      what = fmt::format("unknown subcommand '{}': one of {}", x, fmt::join(names, ", "));
    } else {
      what = fmt::format("unexpected argument '{}'", x);
    }
    if (extras.size() > 1) what += fmt::format(" and {} more", extras.size() - 1);
  } else {
    what = e.what();
  }
  return fmt::format("{}: {} (see {} --help)", where, what, where);
}

int Main(int argc, char** argv) {
  CLI::App app{
      "hhadp: approximate dynamic programming for heavy-haul train braking on long "
      "descents (Wang, Tang & He 2017, and beyond)",
      "hhadp"};
  app.set_version_flag("--version", std::string("hhadp ") + hhadp::kVersion);
  app.require_subcommand(1);
  // --quiet and --log-level also work after the subcommand (hhadp train ... --quiet).
  app.fallthrough();
  app.footer(
      "Every subcommand has --help with an example, and --dry-run: print the resolved\n"
      "configuration and exit, no work done.\n"
      "Settings: defaults < files (--scenario, --config) < flags.\n"
      "Progress goes to stderr: a live line on a terminal, plain lines otherwise\n"
      "(--log-format json: one JSON object per line).\n"
      "Exit codes: 0 done, 1 runtime failure, 2 bad input or usage.\n"
      "Example: hhadp simulate --scenario scenarios/case1.toml --rule lcs --out traj.csv");
  GlobalOptions global;
  app.add_flag("-q,--quiet", global.quiet,
               "Print only warnings, errors and the results (no progress)");
  app.add_option("--log-level", global.log_level, "Log level on stderr (default info)")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  app.add_option("--log-format", global.log_format,
                 "text: messages and a live progress line on a terminal (plain lines "
                 "otherwise); json: every log and progress line is one JSON object on stderr")
      ->check(CLI::IsMember(hhadp::EnumNameList<hhadp::LogFormat>()));
  std::map<CLI::App*, RunFn> runs;
  for (auto setup : {SetupSimulate, SetupSteep, SetupPlot, SetupReport, SetupEvaluate, SetupTune,
                     SetupTrain, SetupDrive, SetupExport, SetupDp, SetupCoordinator, SetupWorker}) {
    RunFn run = setup(app, global);
    runs[app.get_subcommands({}).back()] = std::move(run);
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
    std::cerr << UsageError(app, e) << "\n";
    return kExitInput;
  }
  hhadp::logging::Configure(global.log_level, global.quiet,
                            *hhadp::FromString<hhadp::LogFormat>(global.log_format));
  if (hhadp::logging::DebugEnabled()) {
    std::vector<std::string> args(argv + 1, argv + argc);
    hhadp::logging::Debug(fmt::format("hhadp {}: {}", hhadp::kVersion, fmt::join(args, " ")));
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
