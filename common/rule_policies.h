#pragma once
// The baseline strategies the paper compares with (MODEL.md §7): LCS (the lead
// group decides, every group copies it) and ICS (each group decides on its own
// speed and its own stretch of track). Both are threshold rules with look-ahead:
// a release is allowed only if the predicted coasting speed over the air-filled
// time σ (plus the re-application build-up) stays under the limits ahead.
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "common/enum_names.h"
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

// The air rule (LCS or ICS) and, with train.dynamic_brake = "controlled", how the
// locomotives set their dynamic brake (MODEL.md §9; settings in [baselines]):
//   lcs, ics      every locomotive at the envelope (the paper);
//   lcs_sync_db   one level for all: the envelope while the air brake is released;
//                 while applied, the level that holds the lead at sync_db_margin_kmh
//                 under the lowest limit over the train and the next 500 m
//                 (synchronous DP);
//   lcs_fence     each locomotive offsets its group's line force around a base level;
//   lcs_const_db  every locomotive at const_db_fraction of F_max;
//   lcs_fence_damped  lcs_fence plus a damper on the slowest modes of the group chain
//                 (baselines.fence_mode_damping_Ns_per_m; the learner's split).
enum class RuleKind { kLcs, kIcs, kLcsSyncDb, kLcsFence, kLcsConstDb, kLcsFenceDamped };
inline constexpr EnumNameTable<RuleKind, 6> kRuleKindNames{
    {{RuleKind::kLcs, "lcs"},
     {RuleKind::kIcs, "ics"},
     {RuleKind::kLcsSyncDb, "lcs_sync_db"},
     {RuleKind::kLcsFence, "lcs_fence"},
     {RuleKind::kLcsConstDb, "lcs_const_db"},
     {RuleKind::kLcsFenceDamped, "lcs_fence_damped"}}};
constexpr const auto& EnumNames(RuleKind) {
  return kRuleKindNames;
}
// The rule a learner starts from (warm start) and a table policy falls back to where its
// table has no value: the paper's LCS, or with a controlled dynamic brake the damped
// fence, whose split the learner's choices use (the fence when no damper is set).
inline RuleKind LearnerBaseRule(const GroupModel& model) {
  return model.controlled_dynamic_brake() ? RuleKind::kLcsFenceDamped : RuleKind::kLcs;
}

// Whether the rule sets the dynamic brake (and so needs a controlled dynamic brake).
inline bool SetsDynamicBrake(RuleKind k) {
  return k == RuleKind::kLcsSyncDb || k == RuleKind::kLcsFence || k == RuleKind::kLcsConstDb ||
         k == RuleKind::kLcsFenceDamped;
}

// What the fence of a state depends on: each group's line force L (forward positive) and
// envelope, and the force of a damper on the group chain's slowest modes.
struct FenceFrame {
  int groups = 0;
  double f_max_N = 0.0;
  double mean_line_N = 0.0;
  std::array<double, kMaxGroups> line_N{};
  std::array<double, kMaxGroups> damper_N{};  // modal damper's force on group i (sums to 0)
  std::array<double, kMaxGroups> top_N{};     // envelope(v_i)
  double top_sum_N = 0.0;
};
// `mode_damping_Ns_per_m[k]`: gain c_k on mode k of GroupModel::modes() (slowest first);
// the damper brakes group i by Σ_k c_k (m_i / m̄) φ_ik q̇_k more, q̇_k = Σ_j m_j φ_jk v_j /
// Σ_j m_j φ_jk² the mode's velocity. It drives no other mode and leaves the total alone.
FenceFrame MakeFenceFrame(const GroupModel& model, const GroupState& state,
                          std::span<const double> mode_damping_Ns_per_m);

// Each locomotive's command (N) of the fence around `base_N` (MODEL.md §9) plus the
// frame's damper: targets t_i = base + L_i − mean L + damper_i, L the group's line force
// (forward positive). The rule's fence clips each t_i to [0, envelope(v_i)]; with
// `keep_total` the commands are instead the box-constrained least-squares fit to the
// targets whose sum is n·base (or every envelope when that is less): clip(t_i + λ) with
// one shift λ, so that a base of F_max is every locomotive at its envelope. The frame's
// form serves many bases at one state.
void FenceCommands(const FenceFrame& frame, double base_N, bool keep_total, NotchAction& action);
void FenceCommands(const GroupModel& model, const GroupState& state, double base_N,
                   std::span<const double> mode_damping_Ns_per_m, bool keep_total,
                   NotchAction& action);

class RulePolicy : public Policy {
 public:
  RulePolicy(RuleKind kind, RulePolicyOptions options);
  std::string name() const override { return std::string(ToString(kind_)); }
  NotchAction Decide(const DecisionContext& ctx) override;
  // The dynamic-brake commands the rule gives at a state for the notches of `action`
  // (every kind; lcs/ics: the envelope); nothing with the dynamic brake at "max".
  void DynamicBrake(const DecisionContext& ctx, NotchAction& action) const {
    DynamicBrakeOf(kind_, ctx, action);
  }

  // Notch one group's rule asks for, judged on group g's speed and track.
  int GroupDecision(const DecisionContext& ctx, int g, const NotchAction& others) const;

 private:
  // Lowest predicted margin (m/s) of the watched groups (LCS: all; ICS: group g) under
  // the worst-case disturbance when the controlled groups (LCS: all; ICS: g) follow
  // notch `first` for `first_s` seconds and then `then`, the others `others`, over
  // `horizon_s` seconds. The plan stops once the margin is below `threshold_mps`: the
  // caller only compares it with that threshold.
  double PlanMargin_mps(const DecisionContext& ctx, int g, const NotchAction& others, int first,
                        double first_s, int then, double horizon_s, double threshold_mps) const;
  static void DynamicBrakeOf(RuleKind kind, const DecisionContext& ctx, NotchAction& action);
  RuleKind kind_;
  RulePolicyOptions opt_;
};

// The rule named `name` (kRuleKindNames) with default options. InputError for an
// unknown name, or for a rule that sets the dynamic brake on a scenario that holds it
// at maximum (train.dynamic_brake = "max").
std::unique_ptr<RulePolicy> MakeRulePolicy(std::string_view name, const Scenario& scenario);

}  // namespace hhadp
