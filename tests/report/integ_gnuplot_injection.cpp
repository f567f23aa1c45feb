// Strings that would run commands if gnuplot interpreted them, in every place outside
// text reaches a plot: the scenario name, method names of an evaluation CSV, curve
// labels, titles and the output directory. Each injected command would create a
// marker file; none may appear, gnuplot must succeed and the images must exist.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/rule_policies.h"
#include "common/scenario.h"
#include "common/simulator.h"
#include "report/gnuplot.h"
#include "report/html_report.h"
#include "report/plots.h"

namespace hhadp::report {
namespace {

namespace fs = std::filesystem;

const std::string kHhadp = std::string(HHADP_BINARY_DIR) + "/hhadp";
const std::string kScenarios = std::string(HHADP_SOURCE_DIR) + "/scenarios/";

class GnuplotInjection : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!GnuplotAvailable())
      GTEST_SKIP() << "gnuplot is not installed (apt-get install gnuplot-nox)";
    // One directory per test and process: ctest runs the tests of this binary in parallel.
    root_ = fs::temp_directory_path() /
            fmt::format("hhadp_inject_{}_{}", ::getpid(),
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    markers_ = root_ / "markers";
    fs::create_directories(markers_);
  }
  void TearDown() override {
    if (!root_.empty() && !HasFailure()) fs::remove_all(root_);
  }

  // Text that runs `touch markers/pwned_<tag>_<how>` in each way gnuplot could run it.
  std::string Hostile(const std::string& tag) const {
    const std::string m = (markers_ / ("pwned_" + tag)).string();
    return fmt::format(
        "{0} `touch {1}_bq` $(touch {1}_dollar) system(\"touch {1}_sys\") "
        "\" . system(\"touch {1}_dq\") . \" ' . system('touch {1}_sq') . ' @pwn ^{{x}}_y \\",
        tag, m);
  }

  // A directory name with the same payloads (no '/': one path component).
  std::string HostileDirName(const std::string& tag) const {
    return fmt::format("out `touch {0}` $(touch {0}) '\" @pwn", "pwned_" + tag + "_dir");
  }

  // Every file whose name starts with "pwned" below the test's directory, which holds
  // the marker directory and every directory gnuplot runs in (relative `touch` payloads
  // land there).
  std::vector<std::string> Markers() const {
    std::vector<std::string> found;
    for (const auto& e : fs::recursive_directory_iterator(root_)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && name.rfind("pwned", 0) == 0) found.push_back(e.path().string());
    }
    return found;
  }

  void ExpectPngs(const fs::path& dir, const std::vector<std::string>& stems) {
    for (const auto& stem : stems) {
      const fs::path png = dir / (stem + ".png");
      ASSERT_TRUE(fs::exists(png)) << png;
      EXPECT_GT(fs::file_size(png), 10000u) << png;
    }
  }

  fs::path root_, markers_;
};

TEST_F(GnuplotInjection, ScenarioNameTitlesLabelsAndOutputDirectory) {
  Scenario sc = LoadScenario(kScenarios + "case1.toml");
  sc.name = Hostile("name");
  const fs::path out = root_ / HostileDirName("plots");
  fs::create_directories(out);
  const GroupModel model(sc);
  RulePolicy lcs(RuleKind::kLcs, RulePolicyOptions{});
  WriteTrajectoryCsv((out / "traj.csv").string(), RunTrip(model, lcs, TripOptions{}), sc);
  {
    std::ofstream r(out / "runs.csv");
    r << "method,run,objective_kN2\n";
    for (int i = 0; i < 10; ++i) r << Hostile("method") << "," << i << "," << 100 + i << "\n";
    for (int i = 0; i < 10; ++i) r << "lcs," << i << "," << 120 + i << "\n";
    std::ofstream c(out / "adp.csv");
    c << "iteration,objective_kN2\n";
    for (int i = 1; i <= 50; ++i) c << i << "," << 100 + 1000.0 / i << "\n";
  }
  PlotOptions o;
  o.out_dir = out.string();
  o.stem = "trajectory " + HostileDirName("stem");
  MakePlot(PlotKind::kTrajectory, {(out / "traj.csv").string()}, &sc, o);
  o.stem = "couplers";
  MakePlot(PlotKind::kCouplers, {(out / "traj.csv").string()}, &sc, o);
  o.stem = "distribution";
  MakePlot(PlotKind::kDistribution, {(out / "runs.csv").string()}, &sc, o);
  o.stem = "convergence";
  o.title = Hostile("title") + "\n" + Hostile("title2");
  MakePlot(PlotKind::kConvergence, {(out / "adp.csv").string()}, nullptr, o, {Hostile("label")});
  EXPECT_EQ(Markers(), std::vector<std::string>{});
  ExpectPngs(out,
             {"trajectory " + HostileDirName("stem"), "couplers", "distribution", "convergence"});
  // Drawn as written: no enhanced-text markup, no lost quote or backslash.
  std::ifstream svg(out / "distribution.svg");
  std::ostringstream text;
  text << svg.rdbuf();
  EXPECT_NE(text.str().find("@pwn ^{x}_y \\"), std::string::npos) << "the method name as written";
}

TEST_F(GnuplotInjection, ReportDrawsMissingPlotsSafely) {
  const fs::path run = root_ / HostileDirName("report");
  fs::create_directories(run);
  {
    std::ofstream r(run / "runs.csv");
    r << "method,run,objective_kN2\n";
    for (int i = 0; i < 10; ++i) r << Hostile("method") << "," << i << "," << 100 + i << "\n";
    std::ofstream c(run / ("convergence_" + HostileDirName("label") + ".csv"));
    c << "iteration,objective_kN2\n";
    for (int i = 1; i <= 50; ++i) c << i << "," << 100 + 1000.0 / i << "\n";
  }
  ReportOptions o;
  o.dir = run.string();
  const ReportFiles files = WriteReport(o);
  EXPECT_EQ(files.warnings, std::vector<std::string>{});
  EXPECT_EQ(Markers(), std::vector<std::string>{});
  ExpectPngs(run, {"distribution", "convergence"});
}

// The end-to-end case: `hhadp train` of a scenario whose name holds commands, into a
// directory whose name holds commands, draws its three plots and runs none of them.
TEST_F(GnuplotInjection, TrainWithHostileScenarioNameAndOutputDirectory) {
  std::ifstream in(kScenarios + "case1.toml");
  std::ostringstream text;
  text << in.rdbuf();
  const std::string m = (markers_ / "pwned_cli").string();
  // A TOML basic string: backslash and double quote escaped.
  const std::string name =
      fmt::format("c1 `touch {0}_bq` $(touch {0}_dollar) system(\\\"touch {0}_sys\\\") '\\\\", m);
  std::string toml = text.str();
  const std::string key = "name = \"case1\"";
  ASSERT_NE(toml.find(key), std::string::npos);
  toml.replace(toml.find(key), key.size(), "name = \"" + name + "\"");
  const fs::path scenario = root_ / "hostile.toml";
  std::ofstream(scenario) << toml;
  ASSERT_EQ(LoadScenario(scenario.string()).name.substr(0, 4), "c1 `");
  const fs::path out = root_ / HostileDirName("train");
  const ProcessResult r =
      RunProcess({kHhadp, "--quiet", "train", "--scenario", scenario.string(), "--workers", "0",
                  "--iterations", "200", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("not drawn"), std::string::npos) << r.output;
  EXPECT_EQ(Markers(), std::vector<std::string>{});
  ExpectPngs(out, {"trajectory", "couplers", "convergence"});
}

}  // namespace
}  // namespace hhadp::report
