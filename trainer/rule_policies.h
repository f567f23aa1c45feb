#pragma once
// The baseline strategies the paper compares with (MODEL.md §7): LCS (the lead
// group decides, every group copies it) and ICS (each group decides on its own
// speed and its own stretch of track). Both are threshold rules with look-ahead:
// a release is allowed only if the predicted coasting speed over the air-filled
// time σ (plus the re-application build-up) stays under the limits ahead.
#include <string>

#include "common/policy.h"

namespace hhadp {

struct RulePolicyOptions {
  // Apply the lightest notch when the speed is within this of the lowest limit
  // over the look-ahead distance in front of the group.
  double apply_margin_kmh = 4.0;
  // Release only if the predicted coasting peak stays this far under the limits.
  double release_margin_kmh = 1.5;
  // With a notch held past τ, go one notch deeper when within this of the limit.
  double deepen_margin_kmh = 1.0;
  // Release (when allowed) before the speed falls to min release speed + this.
  double low_speed_margin_kmh = 3.0;
  // How far ahead of the group's head the apply rule looks for a lower limit.
  double lookahead_m = 600.0;
  void Validate() const;  // throws InputError naming the bad field
};

enum class RuleKind { kLcs, kIcs };

class RulePolicy : public Policy {
 public:
  RulePolicy(RuleKind kind, RulePolicyOptions options);
  std::string name() const override { return kind_ == RuleKind::kLcs ? "lcs" : "ics"; }
  NotchAction Decide(const DecisionContext& ctx) override;

  // Notch one group's rule asks for, judged on group g's speed and track.
  int GroupDecision(const DecisionContext& ctx, int g, const NotchAction& others) const;

 private:
  // Lowest predicted margin (m/s) of group g if it releases now while the others
  // follow `others`, coasting for σ and then re-applying the lightest notch.
  double CoastingMargin_mps(const DecisionContext& ctx, int g, const NotchAction& others) const;
  RuleKind kind_;
  RulePolicyOptions opt_;
};

}  // namespace hhadp
