#pragma once
// The air-brake rules of MODEL.md §6 (paper Eq 12–15) as a reusable checker:
// "which notches are allowed now" for the learner and the rules, and "is this
// schedule legal, and if not, where and which rule" for schedules and tests.
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "common/group_model.h"
#include "common/scenario.h"

namespace hhadp {

enum class Rule : std::uint8_t {
  kNone = 0,
  kUnknownNotch,   // notch index outside the scenario's list
  kSameNotch,      // rules.same_notch_all_groups: every group on one notch (Eq 12 at train level)
  kAirFilledTime,  // Eq (13): σ after the last braked epoch before re-applying
  kMinHold,        // Eq (14): an applied notch held ≥ τ before any change
  kGraduatedRelease,  // Eq (15): from an applied notch only deeper or release
  kMinReleaseSpeed,   // no release below rules.min_release_speed_kmh
  kSpeedLimit,        // no group above the limit anywhere it occupies
  kArrival,           // route travelled within T
};
const char* RuleName(Rule r);

// Brake-rule state of one group: part of the MDP state (MODEL.md §6), so the rules are exact.
struct GroupRuleState {
  std::uint8_t notch = 0;  // notch in force (index; 0 = release)
  double notch_since_s = -std::numeric_limits<double>::infinity();  // time of the last change
  double last_braked_epoch_s =
      -std::numeric_limits<double>::infinity();  // start of last applied epoch
  bool operator==(const GroupRuleState&) const = default;
};

struct RuleState {
  std::array<GroupRuleState, kMaxGroups> group{};
  bool operator==(const RuleState&) const = default;
};

class BrakeRules {
 public:
  BrakeRules(const RuleParams& rules, int groups, int notches, double decision_step_s);

  // Why group g may not move to `notch` at time_s with its speed (kNone if allowed).
  Rule CheckGroup(const GroupRuleState& g, int notch, double time_s, double speed_mps) const;
  // Bit k set = notch k allowed for that group.
  std::uint32_t AllowedMask(const GroupRuleState& g, double time_s, double speed_mps) const;
  // Every joint action allowed now (Cartesian product of the masks, or the common
  // notches when all groups are tied), in a fixed order (lexicographic by group).
  void Enumerate(const RuleState& s, double time_s, const std::array<double, kMaxGroups>& speed_mps,
                 std::vector<NotchAction>& out) const;
  // First rule the joint action breaks (and the group), or kNone.
  Rule Check(const RuleState& s, const NotchAction& a, double time_s,
             const std::array<double, kMaxGroups>& speed_mps, int* group = nullptr) const;
  // The rule state after `a` has been applied for the epoch starting at time_s.
  void Advance(RuleState& s, const NotchAction& a, double time_s) const;

  int groups() const { return groups_; }
  int notches() const { return notches_; }

 private:
  RuleParams rules_;
  int groups_;
  int notches_;
  double dt_;
};

}  // namespace hhadp
