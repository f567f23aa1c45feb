#include "report/html_report.h"

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/scenario.h"
#include "report/csv_table.h"
#include "report/plots.h"

namespace hhadp::report {
namespace {

namespace fs = std::filesystem;

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void Write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

struct TempDir {
  fs::path path =
      fs::temp_directory_path() /
      ("hhadp_report_unit_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
       ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(Report, Base64AndEscape) {
  EXPECT_EQ(Base64(""), "");
  EXPECT_EQ(Base64("f"), "Zg==");
  EXPECT_EQ(Base64("fo"), "Zm8=");
  EXPECT_EQ(Base64("foo"), "Zm9v");
  EXPECT_EQ(Base64(std::string("\xff\x00\x10", 3)), "/wAQ");
  EXPECT_EQ(HtmlEscape("<a href=\"x\">&</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;");
}

TEST(Report, EmptyDirectoryIsAnInputError) {
  TempDir d;
  ReportOptions o;
  o.dir = d.path.string();
  o.make_missing_plots = false;
  EXPECT_THROW(WriteReport(o), InputError);
  o.dir = (d.path / "missing").string();
  EXPECT_THROW(WriteReport(o), InputError);
}

TEST(Report, TablesFromEveryKnownFileAndEmbeddedImages) {
  TempDir d;
  Write(d.path / "summary.json",
        R"({"scenario":"case2","training":{"iterations":200000,"wall_s":12.5}})");
  Write(d.path / "evaluation.csv",
        "method,spec,model,runs,mean_objective_kN2,max_objective_kN2,min_objective_kN2,"
        "std_objective_kN2,mean_rms_coupler_kN,mean_peak_coupler_kN,max_peak_coupler_kN,"
        "runs_with_speed_violation,speed_violation_epochs,min_speed_margin_kmh,"
        "mean_arrival_time_s,max_arrival_time_s,late_runs,mean_notch_changes,rule_violations,"
        "fallbacks\n"
        "lcs,lcs,group,100,47300,52000,44000,1000,12.1,300,400,0,0,1.2,612,618,0,14,0,0\n"
        "adp-x,adp:x,group,100,40200,45000,38000,900,11.1,280,390,0,0,0.8,615,620,0,20,0,3\n");
  Write(d.path / "convergence_adp.csv",
        "iteration,objective_kN2,moving_average_kN2\n1,100,100\n2,80,90\n3,60,80\n");
  Write(d.path / "summary.txt", "policy                 lcs\nobjective              4.7e4 kN^2\n");
  // A 1×1 PNG (the smallest valid image).
  const unsigned char png[] = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
      0x44, 0x52, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x06, 0x00, 0x00,
      0x00, 0x1f, 0x15, 0xc4, 0x89, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x44, 0x41, 0x54, 0x78,
      0x9c, 0x63, 0xf8, 0xcf, 0xc0, 0xf0, 0x1f, 0x00, 0x05, 0x00, 0x01, 0xff, 0x89, 0x99,
      0x3d, 0x1d, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
  std::ofstream(d.path / "distribution.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png), sizeof png);
  ReportOptions o;
  o.dir = d.path.string();
  o.make_missing_plots = false;
  o.title = "Case 2 <test>";
  const ReportFiles f = WriteReport(o);
  const std::string html = Read(f.html), md = Read(f.markdown);
  EXPECT_NE(html.find("<title>Case 2 &lt;test&gt;</title>"), std::string::npos);
  EXPECT_NE(html.find("<td>iterations</td><td>200000</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>adp-x</td>"), std::string::npos);
  EXPECT_NE(html.find("-15.0%"), std::string::npos);  // 40200 vs 47300
  EXPECT_NE(html.find("convergence_adp.csv"), std::string::npos);
  EXPECT_NE(html.find("-20.0%"), std::string::npos);  // moving average 100 -> 80
  EXPECT_NE(html.find("data:image/png;base64," +
                      Base64(std::string(reinterpret_cast<const char*>(png), sizeof png))),
            std::string::npos);
  EXPECT_EQ(html.find("src=\"distribution.png\""), std::string::npos) << "must be embedded";
  ASSERT_EQ(f.images.size(), 1u);
  // The comparison's key columns: objective, vs first, peak, arrival, late, rules, overspeed.
  EXPECT_NE(md.find("| adp-x | 40200 | -15.0% | 390 | 615 / 620 | 0 / 100 | 0 | 0 / 100 | 20 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("![distribution.png](distribution.png)"), std::string::npos);
  EXPECT_NE(md.find("| policy | lcs |"), std::string::npos) << md;
}

// `hhadp report --dry-run`: what would be read, drawn and written, with nothing done.
TEST(Report, PlanListsInputsAndMissingPlotsWithoutWriting) {
  TempDir d;
  ReportOptions o;
  o.dir = d.path.string();
  EXPECT_THROW(PlanReport(o), InputError);  // empty
  o.dir = (d.path / "missing").string();
  EXPECT_THROW(PlanReport(o), InputError);
  o.dir = d.path.string();
  Write(d.path / "convergence_adp.csv", "iteration,objective_kN2\n1,100\n2,80\n");
  Write(d.path / "runs.csv", "method,objective_kN2\nlcs,1\n");
  Write(d.path / "distribution.png", "not really a png");
  Write(d.path / "notes.csv", "a\n1\n");  // not a file the report reads
  const ReportPlan plan = PlanReport(o);
  ASSERT_EQ(plan.inputs.size(), 3u);
  EXPECT_EQ(plan.inputs[0], (d.path / "runs.csv").string());
  EXPECT_EQ(plan.inputs[1], (d.path / "convergence_adp.csv").string());
  EXPECT_EQ(plan.inputs[2], (d.path / "distribution.png").string());
  EXPECT_EQ(plan.plots_to_draw, std::vector<std::string>{"convergence"});  // distribution exists
  EXPECT_EQ(plan.html, (d.path / "report.html").string());
  EXPECT_FALSE(fs::exists(plan.html));
  EXPECT_FALSE(fs::exists(d.path / "convergence.gp"));
  o.make_missing_plots = false;
  EXPECT_TRUE(PlanReport(o).plots_to_draw.empty());
}

// Three epochs of a 2-group trip. The epoch-end coupler samples peak at 35 kN; inside
// the epochs the force reached 45 kN (peak_coupler_kN), the maximum the CSV records.
const char* kTrip =
    "epoch,time_s,distance_m,speed_kmh_g1,speed_kmh_g2,notch_kPa_g1,notch_kPa_g2,"
    "coupler_kN_c1,cost_kN2,peak_coupler_kN,speed_margin_kmh\n"
    "0,2,33.4,60.1,60.1,0,0,10,500,40,19.9\n"
    "1,4,66.9,60.3,60.3,50,50,-35,700,45,-0.5\n"
    "2,6,100.5,60.2,60.2,50,50,33,600,41,19.8\n";

// A training run's summary.json as training writes it: long edge arrays, doubles with
// every digit, nested objects.
std::string TrainingSummary(const std::string& scenario_fields) {
  std::string edges = "[";
  for (int i = 0; i <= 140; ++i) edges += fmt::format("{}{}", i ? "," : "", 35.0 + i / 2.8);
  edges += "]";
  return fmt::format(
      R"({{"hhadp_version":"0.1.0","algorithm":"adp","iterations":200000,
"scenario":{{{}}},
"aggregation":{{"axes":[{{"name":"speed_g1","unit":"km/h","bins":140,"edges":{}}}],"cells":140}},
"config":{{"learner":{{"epsilon":0.30000000000000004,"seed":7}}}},
"training":{{"wall_time_s":12.345678901234567,"final_objective_kN2":39446.123456789}},
"greedy":{{"trips":1,"objective_mean_kN2":39446.123456789,"objective_max_kN2":39446.123456789,
"objective_min_kN2":39446.123456789,"rule_violations":1,"speed_violation_epochs":2,
"latest_arrival_s":596.9123456,"fallbacks":3,"notch_share":[0.6721311475409836,0.3278688524590164,0.0]}},
"exported_table":{{"source":"final","paths":200000}}}})",
      scenario_fields, edges);
}

// The order of the page: results, plots, then the details and the folded configuration.
TEST(Report, TrainingRunLeadsWithKeyFiguresAndFoldsTheConfiguration) {
  TempDir d;
  Write(d.path / "summary.json",
        TrainingSummary(R"("name":"case1","hash":"abc","path":"","trip_time_s":550,)"
                        R"("notches_kPa":[0,50,70])"));
  Write(d.path / "greedy_trajectory.csv", kTrip);
  Write(d.path / "convergence.csv", "iteration,objective_kN2\n1,100\n2,80\n");
  ReportOptions o;
  o.dir = d.path.string();
  o.make_missing_plots = false;
  const ReportFiles f = WriteReport(o);
  const std::string html = Read(f.html), md = Read(f.markdown);
  const size_t results = html.find("<section id=\"results\">");
  const size_t configuration = html.find("<section id=\"configuration\">");
  ASSERT_NE(results, std::string::npos) << html;
  ASSERT_NE(configuration, std::string::npos) << html;
  EXPECT_LT(results, html.find("<section id=\"learning\">"));
  EXPECT_LT(html.find("<section id=\"trips\">"), configuration);
  EXPECT_LT(html.find("<details>", configuration), html.find("edges"));  // folded away
  EXPECT_EQ(html.find("<details open"), std::string::npos);
  // The key figures, with units and context, before anything else.
  const std::string head = html.substr(results, configuration - results);
  for (const char* key : {"objective", "peak", "arrival", "violations", "notches", "run"})
    EXPECT_NE(head.find(fmt::format("data-key=\"{}\"", key)), std::string::npos) << key;
  EXPECT_NE(head.find("39446 kN²"), std::string::npos) << head;
  EXPECT_NE(head.find("45 kN"), std::string::npos) << head;
  EXPECT_NE(head.find("596.9 s of 550 s"), std::string::npos) << head;
  EXPECT_NE(head.find("46.91 s late"), std::string::npos) << head;
  EXPECT_NE(head.find("1 rule, 2 epochs over a limit"), std::string::npos) << head;
  EXPECT_NE(head.find("release 67.2% · 50 kPa 32.8% · 70 kPa 0.0%"), std::string::npos) << head;
  EXPECT_NE(head.find("200000 iterations (adp)"), std::string::npos) << head;
  // The configuration, readable: arrays summarised, figures rounded.
  EXPECT_NE(html.find("141 edges, 35 … 85 km/h"), std::string::npos) << html;
  EXPECT_NE(html.find("<td>learner.epsilon</td><td>0.3</td>"), std::string::npos) << html;
  EXPECT_NE(html.find("<td>wall_time_s</td><td>12.35</td>"), std::string::npos) << html;
  const std::regex long_number("[0-9]\\.[0-9]{6,}");
  EXPECT_FALSE(std::regex_search(html, long_number)) << "a number with every digit of a double";
  EXPECT_FALSE(std::regex_search(md, long_number));
  // Markdown: the same order, the configuration last.
  const size_t md_results = md.find("## Results"), md_plots = md.find("## Learning"),
               md_config = md.find("## Configuration");
  ASSERT_NE(md_config, std::string::npos) << md;
  EXPECT_LT(md_results, md_plots);
  EXPECT_EQ(md.find("\n## ", md_config + 1), std::string::npos) << "configuration is the last";
  EXPECT_NE(md.find("| **Arrival** | **596.9 s of 550 s** |"), std::string::npos) << md;
}

// Summaries written before the trip time was recorded: the scenario file, when its hash
// still matches, gives it; any other file leaves it unknown.
TEST(Report, ArrivalAgainstTheTripTimeOfTheRecordedScenarioFile) {
  TempDir d;
  const std::string path = std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml";
  const Scenario sc = LoadScenario(path);
  Write(d.path / "summary.json",
        TrainingSummary(fmt::format(R"("name":"case1","hash":"{}","path":"{}")", sc.hash, path)));
  ReportOptions o;
  o.dir = d.path.string();
  o.make_missing_plots = false;
  EXPECT_NE(Read(WriteReport(o).html).find(fmt::format("596.9 s of {:g} s", sc.trip.trip_time_s)),
            std::string::npos);
  Write(d.path / "summary.json",
        TrainingSummary(fmt::format(R"("name":"case1","hash":"other","path":"{}")", path)));
  const std::string html = Read(WriteReport(o).html);
  EXPECT_NE(html.find("trip time unknown"), std::string::npos) << html;
  Scenario given = sc;
  given.trip.trip_time_s = 600.0;
  o.scenario = &given;
  EXPECT_NE(Read(WriteReport(o).html).find("596.9 s of 600 s"), std::string::npos);
}

// The peak |coupler force| of one trip is one number: the trajectory plot's title, the
// coupler plot's title and the report's headline and trip table agree, and it is the
// largest peak_coupler_kN, not the largest epoch-end sample.
TEST(Report, PeakCouplerForceIsTheSameInBothPlotTitlesAndTheReport) {
  const CsvTable trip = ParseCsv(kTrip, "trajectory.csv");
  const std::regex peak_re("peak \\|coupler force\\| ([0-9.]+) kN \\(([^)]*)\\)");
  std::smatch m;
  const std::string trajectory = TrajectoryScript(trip, nullptr, PlotOptions{}).text;
  ASSERT_TRUE(std::regex_search(trajectory, m, peak_re)) << trajectory;
  const std::string value = m[1], definition = m[2];
  EXPECT_EQ(value, "45");
  EXPECT_EQ(definition, "max over all couplers and integration sub-steps");
  const std::string couplers = CouplersScript({trip}, PlotOptions{}).text;
  ASSERT_TRUE(std::regex_search(couplers, m, peak_re)) << couplers;
  EXPECT_EQ(m[1], value);
  EXPECT_EQ(m[2], definition);

  TempDir d;
  Write(d.path / "trajectory.csv", kTrip);
  ReportOptions o;
  o.dir = d.path.string();
  o.make_missing_plots = false;
  const std::string html = Read(WriteReport(o).html);
  ASSERT_TRUE(std::regex_search(html, m,
                                std::regex("data-key=\"peak\"><div class=\"kf-label\">[^<]*</div>"
                                           "<div class=\"kf-value\">([0-9.]+) kN</div>"
                                           "<div class=\"kf-detail\">trajectory.csv, ([^<]*)<")))
      << html;
  EXPECT_EQ(m[1], value);
  EXPECT_EQ(m[2], definition);
  EXPECT_NE(html.find("<td class=\"num\">" + value + "</td>"), std::string::npos) << "trip table";
}

}  // namespace
}  // namespace hhadp::report
