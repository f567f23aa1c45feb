// Runs the built `hhadp` binary: the CLI conventions of docs/FORMATS.md "Command
// line" for every subcommand (--help with an example, --dry-run, one-line usage
// errors with exit 2, --quiet and --log-level), and an evaluate + report run.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "report/csv_table.h"
#include "report/gnuplot.h"
#include "trainer/policies/convergence.h"

namespace hhadp::report {
namespace {

namespace fs = std::filesystem;

const std::string kHhadp = std::string(HHADP_BINARY_DIR) + "/hhadp";
const std::string kScenarios = std::string(HHADP_SOURCE_DIR) + "/scenarios/";

ProcessResult Hhadp(std::vector<std::string> args) {
  args.insert(args.begin(), kHhadp);
  return RunProcess(args);
}

long Lines(const std::string& s) {
  long n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

fs::path Temp(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("hhadp_cli_" + name);
  fs::remove_all(p);
  return p;
}

TEST(Cli, VersionIsZero) {
  const auto r = Hhadp({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("hhadp "), std::string::npos);
}

TEST(Cli, UnknownSubcommandIsOneLineAndExit2) {
  const auto r = Hhadp({"frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.output), 1) << r.output;
}

TEST(Cli, UnknownFlagIsOneLineAndExit2) {
  const auto r =
      Hhadp({"plot", "--kind", "trajectory", "--in", kScenarios + "case1.toml", "--no-such-flag"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find("--no-such-flag"), std::string::npos) << r.output;
}

TEST(Cli, BadScenarioNamesTheKey) {
  const fs::path bad = Temp("bad.toml");
  std::ifstream in(kScenarios + "case2.toml");
  std::ostringstream text;
  text << in.rdbuf();
  std::ofstream(bad) << std::regex_replace(text.str(), std::regex("wagon_mass_kg = [0-9.]+"),
                                           "wagon_mass_kg = -100000.0");
  const auto r = Hhadp(
      {"evaluate", "--scenario", bad.string(), "--runs", "2", "--out", Temp("bad_out").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find("train.wagon_mass_kg"), std::string::npos) << r.output;
  fs::remove(bad);
}

TEST(Cli, EvaluateUnknownPolicyAndModelAreInputErrors) {
  const auto unknown = Hhadp({"evaluate", "--scenario", kScenarios + "case1.toml", "--policies",
                              "lcs,nope", "--out", Temp("e1").string()});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_EQ(Lines(unknown.output), 1) << unknown.output;
  EXPECT_NE(unknown.output.find("unknown policy 'nope'"), std::string::npos);
  const auto model = Hhadp({"evaluate", "--scenario", kScenarios + "case1.toml", "--model", "rigid",
                            "--runs", "1", "--out", Temp("e2").string()});
  EXPECT_EQ(model.exit_code, 2);
  EXPECT_EQ(Lines(model.output), 1) << model.output;
}

const std::vector<std::string> kSubcommands = {"simulate", "steep",       "plot",  "report",
                                               "evaluate", "train",       "drive", "export",
                                               "dp",       "coordinator", "worker"};

bool Has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Every file under `dir` (relative paths), to check that a dry run wrote nothing.
std::set<std::string> Listing(const fs::path& dir) {
  std::set<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    files.insert(fs::relative(e.path(), dir).string());
  return files;
}

TEST(Cli, TopLevelHelpStatesTheConventions) {
  const auto r = Hhadp({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_TRUE(Has(r.output, "Exit codes: 0 done, 1 runtime failure, 2 bad input or usage"))
      << r.output;
  EXPECT_TRUE(Has(r.output, "--dry-run"));
  EXPECT_TRUE(Has(r.output, "--log-level"));
  EXPECT_TRUE(Has(r.output, "--quiet"));
  EXPECT_TRUE(Has(r.output, "Example"));
  for (const auto& sub : kSubcommands) EXPECT_TRUE(Has(r.output, sub)) << sub;
}

TEST(Cli, HelpOfEverySubcommandHasAnExample) {
  for (const auto& sub : kSubcommands) {
    const auto r = Hhadp({sub, "--help"});
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_TRUE(Has(r.output, "Example")) << sub << ":\n" << r.output;
    EXPECT_TRUE(Has(r.output, "hhadp " + sub)) << r.output;
  }
}

// Before CLI11's "--scenario is required": the typo is what the user needs to see.
TEST(Cli, UnknownFlagOfEverySubcommandIsOneLineAndExit2) {
  for (const auto& sub : kSubcommands) {
    const auto r = Hhadp({sub, "--no-such-flag"});
    EXPECT_EQ(r.exit_code, 2) << sub;
    EXPECT_EQ(Lines(r.output), 1) << r.output;
    EXPECT_TRUE(Has(r.output, "unknown option --no-such-flag")) << r.output;
    EXPECT_TRUE(Has(r.output, "hhadp " + sub + " --help")) << r.output;
  }
}

TEST(Cli, UnknownSubcommandIsNamed) {
  const auto r = Hhadp({"frobnicate", "--scenario", "x"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.output), 1) << r.output;
  EXPECT_TRUE(Has(r.output, "unknown subcommand 'frobnicate'")) << r.output;
}

TEST(Cli, BadOptionValuesAndFilesAreOneLineExit2) {
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"steep", "--scenario", "/no/such/file.toml"},
           {"evaluate", "--scenario", kScenarios + "case1.toml", "--runs", "many", "--out", "x"},
           {"--log-level", "loud", "steep", "--scenario", kScenarios + "case1.toml"},
           {"simulate", "--scenario", kScenarios + "case1.toml", "--rule", "lcs", "stray"},
           {"plot", "--kind", "pie", "--in", kScenarios + "case1.toml"}}) {
    const auto r = Hhadp(args);
    EXPECT_EQ(r.exit_code, 2) << args[0];
    EXPECT_EQ(Lines(r.output), 1) << r.output;
  }
}

// A trip and a small table, then every --dry-run: exit 0, the resolved configuration
// on stdout, no file written anywhere under the directory.
TEST(Cli, DryRunOfEverySubcommandExitsZeroAndDoesNoWork) {
  const fs::path dir = Temp("dry");
  fs::create_directories(dir);
  const std::string case1 = kScenarios + "case1.toml";
  const std::string traj = (dir / "trajectory.csv").string();
  ASSERT_EQ(
      Hhadp({"--quiet", "simulate", "--scenario", case1, "--rule", "lcs", "--out", traj}).exit_code,
      0);
  const auto trained =
      Hhadp({"--quiet", "train", "--scenario", case1, "--workers", "0", "--iterations", "20",
             "--no-plots", "--out", (dir / "table").string()});
  ASSERT_EQ(trained.exit_code, 0) << trained.output;
  const std::set<std::string> before = Listing(dir);
  const std::map<std::string, std::pair<std::vector<std::string>, std::string>> runs = {
      {"simulate",
       {{"--scenario", case1, "--rule", "lcs", "--out", (dir / "new.csv").string()}, "[train]"}},
      {"steep", {{"--scenario", case1}, "[train]"}},
      {"plot",
       {{"--kind", "trajectory", "--in", traj, "--scenario", case1, "--out",
         (dir / "plots").string()},
        "trajectory.png"}},
      {"report", {{dir.string()}, "report.html"}},
      {"evaluate",
       {{"--scenario", case1, "--runs", "2", "--out", (dir / "eval").string()}, "runs.csv"}},
      {"train", {{"--scenario", case1, "--out", (dir / "train2").string()}, "learner"}},
      {"drive",
       {{"--policy", (dir / "table").string(), "--scenario", case1, "--out",
         (dir / "drive").string()},
        "trajectory.csv"}},
      {"export",
       {{"--table", (dir / "table" / "value_table.h5").string(), "--out", (dir / "t.csv").string()},
        "\"csv\""}},
      {"dp",
       {{"--scenario", kScenarios + "small/small.toml", "--config",
         kScenarios + "small/small.train.toml", "--adp-iterations", "100", "--out",
         (dir / "dp").string()},
        "\"command\": \"dp\""}},
      // Not there yet (app/cmd_distributed.cpp): checked as soon as --help lists it.
      {"coordinator", {{"--scenario", case1, "--out", (dir / "coord").string()}, "scenario"}},
      {"worker", {{}, "worker"}},
  };
  for (const auto& sub : kSubcommands) {
    ASSERT_TRUE(runs.count(sub)) << sub;
    const bool listed = Has(Hhadp({sub, "--help"}).output, "--dry-run");
    if (!listed && (sub == "coordinator" || sub == "worker")) {
      std::cout << "[  NOTE    ] hhadp " << sub << " has no --dry-run yet\n";
      continue;
    }
    EXPECT_TRUE(listed) << sub << " --help does not list --dry-run";
    std::vector<std::string> args = {sub};
    const auto& [extra, expected] = runs.at(sub);
    args.insert(args.end(), extra.begin(), extra.end());
    args.push_back("--dry-run");
    const auto r = Hhadp(args);
    EXPECT_EQ(r.exit_code, 0) << sub << ":\n" << r.output;
    EXPECT_TRUE(Has(r.output, expected)) << sub << ":\n" << r.output;
    EXPECT_EQ(Listing(dir), before) << "hhadp " << sub << " --dry-run wrote files";
  }
  fs::remove_all(dir);
}

// The exact DP oracle from the command line: ADP on the aggregated MDP within 1 % of it.
TEST(Cli, DpComparesAdpWithTheOptimum) {
  const fs::path out = Temp("dp");
  const auto r = Hhadp({"--quiet", "dp", "--scenario", kScenarios + "small/small.toml", "--config",
                        kScenarios + "small/small.train.toml", "--adp-iterations", "4000", "--out",
                        out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "optimal V_0(S_0)")) << r.output;
  std::ifstream in(out / "dp_summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_GT(j.at("states").get<int>(), 1000);
  EXPECT_LT(std::abs(j.at("adp").at("greedy_gap").get<double>()), 0.01);
  // A training file without the epoch axis is refused with one line, exit 2.
  const auto bad = Hhadp({"dp", "--scenario", kScenarios + "small/small.toml", "--config",
                          kScenarios + "train/case1.train.toml"});
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_EQ(Lines(bad.output), 1) << bad.output;
  fs::remove_all(out);
}

// A dry run checks its inputs: what would fail in the run fails in the dry run.
TEST(Cli, DryRunRejectsBadInputWithExit2) {
  const std::string case1 = kScenarios + "case1.toml";
  const fs::path out = Temp("dry_bad");
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"evaluate", "--scenario", case1, "--policies", "lcs,nope", "--out", out.string()},
           {"drive", "--policy", out.string(), "--scenario", case1},
           {"plot", "--kind", "trajectory", "--in", case1},
           {"report", kScenarios},
           {"export", "--table", case1, "--out", "t.csv"}}) {
    std::vector<std::string> a = args;
    a.push_back("--dry-run");
    const auto r = Hhadp(a);
    EXPECT_EQ(r.exit_code, 2) << args[0] << ": " << r.output;
    EXPECT_EQ(Lines(r.output), 1) << r.output;
  }
  EXPECT_FALSE(fs::exists(out));
}

// `drive --controller rollout`: the table improved online by rollouts on the model it
// drives; on a calm trip of that model, where the table keeps the rollout's speed
// margin, it costs no more than the table's own drive. A scenario with a disturbance is
// refused with one line, exit 2, and so is a full-model rollout on the group model.
TEST(Cli, DriveWithARolloutControllerCostsNoMoreThanTheTable) {
  const std::string case1 = kScenarios + "case1.toml";
  const fs::path dir = Temp("drive_rollout");
  const std::string table_dir = (dir / "t").string();
  const auto trained = Hhadp({"--quiet", "train", "--scenario", case1, "--workers", "0",
                              "--iterations", "500", "--no-plots", "--out", table_dir});
  ASSERT_EQ(trained.exit_code, 0) << trained.output;
  // The number after `key` in a drive summary, -1 if absent.
  auto number = [](const std::string& out, const std::string& key) {
    const size_t at = out.find(key);
    return at == std::string::npos
               ? -1.0
               : std::stod(out.substr(out.find_first_not_of(' ', at + key.size())));
  };
  const auto table = Hhadp({"--quiet", "drive", "--policy", table_dir, "--scenario", case1,
                            "--no-plots", "--out", (dir / "d0").string()});
  ASSERT_EQ(table.exit_code, 0) << table.output;
  const auto rollout =
      Hhadp({"--quiet", "drive", "--policy", table_dir, "--scenario", case1, "--controller",
             "rollout", "--no-plots", "--out", (dir / "d1").string()});
  ASSERT_EQ(rollout.exit_code, 0) << rollout.output;
  EXPECT_TRUE(Has(rollout.output, "rollout over the table on the group model")) << rollout.output;
  EXPECT_TRUE(Has(rollout.output, "rule violations        0")) << rollout.output;
  EXPECT_TRUE(fs::exists(dir / "d1" / "trajectory.csv"));
  ASSERT_GE(number(table.output, "speed-limit margin"), 1.0) << table.output;
  ASSERT_GT(number(table.output, "objective"), 0.0) << table.output;
  ASSERT_GT(number(rollout.output, "objective"), 0.0) << rollout.output;
  EXPECT_LE(number(rollout.output, "objective"), number(table.output, "objective") * (1.0 + 1e-6));
  const auto windy = Hhadp({"drive", "--policy", table_dir, "--scenario", kScenarios + "case2.toml",
                            "--controller", "rollout", "--dry-run"});
  EXPECT_EQ(windy.exit_code, 2) << windy.output;
  EXPECT_EQ(Lines(windy.output), 1) << windy.output;
  EXPECT_TRUE(Has(windy.output, "without disturbance")) << windy.output;
  for (const bool dry : {true, false}) {
    std::vector<std::string> args = {
        "evaluate", "--scenario", case1,        "--policies", "lcs,rollout_full:" + table_dir,
        "--model",  "group",      "--no-plots", "--out",      (dir / "e").string()};
    if (dry) args.push_back("--dry-run");
    const auto group = Hhadp(args);
    EXPECT_EQ(group.exit_code, 2) << group.output;
    EXPECT_EQ(Lines(group.output), 1) << group.output;
    EXPECT_TRUE(Has(group.output, "--model full")) << group.output;
  }
  EXPECT_FALSE(fs::exists(dir / "e" / "runs.csv"));
  fs::remove_all(dir);
}

// Progress is on stderr; in a pipe it is plain lines, --quiet and --log-level warn
// silence it, --log-level debug adds debug lines.
TEST(Cli, ProgressFollowsQuietAndLogLevel) {
  const std::string case1 = kScenarios + "case1.toml";
  const fs::path out = Temp("progress");
  auto run = [&](std::vector<std::string> global) {
    std::vector<std::string> args = std::move(global);
    for (const std::string& a :
         {std::string("evaluate"), std::string("--scenario"), case1, std::string("--runs"),
          std::string("2"), std::string("--out"), out.string(), std::string("--no-plots")})
      args.push_back(a);
    const auto r = Hhadp(args);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return r.output;
  };
  const std::string plain = run({});
  EXPECT_TRUE(Has(plain, "evaluate  4/4 (100.0%)")) << plain;
  EXPECT_TRUE(Has(plain, "it/s")) << plain;
  EXPECT_FALSE(Has(plain, "\r")) << "no live line when not a terminal";
  EXPECT_FALSE(Has(plain, "hhadp: debug:"));
  const std::string quiet = run({"--quiet"});
  EXPECT_FALSE(Has(quiet, "it/s")) << quiet;
  EXPECT_TRUE(Has(quiet, "| lcs |")) << "the results are still printed";
  EXPECT_FALSE(Has(run({"--log-level", "warn"}), "it/s"));
  const auto after = Hhadp({"evaluate", "--scenario", case1, "--runs", "2", "--out", out.string(),
                            "--no-plots", "--quiet"});  // global flags after the subcommand
  EXPECT_EQ(after.exit_code, 0) << after.output;
  EXPECT_FALSE(Has(after.output, "it/s")) << after.output;
  const std::string debug = run({"--log-level", "debug"});
  EXPECT_TRUE(Has(debug, "hhadp: debug:")) << debug;
  EXPECT_TRUE(Has(debug, "it/s"));
  fs::remove_all(out);
}

TEST(Cli, EvaluateWritesTablesPlotsAndReport) {
  const fs::path out = Temp("eval");
  const auto r =
      Hhadp({"--quiet", "evaluate", "--scenario", kScenarios + "case2.toml", "--policies",
             "lcs,ics", "--runs", "4", "--seed", "5", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("| lcs |"), std::string::npos);
  const CsvTable runs = ReadCsv((out / "runs.csv").string());
  EXPECT_EQ(runs.rows(), 8u);
  for (double id : runs.Numbers("path_id")) EXPECT_GE(id, 1099511627776.0);
  EXPECT_EQ(ReadCsv((out / "evaluation.csv").string()).rows(), 2u);
  EXPECT_TRUE(fs::exists(out / "evaluation.md"));
  EXPECT_TRUE(fs::exists(out / "trajectory_lcs.csv"));
  if (GnuplotAvailable()) {
    for (const char* f : {"distribution.png", "trajectory_lcs.png", "couplers_ics.png"})
      EXPECT_GT(fs::file_size(out / f), 10000u) << f;
  }
  const auto rep = Hhadp({"report", out.string(), "--scenario", kScenarios + "case2.toml"});
  ASSERT_EQ(rep.exit_code, 0) << rep.output;
  EXPECT_TRUE(fs::exists(out / "report.html"));
  EXPECT_TRUE(fs::exists(out / "report.md"));
  fs::remove_all(out);
}

// --until-converged: serial Case 1 stops at the convergence test that completes the
// window, says where it converged, and exports the final table, which is legal.
TEST(TrainProducts, StopsWhenConvergedAndSaysWhere) {
  const fs::path dir = Temp("until_converged");
  const auto r = Hhadp({"--quiet", "train", "--scenario", kScenarios + "case1.toml", "--workers",
                        "0", "--iterations", "200000", "--until-converged",
                        "--convergence-every-paths", "1000", "--no-plots", "--out", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "converged: yes, at path")) << r.output;
  std::ifstream in(dir / "summary.json");
  const auto s = nlohmann::json::parse(in);
  const auto& c = s["convergence"];
  ASSERT_TRUE(c["converged"].get<bool>()) << c.dump(2);
  EXPECT_TRUE(c["stopped_when_converged"].get<bool>());
  const auto at = c["converged_at_path"].get<std::uint64_t>();
  const auto paths = s["iterations"].get<std::uint64_t>();
  const int window = ConvergenceOptions{}.convergence_window;
  // The window's tests are 1000 paths apart, the first of them at `at`.
  EXPECT_EQ(paths, at + 1000u * static_cast<std::uint64_t>(window - 1)) << c.dump(2);
  EXPECT_LT(paths, 200000u);
  EXPECT_EQ(s["exported_table"]["source"], "final");
  EXPECT_EQ(s["exported_table"]["paths"].get<std::uint64_t>(), paths);
  EXPECT_EQ(s["greedy"]["rule_violations"].get<long>(), 0);
  const CsvTable checks = ReadCsv((dir / "greedy_checks.csv").string());
  EXPECT_EQ(checks.rows(), c["checks"].get<std::size_t>());
  EXPECT_EQ(checks.Numbers("paths").back(), static_cast<double>(paths));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace hhadp::report
