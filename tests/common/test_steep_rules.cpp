#include <gtest/gtest.h>

#include "common/brake_rules.h"
#include "common/random.h"
#include "common/simulator.h"
#include "common/steep.h"
#include "scenario_fixtures.h"

namespace hhadp {
namespace {

TEST(Definition1, Case1SteepWithLoadedWagonsNotWithTare) {
  Scenario s = test::Case1();
  auto sections = SteepSections(s);
  ASSERT_EQ(sections.size(), 1u);
  EXPECT_TRUE(sections[0].steep);
  EXPECT_GT(sections[0].acceleration_mps2, 0.02);
  s.train.wagon_mass_kg = 20e3;  // the paper's Table 1 (tare) mass
  sections = SteepSections(s);
  EXPECT_FALSE(sections[0].steep);
  EXPECT_LT(sections[0].acceleration_mps2, -0.1);  // MODEL.md §1: about −0.15 m/s²
}

TEST(Definition1, Case2MinusSixIsNotSteepOthersAre) {
  for (const auto& sec : SteepSections(test::Case2())) {
    if (sec.from_m >= 13000) continue;
    EXPECT_EQ(sec.steep, sec.grade_permille != -6.0) << sec.from_m << ".." << sec.to_m;
  }
}

class RulesTest : public ::testing::Test {
 protected:
  RuleParams params;
  BrakeRules rules{params, 1, 3, 2.0};
  const double fast = kmh_to_mps(60.0);
};

TEST_F(RulesTest, MinimumHold) {
  GroupRuleState g;
  EXPECT_EQ(rules.CheckGroup(g, 1, 0.0, fast), Rule::kNone);
  RuleState s;
  NotchAction a;
  a.notch[0] = 1;
  rules.Advance(s, a, 0.0);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 0, 58.0, fast), Rule::kMinHold);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 2, 58.0, fast), Rule::kMinHold);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 0, 60.0, fast), Rule::kNone);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 1, 30.0, fast), Rule::kNone);  // holding is fine
}

TEST_F(RulesTest, AirFilledTimeCountsFromLastBrakedEpoch) {
  RuleState s;
  NotchAction on, off;
  on.notch[0] = 1;
  for (double t = 0; t <= 58.0; t += 2.0) rules.Advance(s, on, t);  // braked epochs 0..58
  rules.Advance(s, off, 60.0);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 1, 186.0, fast), Rule::kAirFilledTime);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 1, 188.0, fast), Rule::kNone);  // 188 − 58 = 130
}

TEST_F(RulesTest, NoGraduatedReleaseAndMinReleaseSpeed) {
  RuleState s;
  NotchAction deep;
  deep.notch[0] = 2;
  rules.Advance(s, deep, 0.0);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 1, 100.0, fast), Rule::kGraduatedRelease);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 0, 100.0, kmh_to_mps(34.0)), Rule::kMinReleaseSpeed);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 0, 100.0, kmh_to_mps(36.0)), Rule::kNone);
  EXPECT_EQ(rules.CheckGroup(s.group[0], 3, 100.0, fast), Rule::kUnknownNotch);
}

TEST(Rules, EnumerateTiedAndUntied) {
  RuleParams p;
  BrakeRules untied(p, 4, 3, 2.0);
  RuleState s;
  std::array<double, kMaxGroups> v{};
  v.fill(kmh_to_mps(60.0));
  std::vector<NotchAction> out;
  untied.Enumerate(s, 0.0, v, out);
  EXPECT_EQ(out.size(), 81u);
  p.same_notch_all_groups = true;
  BrakeRules tied(p, 4, 3, 2.0);
  tied.Enumerate(s, 0.0, v, out);
  EXPECT_EQ(out.size(), 3u);
  NotchAction mixed;
  mixed.notch[1] = 1;
  EXPECT_EQ(tied.Check(s, mixed, 0.0, v), Rule::kSameNotch);
}

}  // namespace
}  // namespace hhadp
