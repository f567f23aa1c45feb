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

// A policy that picks a uniformly random legal action (OpenSpiel-style random play).
class RandomLegal : public Policy {
 public:
  explicit RandomLegal(std::uint64_t seed) : stream_(seed, 0, Stream::kTest) {}
  std::string name() const override { return "random"; }
  void Reset() override { draws_ = 0; }
  NotchAction Decide(const DecisionContext& ctx) override {
    const auto i =
        static_cast<size_t>(stream_.Uniform(draws_++) * static_cast<double>(ctx.allowed.size()));
    return ctx.allowed[std::min(i, ctx.allowed.size() - 1)];
  }

 private:
  RandomStream stream_;
  std::uint64_t draws_ = 0;
};

TEST(RandomPlay, GroupModelNoNanRulesHoldDeterministic) {
  for (const Scenario& s : {test::Case1(), test::Case2()}) {
    const GroupModel m(s);
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      RandomLegal p1(seed), p2(seed);
      TripOptions opt;
      opt.seed = seed;
      const TripSummary a = RunTrip(m, p1, opt);
      const TripSummary b = RunTrip(m, p2, opt);
      EXPECT_EQ(a.objective_N2, b.objective_N2);
      EXPECT_TRUE(std::isfinite(a.objective_N2));
      // Random play brakes hard and often stalls (no release below 35 km/h): it
      // must either arrive or end in a stall, never just stop.
      EXPECT_TRUE(a.arrived || a.stalled);
      EXPECT_GT(a.epochs, 10);
      for (const auto& rec : a.records) {
        for (double v : rec.speed_mps) ASSERT_TRUE(std::isfinite(v));
        for (double f : rec.coupler_N) ASSERT_TRUE(std::isfinite(f));
      }
      for (const auto& v : a.violations)
        EXPECT_TRUE(v.rule == Rule::kSpeedLimit || v.rule == Rule::kArrival)
            << "random legal play broke " << RuleName(v.rule) << " at epoch " << v.epoch;
    }
  }
}

}  // namespace
}  // namespace hhadp
