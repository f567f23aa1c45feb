// Opens a generated report in headless Chromium: it must render and every image load.
#include <filesystem>
#include <fstream>
#include <regex>

#include <gtest/gtest.h>

#include "report/gnuplot.h"
#include "report/html_report.h"
#include "report/plots.h"

namespace hhadp::report {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> ChromiumFlags(const fs::path& profile) {
  return {"--headless",
          "--no-sandbox",
          "--disable-gpu",
          "--disable-quic",
          "--no-first-run",
          "--disable-background-networking",
          "--disable-component-update",
          "--disable-sync",
          "--user-data-dir=" + profile.string(),
          "--virtual-time-budget=10000"};
}

TEST(ReportBrowser, RendersAndEveryImageLoads) {
  const auto chromium = FindOnPath("chromium");
  if (!chromium) GTEST_SKIP() << "chromium is not installed (apt-get install -y chromium)";
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot is not installed (needed for the plots)";
  const fs::path root = fs::temp_directory_path() / "hhadp_report_browser";
  fs::remove_all(root);
  const fs::path run = root / "run";
  fs::create_directories(run);
  {
    std::ofstream r(run / "runs.csv");
    r << "method,run,objective_kN2\n";
    for (int i = 0; i < 20; ++i) r << "lcs," << i << "," << 4.7e4 + 211 * (i % 9) << "\n";
    for (int i = 0; i < 20; ++i) r << "ics," << i << "," << 5.2e4 + 173 * (i % 5) << "\n";
    std::ofstream c(run / "convergence_adp.csv");
    c << "iteration,objective_kN2,moving_average_kN2\n";
    for (int i = 1; i <= 500; ++i) c << i << "," << 4e4 + 1e6 / i << "," << 4e4 + 1e6 / i << "\n";
  }
  ReportOptions o;
  o.dir = run.string();
  const ReportFiles files = WriteReport(o);
  ASSERT_EQ(files.images.size(), 2u);  // distribution + convergence drawn by the report
  // Self-contained: move the directory; only the copy exists when the browser opens it.
  const fs::path moved = root / "copied";
  fs::rename(run, moved);
  const std::string url = "file://" + (moved / "report.html").string();

  auto flags = ChromiumFlags(root / "profile-dom");
  flags.insert(flags.begin(), *chromium);
  flags.push_back("--dump-dom");
  flags.push_back(url);
  const ProcessResult dom = RunProcess(flags);
  ASSERT_EQ(dom.exit_code, 0) << dom.output.substr(0, 2000);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(dom.output, m, std::regex("data-images-loaded=\"(\\d+)/(\\d+)\"")))
      << "the page's load script did not run";
  EXPECT_EQ(m[1].str(), "2");
  EXPECT_EQ(m[2].str(), "2");
  EXPECT_NE(dom.output.find("Monte Carlo"), std::string::npos);

  flags = ChromiumFlags(root / "profile-shot");
  flags.insert(flags.begin(), *chromium);
  const fs::path shot = root / "shot.png";
  flags.push_back("--window-size=1280,1800");
  flags.push_back("--screenshot=" + shot.string());
  flags.push_back(url);
  const ProcessResult s = RunProcess(flags);
  ASSERT_EQ(s.exit_code, 0) << s.output.substr(0, 2000);
  ASSERT_TRUE(fs::exists(shot));
  EXPECT_GT(fs::file_size(shot), 50000u);  // tables and plots, not a blank page
  fs::remove_all(root);
}

}  // namespace
}  // namespace hhadp::report
