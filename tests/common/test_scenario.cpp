#include <gtest/gtest.h>

#include <fstream>

#include "common/error.h"
#include "common/scenario.h"
#include "scenario_fixtures.h"

namespace hhadp {
namespace {

// Replaces the first occurrence of `from` (which must exist) by `to`.
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string Base() {
  return R"(
[case]
route_length_m = 10000.0
initial_speed_kmh = 60.0
trip_time_s = 550.0
[[track.grade]]
from_m = 0.0
to_m = 13000.0
grade_permille = -12.0
[[track.speed_limit]]
from_m = 0.0
to_m = 13000.0
speed_limit_kmh = 80.0
)";
}

// Expects ParseScenario to fail with a message containing every fragment.
void ExpectError(const std::string& toml, std::initializer_list<std::string> fragments) {
  try {
    ParseScenario(toml, "bad.toml");
    FAIL() << "no error for:\n" << toml;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "error must be one line: " << msg;
    EXPECT_EQ(msg.rfind("bad.toml", 0), 0u) << msg;
    for (const auto& f : fragments)
      EXPECT_NE(msg.find(f), std::string::npos) << f << " not in: " << msg;
  }
}

TEST(Scenario, CaseFilesMatchModelMd) {
  const Scenario c1 = test::Case1();
  EXPECT_EQ(c1.train.vehicles(), 220);
  EXPECT_NEAR(c1.train.total_mass_kg(), 22336e3, 1e-6);
  EXPECT_NEAR(c1.train.train_length_m(), 2891.0, 1e-9);
  EXPECT_EQ(c1.epochs(), 275);
  EXPECT_DOUBLE_EQ(c1.trip.disturbance_max_mps2, 0.0);
  const Scenario c2 = test::Case2();
  EXPECT_EQ(c2.epochs(), 325);
  EXPECT_DOUBLE_EQ(c2.trip.disturbance_max_mps2, 0.05);
  EXPECT_EQ(c2.track.grade_permille.size(), 5u);
  EXPECT_EQ(c2.track.curve_radius_m.size(), 2u);
  EXPECT_NEAR(c2.track.speed_limit_mps[3].value, kmh_to_mps(65.0), 1e-12);
  EXPECT_NE(c1.hash, c2.hash);
  EXPECT_EQ(c1.hash.size(), 64u);
}

TEST(Scenario, DefaultsOverridable) {
  const Scenario s = ParseScenario(Base() + "[train]\nwagon_mass_kg = 20000.0\n", "x.toml");
  EXPECT_DOUBLE_EQ(s.train.wagon_mass_kg, 20000.0);
  EXPECT_DOUBLE_EQ(s.train.locomotive_mass_kg, 184e3);
}

TEST(Scenario, ResolvedTomlRoundTrips) {
  const Scenario c2 = test::Case2();
  const Scenario again = ParseScenario(ScenarioToToml(c2), "resolved.toml");
  EXPECT_EQ(again.hash, c2.hash);
  EXPECT_EQ(ScenarioToToml(again), ScenarioToToml(c2));
}

TEST(Scenario, MissingKey) {
  ExpectError(Replace(Base(), "trip_time_s = 550.0\n", ""),
              {"missing required key", "case.trip_time_s"});
  ExpectError("[case]\nroute_length_m = 1.0\n", {"missing required key"});
}

TEST(Scenario, UnknownKey) {
  ExpectError(Base() + "[train]\nwagon_mas_kg = 1.0\n", {"unknown key", "train.wagon_mas_kg"});
  ExpectError(Base() + "[trian]\n", {"unknown key", "trian"});
}

TEST(Scenario, WrongType) {
  ExpectError(Base() + "[train]\nwagon_mass_kg = \"heavy\"\n",
              {"train.wagon_mass_kg", "heavy", "expected a number"});
  ExpectError(Base() + "[train]\nlocomotives = 4.5\n", {"train.locomotives", "integer"});
  ExpectError(Base() + "[brake]\necp = 1\n", {"brake.ecp", "true or false"});
}

TEST(Scenario, NonPositiveMassOrLength) {
  ExpectError(Base() + "[train]\nwagon_mass_kg = -5.0\n", {"train.wagon_mass_kg = -5", "> 0"});
  ExpectError(Base() + "[train]\nlocomotive_mass_kg = 0\n", {"train.locomotive_mass_kg = 0"});
  ExpectError(Base() + "[train]\nwagon_length_m = 0.0\n", {"train.wagon_length_m = 0"});
}

TEST(Scenario, TrackTables) {
  const std::string unsorted =
      Replace(Base(), "[[track.grade]]\nfrom_m = 0.0\nto_m = 13000.0\ngrade_permille = -12.0",
              "[[track.grade]]\nfrom_m = 5000.0\nto_m = 13000.0\ngrade_permille = -12.0\n"
              "[[track.grade]]\nfrom_m = 0.0\nto_m = 5000.0\ngrade_permille = -10.0");
  ExpectError(unsorted, {"track.grade[1]", "overlaps or is not sorted"});
  const std::string overlap =
      Replace(Base(), "[[track.grade]]\nfrom_m = 0.0\nto_m = 13000.0\ngrade_permille = -12.0",
              "[[track.grade]]\nfrom_m = 0.0\nto_m = 6000.0\ngrade_permille = -12.0\n"
              "[[track.grade]]\nfrom_m = 5000.0\nto_m = 13000.0\ngrade_permille = -10.0");
  ExpectError(overlap, {"track.grade[1]", "from_m = 5000"});
  const std::string gap =
      Replace(Base(), "[[track.grade]]\nfrom_m = 0.0\nto_m = 13000.0\ngrade_permille = -12.0",
              "[[track.grade]]\nfrom_m = 0.0\nto_m = 4000.0\ngrade_permille = -12.0\n"
              "[[track.grade]]\nfrom_m = 5000.0\nto_m = 13000.0\ngrade_permille = -10.0");
  ExpectError(gap, {"track.grade[1]", "gap"});
  ExpectError(Replace(Base(), "to_m = 13000.0\ngrade", "to_m = 12000.0\ngrade"),
              {"track.grade", "must cover route + train length", "12891"});
  ExpectError(Base() + "[[track.curve]]\nfrom_m = 10.0\nto_m = 20.0\nradius_m = -3.0\n",
              {"track.curve[0]", "> 0"});
}

TEST(Scenario, UnknownNotch) {
  ExpectError(Base() + "[brake]\nnotches_kPa = [0, 55]\n",
              {"brake.notches_kPa[1] = 55", "unknown notch"});
  ExpectError(Base() + "[brake]\nnotches_kPa = [10, 50]\n", {"brake.notches_kPa[0]", "release"});
}

TEST(Scenario, TripTimeTooShort) {
  ExpectError(Replace(Base(), "trip_time_s = 550.0", "trip_time_s = 400.0"),
              {"case.trip_time_s = 400", "too short", "450.0"});
}

TEST(Scenario, SizesThatWouldExhaustMemoryAreRefused) {
  ExpectError(Replace(Base(), "route_length_m = 10000.0", "route_length_m = 1e13"),
              {"case.route_length_m = 10000000000000", "at most"});
  ExpectError(Replace(Base(), "trip_time_s = 550.0", "trip_time_s = 1e12"),
              {"case.trip_time_s = 1000000000000", "decision epochs"});
  ExpectError(Base() + "[train]\nlocomotives = 12\n",
              {"train.locomotives = 12", "between 1 and 8"});
}

TEST(Scenario, InitialSpeedOverLimit) {
  ExpectError(Replace(Base(), "initial_speed_kmh = 60.0", "initial_speed_kmh = 90.0"),
              {"case.initial_speed_kmh = 90", "speed limit"});
}

TEST(Scenario, SyntaxErrorNamesLine) {
  ExpectError("[case\nroute_length_m = 1\n", {"bad.toml:1", "TOML syntax error"});
}

// Found by FuzzScenario: toml++'s debug assertions aborted on these table headers.
TEST(Scenario, TableHeadersWithoutAKeyAreInputErrors) {
  for (const std::string text : {"[[[", "[[[a]]]", "[[ [", "[ =", "[[ #", "[[\n", "[a]\n[.b]"})
    EXPECT_THROW(ParseScenario(text, "bad.toml"), InputError) << text;
}

// Found by FuzzScenario: toml++ reached undefined behaviour classifying these characters.
TEST(Scenario, NonAsciiOutsideStringsIsAnInputError) {
  for (const std::string text : {"\xcc\xaa", "[case]\nroute_length_m = 1.0\xc3\x9c",
                                 "[scenario]\ndescription = \"\"\"\\\n  \xc2\xa7\"\"\"",
                                 "[scenario]\ndescription = \"\"\"\\\xc3\x9c\"\"\""})
    EXPECT_THROW(ParseScenario(text, "bad.toml"), InputError) << text;
  // Inside strings and comments non-ASCII text is fine.
  const std::string base = Base();
  EXPECT_EQ(ParseScenario("# Zug \xc3\x9c\n[scenario]\nname = \"Zug \xc3\x9c \xc2\xa7\"\n"
                          "description = \"\"\"\xc2\xa7\n\xc3\x9c\"\"\"\n" +
                              base,
                          "ok.toml")
                .name,
            "Zug \xc3\x9c \xc2\xa7");
}

TEST(Scenario, MissingFile) {
  EXPECT_THROW(LoadScenario("/nonexistent/x.toml"), InputError);
}

}  // namespace
}  // namespace hhadp
