#pragma once
// LCS/ICS on Case 2 over many disturbance seeds: zero speed-limit violations, on time.
#include <gtest/gtest.h>

#include "common/rule_policies.h"
#include "common/scenario.h"
#include "common/simulator.h"

namespace hhadp::testing {

inline void ExpectRuleSafeOnCase2(RuleKind kind, int seeds) {
  const Scenario sc = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case2.toml");
  const GroupModel model(sc);
  RulePolicy policy(kind, RulePolicyOptions{});
  for (int s = 1; s <= seeds; ++s) {
    TripOptions o;
    o.seed = static_cast<std::uint64_t>(s);
    o.keep_records = false;
    const TripSummary t = RunTrip(model, policy, o);
    EXPECT_EQ(t.speed_violation_epochs, 0) << policy.name() << " seed " << s;
    EXPECT_TRUE(t.arrived) << policy.name() << " seed " << s;
    EXPECT_LE(t.arrival_time_s, sc.trip.trip_time_s) << policy.name() << " seed " << s;
    EXPECT_TRUE(t.legal()) << policy.name() << " seed " << s << ": "
                           << (t.violations.empty() ? "" : t.violations[0].detail);
    EXPECT_GE(t.min_speed_margin_mps, 0.0);
  }
}

}  // namespace hhadp::testing
