// Renders every plot kind with the installed gnuplot and checks the files.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/rule_policies.h"
#include "common/scenario.h"
#include "common/simulator.h"
#include "report/gnuplot.h"
#include "report/plots.h"

namespace hhadp::report {
namespace {

namespace fs = std::filesystem;

std::string Head(const fs::path& p, size_t n) {
  std::ifstream in(p, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), static_cast<std::streamsize>(n));
  s.resize(static_cast<size_t>(in.gcount()));
  return s;
}

class PlotsRender : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!GnuplotAvailable())
      GTEST_SKIP() << "gnuplot is not installed (apt-get install gnuplot-nox)";
    // One directory per test: ctest runs the tests of this binary in parallel.
    dir_ = fs::temp_directory_path() /
           (std::string("hhadp_plots_integ_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scenario_ = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case2.toml");
    const GroupModel model(scenario_);
    RulePolicy lcs(RuleKind::kLcs, RulePolicyOptions{});
    TripOptions t;
    t.seed = 3;
    WriteTrajectoryCsv((dir_ / "traj.csv").string(), RunTrip(model, lcs, t), scenario_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  void ExpectImages(const PlotFiles& f) {
    ASSERT_EQ(f.images.size(), 2u);
    EXPECT_EQ(Head(f.images[0], 8), "\x89PNG\r\n\x1a\n");
    EXPECT_GT(fs::file_size(f.images[0]), 20000u);  // a real plot, not an empty canvas
    EXPECT_NE(Head(f.images[1], 400).find("<svg"), std::string::npos);
    EXPECT_TRUE(fs::exists(f.script));
  }
  fs::path dir_;
  Scenario scenario_;
};

TEST_F(PlotsRender, TrajectoryAndCouplers) {
  PlotOptions o;
  o.out_dir = dir_.string();
  ExpectImages(MakePlot(PlotKind::kTrajectory, {(dir_ / "traj.csv").string()}, &scenario_, o));
  ExpectImages(MakePlot(PlotKind::kCouplers, {(dir_ / "traj.csv").string()}, &scenario_, o));
  // Without a scenario: against distance travelled, no limits.
  o.stem = "bare";
  ExpectImages(MakePlot(PlotKind::kTrajectory, {(dir_ / "traj.csv").string()}, nullptr, o));
}

TEST_F(PlotsRender, ConvergenceAndDistribution) {
  {
    std::ofstream c(dir_ / "adp.csv");
    c << "iteration,objective_kN2,moving_average_kN2\n";
    for (int i = 1; i <= 3000; ++i) c << i << "," << 4e4 + 1e5 / i + (i % 13) * 500 << ",0\n";
    std::ofstream r(dir_ / "runs.csv");
    r << "method,run,objective_kN2\n";
    for (int i = 0; i < 30; ++i) r << "lcs," << i << "," << 4.7e4 + 97 * (i % 11) << "\n";
    for (int i = 0; i < 30; ++i) r << "ics," << i << "," << 5.2e4 + 131 * (i % 7) << "\n";
  }
  PlotOptions o;
  o.out_dir = dir_.string();
  o.log_y = true;
  o.moving_average_window = 50;
  ExpectImages(
      MakePlot(PlotKind::kConvergence, {(dir_ / "adp.csv").string()}, nullptr, o, {"ADP"}));
  ExpectImages(MakePlot(PlotKind::kDistribution, {(dir_ / "runs.csv").string()}, nullptr, o));
}

TEST_F(PlotsRender, KeptScriptRerendersStandalone) {
  PlotOptions o;
  o.out_dir = dir_.string();
  o.svg = false;
  const PlotFiles f =
      MakePlot(PlotKind::kTrajectory, {(dir_ / "traj.csv").string()}, &scenario_, o);
  fs::remove(f.images[0]);
  fs::remove(dir_ / "traj.csv");  // the script holds its own data
  RunGnuplotScript(f.script, "png");
  EXPECT_TRUE(fs::exists(f.images[0]));
}

TEST_F(PlotsRender, GnuplotErrorIsReported) {
  const fs::path bad = dir_ / "bad.gp";
  std::ofstream(bad) << "set terminal png\nset output 'x.png'\nplot $nothing with lines\n";
  try {
    RunGnuplotScript(bad.string(), "png");
    FAIL() << "a broken script must fail";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("gnuplot failed"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hhadp::report
