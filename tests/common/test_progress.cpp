#include "common/progress.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "common/error.h"

namespace hhadp {
namespace {

// A fake clock and a memory stream, so lines and timing are exact.
struct Harness {
  double now_s = 100.0;
  char* buffer = nullptr;
  size_t size = 0;
  std::FILE* stream = open_memstream(&buffer, &size);
  ~Harness() {
    std::fclose(stream);
    std::free(buffer);
  }
  std::string text() {
    std::fflush(stream);
    return std::string(buffer, size);
  }
  ProgressOptions Options(ProgressMode mode) {
    ProgressOptions o;
    o.total = 100;
    o.label = "test";
    o.mode = mode;
    o.stream = stream;
    o.plain_interval_s = 10.0;
    o.live_interval_s = 0.5;
    o.moving_average_window = 4;
    o.clock_s = [this] { return now_s; };
    return o;
  }
};

TEST(Progress, RateEtaAndMovingAverage) {
  Harness h;
  Progress p(h.Options(ProgressMode::kPlain));
  for (int i = 1; i <= 20; ++i) {
    h.now_s += 0.5;  // 2 items per second
    p.Update(i, static_cast<double>(i));
  }
  const ProgressSnapshot s = p.Snapshot();
  EXPECT_EQ(s.done, 20);
  EXPECT_NEAR(s.rate_per_s, 2.0, 1e-9);
  EXPECT_NEAR(s.eta_s, 40.0, 1e-9);                      // 80 left at 2/s
  EXPECT_NEAR(s.objective_moving_average, 18.5, 1e-12);  // mean of 17..20
  EXPECT_DOUBLE_EQ(s.objective, 20.0);
}

TEST(Progress, PlainLinesArePeriodicAndFinishPrintsOnce) {
  Harness h;
  Progress p(h.Options(ProgressMode::kPlain));
  for (int i = 1; i <= 100; ++i) {
    h.now_s += 1.0;
    p.Update(i, 5.0);
  }
  p.Finish();
  p.Finish();
  const std::string out = h.text();
  long lines = 0;
  for (char c : out) lines += c == '\n';
  // First update, then every 10 s over 100 s, then the final line.
  EXPECT_GE(lines, 10);
  EXPECT_LE(lines, 12);
  EXPECT_EQ(out.find('\r'), std::string::npos);
  EXPECT_NE(out.find("100/100 (100.0%)"), std::string::npos);
  EXPECT_NE(out.find("done in 1 min 40 s"), std::string::npos);
}

TEST(Progress, LiveLineRewritesWithCarriageReturn) {
  Harness h;
  Progress p(h.Options(ProgressMode::kLive));
  for (int i = 1; i <= 10; ++i) {
    h.now_s += 1.0;
    p.Update(i);
  }
  p.Finish();
  const std::string out = h.text();
  EXPECT_GE(std::count(out.begin(), out.end(), '\r'), 10);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1);
}

TEST(Progress, QuietAndWarnLevelSilenceTheTerminal) {
  for (int variant = 0; variant < 2; ++variant) {
    Harness h;
    ProgressOptions o = h.Options(ProgressMode::kAuto);
    if (variant == 0)
      o.quiet = true;
    else
      o.log_level = "warn";
    Progress p(o);
    EXPECT_EQ(p.mode(), ProgressMode::kOff);
    p.Update(50, 1.0);
    p.Finish();
    EXPECT_EQ(h.text(), "");
  }
}

TEST(Progress, AutoModeIsPlainWhenNotATerminal) {
  Harness h;  // a memory stream is never a terminal
  Progress p(h.Options(ProgressMode::kAuto));
  EXPECT_EQ(p.mode(), ProgressMode::kPlain);
}

TEST(Progress, JsonLinesGoToTheFileEvenWhenQuiet) {
  Harness h;
  const auto path = std::filesystem::temp_directory_path() / "hhadp_progress_test.jsonl";
  std::filesystem::remove(path);
  {
    ProgressOptions o = h.Options(ProgressMode::kJson);
    o.quiet = true;
    o.json_path = path.string();
    o.label = "lab\"el";
    Progress p(o);
    h.now_s += 1.0;
    p.Update(10, 2.5);
    p.Finish();
  }
  std::ifstream in(path);
  std::string first, last, line;
  std::getline(in, first);
  while (std::getline(in, line)) last = line;
  EXPECT_NE(first.find("\"event\":\"progress\""), std::string::npos) << first;
  EXPECT_NE(first.find("\"source\":\"lab\\\"el\""), std::string::npos) << first;
  EXPECT_NE(first.find("\"done\":10"), std::string::npos) << first;
  EXPECT_NE(last.find("\"event\":\"finished\""), std::string::npos) << last;
  EXPECT_EQ(h.text(), "");
  std::filesystem::remove(path);
}

TEST(Progress, JsonFileBesidesThePlainLines) {
  Harness h;
  const auto path = std::filesystem::temp_directory_path() / "hhadp_progress_test_besides.jsonl";
  std::filesystem::remove(path);
  {
    ProgressOptions o = h.Options(ProgressMode::kPlain);
    o.json_path = path.string();
    Progress p(o);
    EXPECT_EQ(p.mode(), ProgressMode::kPlain);
    for (int i = 1; i <= 30; ++i) {
      h.now_s += 1.0;
      p.Update(i, 1.0);
    }
    p.Finish();
  }
  std::ifstream in(path);
  long json_lines = 0;
  std::string line, last;
  while (std::getline(in, line)) {
    ++json_lines;
    last = line;
  }
  EXPECT_GE(json_lines, 3);  // first update, every 10 s, the end
  EXPECT_LE(json_lines, 5);
  EXPECT_NE(last.find("\"event\":\"finished\""), std::string::npos) << last;
  EXPECT_NE(h.text().find("30/100 (30.0%)"), std::string::npos) << h.text();
  EXPECT_EQ(h.text().find('{'), std::string::npos) << "no JSON on the terminal";
  std::filesystem::remove(path);
}

TEST(Progress, QuietKeepsTheJsonFileBesidesATerminalMode) {
  Harness h;
  const auto path = std::filesystem::temp_directory_path() / "hhadp_progress_test_quiet.jsonl";
  std::filesystem::remove(path);
  {
    ProgressOptions o = h.Options(ProgressMode::kAuto);
    o.quiet = true;
    o.json_path = path.string();
    Progress p(o);
    EXPECT_EQ(p.mode(), ProgressMode::kOff);
    p.Update(1, 1.0);
    p.Finish();
  }
  EXPECT_EQ(h.text(), "");
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  EXPECT_NE(first.find("\"done\":1"), std::string::npos) << first;
  std::filesystem::remove(path);
}

TEST(Progress, ResetMovingAverageStartsAfresh) {
  Harness h;
  Progress p(h.Options(ProgressMode::kOff));
  for (int i = 1; i <= 4; ++i) p.Update(i, 100.0);
  p.ResetMovingAverage();
  p.Update(5, 2.0);
  p.Update(6, 4.0);
  const ProgressSnapshot s = p.Snapshot();
  EXPECT_DOUBLE_EQ(s.objective_moving_average, 3.0);
  EXPECT_EQ(s.done, 6);
}

TEST(ProgressLogging, LevelsAreCheckedAndQuietMeansWarn) {
  EXPECT_THROW(logging::Configure("loud"), InputError);
  logging::Configure("debug");
  EXPECT_TRUE(logging::DebugEnabled());
  logging::Configure("debug", /*quiet=*/true);
  EXPECT_FALSE(logging::DebugEnabled());
  logging::Configure("info");
  EXPECT_FALSE(logging::DebugEnabled());
}

TEST(Progress, AbandonedProgressPrintsNoSummary) {
  Harness h;
  {
    Progress p(h.Options(ProgressMode::kPlain));
    h.now_s += 1.0;
    p.Update(1);
  }
  EXPECT_EQ(h.text().find("done in"), std::string::npos);
}

TEST(Progress, FormatDuration) {
  EXPECT_EQ(FormatDuration(12.4), "12 s");
  EXPECT_EQ(FormatDuration(185), "3 min 05 s");
  EXPECT_EQ(FormatDuration(3720), "1 h 02 min");
  EXPECT_EQ(FormatDuration(NAN), "?");
}

TEST(Progress, RejectsBadOptions) {
  ProgressOptions o;
  o.moving_average_window = 0;
  EXPECT_THROW(Progress{o}, InputError);
  o = ProgressOptions{};
  o.total = -1;
  EXPECT_THROW(Progress{o}, InputError);
}

}  // namespace
}  // namespace hhadp
