// Opens generated reports in headless Chromium: they must render, every image load, and
// the key figures (objective, peak coupler force, arrival, violations) be on the first
// screen of a 1280×800 window.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "report/gnuplot.h"
#include "report/html_report.h"
#include "report/plots.h"

namespace hhadp::report {
namespace {

namespace fs = std::filesystem;

constexpr int kScreenWidthPx = 1280, kScreenHeightPx = 800;

std::vector<std::string> ChromiumFlags(const std::string& chromium, const fs::path& profile) {
  return {chromium,
          "--headless",
          "--no-sandbox",
          "--disable-gpu",
          "--disable-quic",
          "--no-first-run",
          "--disable-background-networking",
          "--disable-component-update",
          "--disable-sync",
          "--user-data-dir=" + profile.string(),
          "--virtual-time-budget=10000",
          fmt::format("--window-size={},{}", kScreenWidthPx, kScreenHeightPx)};
}

// What the page's load script recorded on <body> (report/html_report.cpp): images
// loaded, the viewport, and the viewport box of every data-key element.
struct LoadedPage {
  std::string images;  // "loaded/total"
  int viewport_w = 0, viewport_h = 0;
  std::multimap<std::string, std::pair<int, int>> boxes;  // key -> (top, bottom) px
};

LoadedPage DumpDom(const std::string& chromium, const fs::path& profile, const std::string& url) {
  auto flags = ChromiumFlags(chromium, profile);
  flags.push_back("--dump-dom");
  flags.push_back(url);
  const ProcessResult dom = RunProcess(flags);
  EXPECT_EQ(dom.exit_code, 0) << dom.output.substr(0, 2000);
  LoadedPage page;
  std::smatch m;
  if (!std::regex_search(dom.output, m, std::regex("<body([^>]*)>"))) {
    ADD_FAILURE() << "no <body> in the dumped DOM: " << dom.output.substr(0, 2000);
    return page;
  }
  const std::string body = m[1];
  if (std::regex_search(body, m, std::regex("data-images-loaded=\"(\\d+/\\d+)\"")))
    page.images = m[1];
  if (std::regex_search(body, m, std::regex("data-viewport=\"(\\d+)x(\\d+)\""))) {
    page.viewport_w = std::stoi(m[1]);
    page.viewport_h = std::stoi(m[2]);
  }
  if (std::regex_search(body, m, std::regex("data-key-boxes=\"([^\"]*)\""))) {
    const std::string list = m[1];
    const std::regex item("([a-z]+):(-?\\d+):(-?\\d+)");
    for (auto it = std::sregex_iterator(list.begin(), list.end(), item);
         it != std::sregex_iterator(); ++it)
      page.boxes.emplace((*it)[1], std::pair{std::stoi((*it)[2]), std::stoi((*it)[3])});
  }
  EXPECT_FALSE(page.images.empty()) << "the page's load script did not run: " << body;
  return page;
}

// Every key must be shown, and each of its elements lie wholly within the first screen:
// the top 800 px, and the window's viewport (headless Chromium may keep some of the
// window for itself).
void ExpectOnFirstScreen(const LoadedPage& page, const std::vector<std::string>& keys) {
  EXPECT_EQ(page.viewport_w, kScreenWidthPx);
  ASSERT_GT(page.viewport_h, 400) << "a viewport too small to judge";
  const int screen = std::min(kScreenHeightPx, page.viewport_h);
  for (const auto& key : keys) {
    const auto [begin, end] = page.boxes.equal_range(key);
    EXPECT_NE(begin, end) << "no element shows the " << key;
    for (auto it = begin; it != end; ++it) {
      EXPECT_GE(it->second.first, 0) << key;
      EXPECT_LE(it->second.second, screen) << key << " ends at " << it->second.second
                                           << " px, below the first screen (" << screen << " px)";
    }
  }
}

class ReportBrowser : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto found = FindOnPath("chromium");
    if (!found) GTEST_SKIP() << "chromium is not installed (apt-get install -y chromium)";
    if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot is not installed (needed for the plots)";
    chromium_ = *found;
    root_ = fs::temp_directory_path() /
            fmt::format("hhadp_report_browser_{}_{}", ::getpid(),
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override {
    if (!root_.empty()) fs::remove_all(root_);
  }
  std::string chromium_;
  fs::path root_;
};

// An evaluation: the comparison of methods leads, the plots load.
TEST_F(ReportBrowser, EvaluationRendersEveryImageAndLeadsWithTheComparison) {
  const fs::path run = root_ / "run";
  fs::create_directories(run);
  {
    std::ofstream r(run / "runs.csv");
    r << "method,run,objective_kN2\n";
    for (int i = 0; i < 20; ++i) r << "lcs," << i << "," << 4.7e4 + 211 * (i % 9) << "\n";
    for (int i = 0; i < 20; ++i) r << "ics," << i << "," << 5.2e4 + 173 * (i % 5) << "\n";
    std::ofstream e(run / "evaluation.csv");
    e << "method,spec,model,runs,mean_objective_kN2,max_objective_kN2,min_objective_kN2,"
         "std_objective_kN2,mean_rms_coupler_kN,mean_peak_coupler_kN,max_peak_coupler_kN,"
         "runs_with_speed_violation,speed_violation_epochs,min_speed_margin_kmh,"
         "mean_arrival_time_s,max_arrival_time_s,late_runs,mean_notch_changes,rule_violations,"
         "fallbacks\n"
         "lcs,lcs,group,20,47843.2,48688.1,47000.3,612.77,12.1,300.3,400.44,0,0,1.2,612.3,618.9,"
         "0,14.15,0,0\n"
         "ics,ics,group,20,52346.0,52692.2,52000.7,245.1,13.1,320.3,410.1,1,2,-0.4,590.2,598.7,"
         "0,5.2,2,0\n";
    std::ofstream c(run / "convergence_adp.csv");
    c << "iteration,objective_kN2,moving_average_kN2\n";
    for (int i = 1; i <= 500; ++i) c << i << "," << 4e4 + 1e6 / i << "," << 4e4 + 1e6 / i << "\n";
  }
  ReportOptions o;
  o.dir = run.string();
  const ReportFiles files = WriteReport(o);
  ASSERT_EQ(files.images.size(), 2u);  // distribution + convergence drawn by the report
  // Self-contained: move the directory; only the copy exists when the browser opens it.
  const fs::path moved = root_ / "copied";
  fs::rename(run, moved);
  const std::string url = "file://" + (moved / "report.html").string();

  const LoadedPage page = DumpDom(chromium_, root_ / "profile-dom", url);
  EXPECT_EQ(page.images, "2/2");
  ExpectOnFirstScreen(page, {"objective", "peak", "arrival", "violations"});

  auto flags = ChromiumFlags(chromium_, root_ / "profile-shot");
  const fs::path shot = root_ / "shot.png";
  flags.push_back("--screenshot=" + shot.string());
  flags.push_back(url);
  const ProcessResult s = RunProcess(flags);
  ASSERT_EQ(s.exit_code, 0) << s.output.substr(0, 2000);
  ASSERT_TRUE(fs::exists(shot));
  EXPECT_GT(fs::file_size(shot), 30000u);  // tables and a plot, not a blank page
}

// A training run as `hhadp train` leaves it, with its long summary.json: the key figures
// lead, the configuration is folded away below the plots.
TEST_F(ReportBrowser, TrainingRunShowsTheKeyFiguresOnTheFirstScreen) {
  const fs::path run = root_ / "train";
  const ProcessResult train =
      RunProcess({std::string(HHADP_BINARY_DIR) + "/hhadp", "--quiet", "train", "--scenario",
                  std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml", "--workers", "0",
                  "--iterations", "200", "--out", run.string()});
  ASSERT_EQ(train.exit_code, 0) << train.output;
  ReportOptions o;
  o.dir = run.string();
  const ReportFiles files = WriteReport(o);
  ASSERT_EQ(files.images.size(), 3u);  // convergence, trajectory, couplers
  std::ifstream in(files.html);
  std::ostringstream html;
  html << in.rdbuf();
  const size_t plots = html.str().find("<section id=\"plots\">");
  ASSERT_NE(plots, std::string::npos);
  EXPECT_LT(plots, html.str().find("<section id=\"configuration\">\n<h2>Configuration</h2>\n"
                                   "<details>"));

  const LoadedPage page = DumpDom(chromium_, root_ / "profile", "file://" + files.html);
  EXPECT_EQ(page.images, "3/3");
  ExpectOnFirstScreen(page, {"objective", "peak", "arrival", "violations", "notches"});
}

}  // namespace
}  // namespace hhadp::report
