#include "report/plots.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "report/csv_table.h"

namespace hhadp::report {
namespace {

// Three epochs of a 4-group trip: notch 50 kPa on every group from epoch 1.
const char* kTrajectory =
    "epoch,time_s,distance_m,speed_kmh_g1,speed_kmh_g2,speed_kmh_g3,speed_kmh_g4,"
    "notch_kPa_g1,notch_kPa_g2,notch_kPa_g3,notch_kPa_g4,air_brake_kN_g1,air_brake_kN_g2,"
    "air_brake_kN_g3,air_brake_kN_g4,rheostatic_kN_g1,rheostatic_kN_g2,rheostatic_kN_g3,"
    "rheostatic_kN_g4,coupler_kN_c1,coupler_kN_c2,coupler_kN_c3,cost_kN2,peak_coupler_kN,"
    "speed_margin_kmh\n"
    "0,2,33.4,60.1,60.1,60.1,60.1,0,0,0,0,0,0,0,0,323,323,323,323,10,-20,30,500,40,19.9\n"
    "1,4,66.9,60.3,60.3,60.3,60.3,50,50,50,50,10,10,10,10,323,323,323,323,15,-25,35,700,45,-0.5\n"
    "2,6,100.5,60.2,60.2,60.2,60.2,50,50,50,50,20,20,20,20,323,323,323,323,12,-22,33,600,41,19.8\n";

Scenario Case1() {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml");
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(CsvTable, ParsesAndReportsErrors) {
  const CsvTable t = ParseCsv("# comment\na,b_c2,b_c10,b_c1\n1, 2 ,3,4\n\n5,6,7,8\n", "t.csv");
  EXPECT_EQ(t.rows(), 2u);
  EXPECT_EQ(t.Numbers("b_c2"), (std::vector<double>{2, 6}));
  EXPECT_EQ(t.Indexed("b_c"), (std::vector<std::string>{"b_c1", "b_c2", "b_c10"}));
  EXPECT_THROW(t.Numbers("missing"), InputError);
  EXPECT_THROW(ParseCsv("a,b\n1\n", "r.csv"), InputError);
  EXPECT_THROW(ParseCsv("", "e.csv"), InputError);
  try {
    ParseCsv("a\nx1\n", "n.csv").Numbers("a");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "n.csv: row 2, column 'a': 'x1'")) << e.what();
  }
}

TEST(Plots, MovingAverage) {
  EXPECT_EQ(MovingAverage({2, 4, 6, 8}, 2), (std::vector<double>{2, 3, 5, 7}));
  EXPECT_EQ(MovingAverage({1, 2}, 10), (std::vector<double>{1, 1.5}));
}

TEST(Plots, FiguresHaveFourSignificantDigitsAndNoLongTails) {
  EXPECT_EQ(FormatFigure(0.0), "0");
  EXPECT_EQ(FormatFigure(130.44), "130.4");
  EXPECT_EQ(FormatFigure(130.0), "130");
  EXPECT_EQ(FormatFigure(-12.5), "-12.5");
  EXPECT_EQ(FormatFigure(0.30000000000000004), "0.3");
  EXPECT_EQ(FormatFigure(0.123456), "0.1235");
  EXPECT_EQ(FormatFigure(1800.0), "1800");
  EXPECT_EQ(FormatFigure(47312.7), "47313");
  EXPECT_EQ(FormatFigure(5871250.0), "5.871×10⁶");
  EXPECT_EQ(FormatFigure(1e6), "1×10⁶");
  EXPECT_EQ(FormatFigure(99999.7), "1×10⁵");
  EXPECT_EQ(FormatFigure(0.00025), "2.5×10⁻⁴");
  EXPECT_EQ(FormatFigure(NAN), "NaN");
}

TEST(Plots, TrajectoryScriptWithScenario) {
  const Scenario sc = Case1();
  PlotOptions o;
  o.scenario_name = sc.name;
  const PlotScript s = TrajectoryScript(ParseCsv(kTrajectory, "traj.csv"), &sc, o);
  EXPECT_EQ(s.stem, "trajectory");
  // Both formats from one script; the data inline.
  EXPECT_TRUE(Contains(s.text, "set output 'trajectory.png'"));
  EXPECT_TRUE(Contains(s.text, "set output 'trajectory.svg'"));
  EXPECT_TRUE(Contains(s.text, "$speed << EOD"));
  EXPECT_TRUE(Contains(s.text, "$limit << EOD"));
  EXPECT_TRUE(Contains(s.text, "$grade << EOD"));
  EXPECT_TRUE(Contains(s.text, "$notch << EOD"));
  EXPECT_TRUE(Contains(s.text, "$over << EOD"));  // epoch 1 is over the limit
  // x is the head position: train length (2,891 m) + distance travelled.
  const double head_km = (sc.train.train_length_m() + 100.5) * 1e-3;
  EXPECT_TRUE(Contains(s.text, fmt::format("{:.7g} 60.2 60.2", head_km))) << s.text;
  EXPECT_TRUE(Contains(s.text, "Speed (km/h)"));
  EXPECT_TRUE(Contains(s.text, "Grade (‰)"));
  EXPECT_TRUE(Contains(s.text, "'50 kPa'") || Contains(s.text, "\"50 kPa\""));
  EXPECT_TRUE(Contains(s.text, "case1"));
  EXPECT_TRUE(Contains(s.text, "objective 1800 kN²"));
}

// The dynamic-brake panel appears when the locomotives' brake varies (a control) and
// not when it is held at F_max (the paper).
TEST(Plots, TrajectoryShowsTheDynamicBrakeWhenItIsAControl) {
  const PlotScript held =
      TrajectoryScript(ParseCsv(kTrajectory, "traj.csv"), nullptr, PlotOptions{});
  EXPECT_FALSE(Contains(held.text, "Dyn. brake (kN)"));
  std::string varied = kTrajectory;
  const auto at = varied.rfind("323,323,323,323");
  varied.replace(at, 15, "223,250,300,310");
  const PlotScript controlled =
      TrajectoryScript(ParseCsv(varied, "traj.csv"), nullptr, PlotOptions{});
  EXPECT_TRUE(Contains(controlled.text, "Dyn. brake (kN)"));
  EXPECT_TRUE(Contains(controlled.text, "$dynamic_brake << EOD"));
  EXPECT_TRUE(Contains(controlled.text, "223 250 300 310")) << controlled.text;
}

TEST(Plots, TrajectoryScriptRejectsOtherCsv) {
  EXPECT_THROW(TrajectoryScript(ParseCsv("method,objective_kN2\nlcs,1\n", "runs.csv"), nullptr,
                                PlotOptions{}),
               InputError);
}

TEST(Plots, CouplersFullModelShowsInterGroupCouplersAndEnvelope) {
  // 2 groups of 3 vehicles: 5 couplers, the inter-group one is c3.
  const CsvTable full = ParseCsv(
      "time_s,speed_kmh_g1,speed_kmh_g2,coupler_kN_c1,coupler_kN_c2,coupler_kN_c3,coupler_kN_c4,"
      "coupler_kN_c5\n2,60,60,1,-9,3,4,5\n4,60,60,2,2,7,2,-1\n",
      "full.csv");
  const CsvTable group =
      ParseCsv("time_s,speed_kmh_g1,speed_kmh_g2,coupler_kN_c1\n2,60,60,3\n4,60,60,6\n", "g.csv");
  const PlotScript s = CouplersScript({group, full}, PlotOptions{});
  // time, min and max over all couplers, the inter-group coupler, then the worst coupler
  // inside each group (largest |f|, signed).
  EXPECT_TRUE(Contains(s.text, "$c2 << EOD\n2 -9 5 3 -9 5\n4 -1 7 7 2 2\n")) << s.text;
  EXPECT_TRUE(Contains(s.text, "worst inside G1 (lead)"));
  EXPECT_TRUE(Contains(s.text, "envelope of all couplers"));
  EXPECT_TRUE(Contains(s.text, "group model (2 groups)"));
  EXPECT_TRUE(Contains(s.text, "full model (6 vehicles)"));
  EXPECT_TRUE(Contains(s.text, "Coupler force (kN)"));
}

// The epoch-end samples of kTrajectory peak at 35 kN, peak_coupler_kN (sub-steps) at
// 45 kN: both titles give 45 kN and say how it was taken.
TEST(Plots, PeakCouplerForceIsOneDefinitionInBothTitles) {
  const CsvTable t = ParseCsv(kTrajectory, "traj.csv");
  const PeakCouplerForce peak = TripPeakCouplerForce(t);
  EXPECT_EQ(peak.kN, 45.0);
  const std::string text =
      "peak |coupler force| 45 kN (max over all couplers and integration sub-steps)";
  EXPECT_EQ(PeakCouplerText(peak), text);
  EXPECT_TRUE(Contains(TrajectoryScript(t, nullptr, PlotOptions{}).text, text));
  const std::string couplers = CouplersScript({t}, PlotOptions{}).text;
  EXPECT_TRUE(Contains(couplers, text)) << couplers;
  EXPECT_TRUE(Contains(couplers, "$c1peak << EOD\n2 -40 40\n4 -45 45\n6 -41 41\n")) << couplers;
  // Without peak_coupler_kN the epoch-end samples are all there is, and the title says so.
  const CsvTable samples =
      ParseCsv("time_s,speed_kmh_g1,speed_kmh_g2,coupler_kN_c1\n2,60,60,3\n4,60,60,-6\n", "g.csv");
  EXPECT_TRUE(Contains(CouplersScript({samples}, PlotOptions{}).text,
                       "peak |coupler force| 6 kN (max over all couplers at the epoch ends)"));
}

TEST(Plots, ConvergenceDecimatesAndLogScale) {
  std::string csv = "iteration,objective_kN2\n";
  for (int i = 1; i <= 1000; ++i) csv += fmt::format("{},{}\n", i, 1000 + i % 7);
  PlotOptions o;
  o.log_y = true;
  o.max_points_per_curve = 100;
  o.moving_average_window = 10;
  const PlotScript s = ConvergenceScript({{"ADP", ParseCsv(csv, "c.csv")}}, o);
  EXPECT_TRUE(Contains(s.text, "set logscale y"));
  EXPECT_TRUE(Contains(s.text, "ADP: moving average"));
  const size_t begin = s.text.find("$curve1 << EOD\n");
  const size_t end = s.text.find("EOD", begin + 15);
  const std::string block = s.text.substr(begin, end - begin);
  EXPECT_LE(std::count(block.begin(), block.end(), '\n'), 102);
  EXPECT_TRUE(Contains(block, "\n1000 ")) << "the last iteration is kept";
}

TEST(Plots, DistributionOneBoxPerMethodInOrder) {
  const CsvTable runs = ParseCsv(
      "method,objective_kN2\nlcs,4.7e4\nlcs,4.9e4\nics,5.2e4\nics,5.4e4\nadp-x,4.0e4\n", "r.csv");
  const PlotScript s = DistributionScript(runs, PlotOptions{});
  EXPECT_TRUE(Contains(s.text, "set xtics ('lcs' 1, 'ics' 2, 'adp-x' 3)")) << s.text;
  EXPECT_TRUE(Contains(s.text, "with boxplot"));
  EXPECT_TRUE(Contains(s.text, "$means << EOD\n1 48000\n2 53000\n3 40000\n"));
  EXPECT_FALSE(Contains(s.text, "set logscale y"));
}

TEST(Plots, OptionsValidated) {
  PlotOptions o;
  o.png = o.svg = false;
  EXPECT_THROW(o.Validate(), InputError);
  o = PlotOptions{};
  o.stem = "../x";
  EXPECT_THROW(o.Validate(), InputError);
  EXPECT_THROW(ParsePlotKind("pie"), InputError);
  EXPECT_EQ(ParsePlotKind("couplers"), PlotKind::kCouplers);
}

// `hhadp plot --dry-run`: the script is built from the files, nothing is written.
TEST(Plots, BuildPlotChecksInputsAndWritesNothing) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "hhadp_plots_unit_build";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "trajectory.csv") << kTrajectory;
  std::ofstream(dir / "other.csv") << "a,b\n1,2\n";
  PlotOptions o;
  o.out_dir = (dir / "plots").string();
  const Scenario sc = Case1();
  const PlotScript s =
      BuildPlot(PlotKind::kTrajectory, {(dir / "trajectory.csv").string()}, &sc, o);
  EXPECT_EQ(s.stem, "trajectory");
  EXPECT_TRUE(Contains(s.text, "$speed << EOD"));
  EXPECT_FALSE(fs::exists(dir / "plots"));
  EXPECT_THROW(BuildPlot(PlotKind::kTrajectory, {(dir / "other.csv").string()}, &sc, o),
               InputError);
  EXPECT_THROW(BuildPlot(PlotKind::kDistribution, {}, nullptr, o), InputError);
  EXPECT_THROW(BuildPlot(PlotKind::kConvergence, {(dir / "trajectory.csv").string()}, nullptr, o,
                         {"a", "b"}),
               InputError);
  o.svg = false;
  const PlotFiles planned = PlannedPlotFiles("trajectory", o);
  EXPECT_EQ(planned.script, (dir / "plots" / "trajectory.gp").string());
  ASSERT_EQ(planned.images.size(), 1u);
  EXPECT_EQ(planned.images[0], (dir / "plots" / "trajectory.png").string());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace hhadp::report
