// Runs the built `hhadp` binary: exit codes and one-line errors (CLI conventions).
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

#include "report/csv_table.h"
#include "report/gnuplot.h"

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

TEST(Cli, HelpOfEverySubcommandHasAnExample) {
  for (const char* sub : {"plot", "report", "evaluate"}) {
    const auto r = Hhadp({sub, "--help"});
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.output.find("hhadp " + std::string(sub)), std::string::npos) << r.output;
  }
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

}  // namespace
}  // namespace hhadp::report
