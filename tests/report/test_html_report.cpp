#include "report/html_report.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/error.h"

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
  EXPECT_NE(html.find("training.iterations"), std::string::npos);
  EXPECT_NE(html.find("<td>adp-x</td>"), std::string::npos);
  EXPECT_NE(html.find("-15.0%"), std::string::npos);  // 40200 vs 47300
  EXPECT_NE(html.find("convergence_adp.csv"), std::string::npos);
  EXPECT_NE(html.find("-20.0%"), std::string::npos);  // moving average 100 -> 80
  EXPECT_NE(html.find("data:image/png;base64," +
                      Base64(std::string(reinterpret_cast<const char*>(png), sizeof png))),
            std::string::npos);
  EXPECT_EQ(html.find("src=\"distribution.png\""), std::string::npos) << "must be embedded";
  ASSERT_EQ(f.images.size(), 1u);
  EXPECT_NE(md.find("| adp-x | 100 | 4.02e+04 |"), std::string::npos) << md;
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

}  // namespace
}  // namespace hhadp::report
