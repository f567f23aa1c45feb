#include "tests/trainer/rule_safety.h"

namespace hhadp {
namespace {

TEST(RulePoliciesSlow, LcsSafeOnCase2Over100Seeds) {
  testing::ExpectRuleSafeOnCase2(RuleKind::kLcs, 100);
}
TEST(RulePoliciesSlow, IcsSafeOnCase2Over100Seeds) {
  testing::ExpectRuleSafeOnCase2(RuleKind::kIcs, 100);
}

}  // namespace
}  // namespace hhadp
