#include "tests/trainer/rule_safety.h"

namespace hhadp {
namespace {

TEST(RulePolicies, LcsSafeOnCase2Over20Seeds) {
  testing::ExpectRuleSafeOnCase2(RuleKind::kLcs, 20);
}
TEST(RulePolicies, IcsSafeOnCase2Over20Seeds) {
  testing::ExpectRuleSafeOnCase2(RuleKind::kIcs, 20);
}

TEST(RulePolicies, LcsSafeOnCase1) {
  const Scenario sc = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml");
  const GroupModel model(sc);
  RulePolicy lcs(RuleKind::kLcs, RulePolicyOptions{});
  const TripSummary t = RunTrip(model, lcs, TripOptions{});
  EXPECT_TRUE(t.legal());
  EXPECT_LE(t.arrival_time_s, 550.0);
}

}  // namespace
}  // namespace hhadp
