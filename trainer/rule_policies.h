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
  // Apply the lightest notch when waiting one more epoch and then applying it would
  // leave less than this margin to the limits (worst-case disturbance, model look-ahead).
  double apply_margin_kmh = 1.0;
  // Release only if the predicted coasting peak stays this far under the limits.
  double release_margin_kmh = 1.5;
  // With a notch held past τ, go one notch deeper when holding it over the look-ahead
  // horizon would leave less than this margin.
  double deepen_margin_kmh = 0.5;
  // Release (when allowed) before the speed falls to min release speed + this.
  double low_speed_margin_kmh = 3.0;
  // Look-ahead horizon of the apply and deepen predictions.
  double lookahead_s = 60.0;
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
  // Lowest predicted margin (m/s) of the watched groups (LCS: all; ICS: group g) under
  // the worst-case disturbance when the controlled groups (LCS: all; ICS: g) follow
  // notch `first` for `first_s` seconds and then `then`, the others `others`, over
  // `horizon_s` seconds.
  double PlanMargin_mps(const DecisionContext& ctx, int g, const NotchAction& others, int first,
                        double first_s, int then, double horizon_s) const;
  RuleKind kind_;
  RulePolicyOptions opt_;
};

}  // namespace hhadp
