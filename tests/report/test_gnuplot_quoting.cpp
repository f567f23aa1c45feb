// The gnuplot quoting helpers (report/gnuplot.h) and the scripts built with them: no
// text from outside the program may reach gnuplot where it substitutes commands
// (backquotes), macros (@name) or escapes.
#include <algorithm>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/scenario.h"
#include "report/csv_table.h"
#include "report/gnuplot.h"
#include "report/plots.h"

namespace hhadp::report {
namespace {

// Strings that would run a command or change the script if gnuplot interpreted them.
const std::vector<std::string> kHostile = {
    "c1 `touch x`",
    "system(\"touch x\")",
    "$(touch x)",
    "@macro",
    "'single' \"double\"",
    "it's `touch x`",
    "a\\",
    "\\\"`touch x`\\\"",
    "''`touch x`''",
    "line 1\nline 2 `touch x`\n",
    "^{sup}_{sub} @x {/Symbol a}",
    "",
};

// The value of a GnuplotString() expression read as gnuplot reads it, or nothing when
// the expression is anything but single-quoted strings joined by ."\n".
std::optional<std::string> Decode(const std::string& expr) {
  std::string value;
  size_t i = 0;
  auto quoted = [&]() {
    if (i >= expr.size() || expr[i] != '\'') return false;
    for (++i; i < expr.size(); ++i) {
      if (expr[i] != '\'') {
        value += expr[i];
      } else if (i + 1 < expr.size() && expr[i + 1] == '\'') {
        value += '\'';
        ++i;
      } else {
        ++i;
        return true;
      }
    }
    return false;  // unterminated
  };
  if (!quoted()) return std::nullopt;
  const std::string join = ".\"\\n\".";
  while (i < expr.size()) {
    if (expr.compare(i, join.size(), join) != 0) return std::nullopt;
    i += join.size();
    value += '\n';
    if (!quoted()) return std::nullopt;
  }
  return value;
}

TEST(GnuplotQuoting, SingleQuotesWithQuotesDoubled) {
  EXPECT_EQ(GnuplotString("c1 `touch x`"), "'c1 `touch x`'");
  EXPECT_EQ(GnuplotString("system(\"touch x\")"), "'system(\"touch x\")'");
  EXPECT_EQ(GnuplotString("$(touch x) @macro"), "'$(touch x) @macro'");
  EXPECT_EQ(GnuplotString("it's"), "'it''s'");
  EXPECT_EQ(GnuplotString("a\\"), "'a\\'");  // no escape processing in single quotes
  EXPECT_EQ(GnuplotString(""), "''");
  EXPECT_EQ(GnuplotString("a\nb"), "'a'.\"\\n\".'b'");
}

TEST(GnuplotQuoting, EveryHostileStringKeepsItsValue) {
  for (const std::string& s : kHostile) {
    const std::string expr = GnuplotString(s);
    EXPECT_EQ(Decode(expr), std::optional<std::string>(s)) << expr;
    EXPECT_EQ(expr.find('\n'), std::string::npos) << "one script line: " << expr;
  }
}

TEST(GnuplotQuoting, ControlCharactersBecomeSpaces) {
  const std::string s = std::string("a\tb\rc") + '\0' + "d\x7f" + "e\x1b[0m";
  EXPECT_EQ(GnuplotString(s), "'a b c d e [0m'");
}

TEST(GnuplotQuoting, CommentsCannotContinueOntoTheNextLine) {
  EXPECT_EQ(GnuplotComment("title `touch x`"), "title `touch x`");
  EXPECT_EQ(GnuplotComment("two\nlines\r"), "two lines");
  EXPECT_EQ(GnuplotComment("ends in a backslash\\"), "ends in a backslash");
  EXPECT_EQ(GnuplotComment("many \\\\ \\  "), "many");
  EXPECT_EQ(GnuplotComment("mid\\dle"), "mid\\dle");
}

// What gnuplot would interpret in a script beyond program text: backquotes, @ and
// `system` outside single quotes, double-quoted strings other than "\n", lines that
// continue onto the next. Comments and datablock bodies are skipped, as gnuplot skips
// them.
std::vector<std::string> LiveText(const std::string& script) {
  std::vector<std::string> found;
  std::istringstream in(script);
  std::string line;
  bool datablock = false;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::string where = fmt::format("line {}: {}", n, line);
    if (datablock) {
      datablock = line != "EOD";
      continue;
    }
    if (!line.empty() && line.back() == '\\') found.push_back("continued " + where);
    if (line.size() > 8 && line[0] == '$' && line.compare(line.size() - 7, 7, " << EOD") == 0)
      datablock = true;
    std::string outside;
    for (size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (c == '#') break;  // comment to the end of the line
      if (c == '\'') {
        for (++i; i < line.size(); ++i)
          if (line[i] == '\'' && !(i + 1 < line.size() && line[i + 1] == '\'' && ++i)) break;
        outside += ' ';
      } else if (c == '"') {
        std::string content;
        for (++i; i < line.size() && line[i] != '"'; ++i) {
          content += line[i];
          if (line[i] == '\\' && i + 1 < line.size()) content += line[++i];
        }
        if (content != "\\n") found.push_back("double-quoted \"" + content + "\" in " + where);
        outside += ' ';
      } else {
        outside += c;
      }
    }
    if (outside.find_first_of("`@") != std::string::npos ||
        outside.find("system") != std::string::npos)
      found.push_back("unquoted `, @ or system in " + where);
  }
  return found;
}

TEST(GnuplotQuoting, LiveTextFindsWhatTheOldQuotingLetThrough) {
  EXPECT_FALSE(LiveText("set title \"c1 `touch x`\"\n").empty());
  EXPECT_FALSE(LiveText("set title 'a' . `touch x`\n").empty());
  EXPECT_FALSE(LiveText("# comment \\\nset output 'x.png'\n").empty());
  EXPECT_FALSE(LiveText("set label 1 @macro\n").empty());
  EXPECT_TRUE(
      LiveText("set title 'a''b `x`'.\"\\n\".'c' # \"`x`\"\n$d << EOD\n`x`\nEOD\n").empty());
}

const char* kTrajectory =
    "epoch,time_s,distance_m,speed_kmh_g1,speed_kmh_g2,notch_kPa_g1,notch_kPa_g2,"
    "coupler_kN_c1,cost_kN2,peak_coupler_kN,speed_margin_kmh\n"
    "0,2,33.4,60.1,60.1,0,0,10,500,40,19.9\n"
    "1,4,66.9,60.3,60.3,50,50,15,700,45,-0.5\n";

TEST(GnuplotQuoting, ScriptsKeepOutsideTextInert) {
  for (const std::string& hostile : kHostile) {
    if (hostile.empty()) continue;
    SCOPED_TRACE(hostile);
    Scenario sc = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml");
    sc.name = hostile;
    PlotOptions o;
    o.scenario_name = hostile;
    std::string stem = "x " + hostile.substr(0, hostile.find('\n'));  // file names are quoted too
    std::replace(stem.begin(), stem.end(), '/', '_');                 // one path component
    o.stem = stem;
    std::vector<PlotScript> scripts;
    const CsvTable trip = ParseCsv(kTrajectory, "t.csv");
    scripts.push_back(TrajectoryScript(trip, &sc, o));
    scripts.push_back(CouplersScript({trip}, o));
    const std::string method = hostile.substr(0, hostile.find('\n'));  // one CSV cell
    scripts.push_back(DistributionScript(
        ParseCsv(fmt::format("method,objective_kN2\n{0},1\n{0},2\nlcs,3\n", method), "r.csv"), o));
    o.title = hostile;
    scripts.push_back(ConvergenceScript(
        {{hostile, ParseCsv("iteration,objective_kN2\n1,5\n2,4\n", "c.csv")}}, o));
    for (const PlotScript& s : scripts) {
      EXPECT_EQ(LiveText(s.text), std::vector<std::string>{}) << s.text;
      // The text is there, inert: not dropped to pass the check above.
      const std::string first = GnuplotString(hostile.substr(0, hostile.find('\n')));
      EXPECT_NE(s.text.find(first.substr(1, first.size() - 2)), std::string::npos) << s.text;
      EXPECT_NE(s.text.find("set termoption noenhanced"), std::string::npos);
    }
  }
}

}  // namespace
}  // namespace hhadp::report
