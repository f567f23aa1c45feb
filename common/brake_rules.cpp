#include "common/brake_rules.h"

#include "common/units.h"

namespace hhadp {

const char* RuleName(Rule r) {
  switch (r) {
    case Rule::kNone:
      return "none";
    case Rule::kUnknownNotch:
      return "unknown notch";
    case Rule::kSameNotch:
      return "same notch for all groups";
    case Rule::kAirFilledTime:
      return "air-filled time (Eq 13)";
    case Rule::kMinHold:
      return "minimum hold (Eq 14)";
    case Rule::kGraduatedRelease:
      return "no graduated release (Eq 15)";
    case Rule::kMinReleaseSpeed:
      return "minimum release speed";
    case Rule::kSpeedLimit:
      return "speed limit";
    case Rule::kArrival:
      return "arrival within T";
  }
  return "?";
}

BrakeRules::BrakeRules(const RuleParams& rules, int groups, int notches, double decision_step_s)
    : rules_(rules), groups_(groups), notches_(notches), dt_(decision_step_s) {}

Rule BrakeRules::CheckGroup(const GroupRuleState& g, int notch, double time_s,
                            double speed_mps) const {
  constexpr double kEps = 1e-9;
  if (notch < 0 || notch >= notches_) return Rule::kUnknownNotch;
  if (notch == g.notch) return Rule::kNone;  // holding is always allowed
  if (g.notch != 0) {
    if (time_s - g.notch_since_s < rules_.min_hold_s - kEps) return Rule::kMinHold;
    if (notch == 0) {
      if (speed_mps < kmh_to_mps(rules_.min_release_speed_kmh) - kEps)
        return Rule::kMinReleaseSpeed;
    } else if (notch < g.notch && !rules_.graduated_release) {
      return Rule::kGraduatedRelease;
    }
    return Rule::kNone;
  }
  // From release to an application.
  if (time_s - g.last_braked_epoch_s < rules_.air_filled_time_s - kEps) return Rule::kAirFilledTime;
  return Rule::kNone;
}

std::uint32_t BrakeRules::AllowedMask(const GroupRuleState& g, double time_s,
                                      double speed_mps) const {
  std::uint32_t mask = 0;
  for (int k = 0; k < notches_; ++k)
    if (CheckGroup(g, k, time_s, speed_mps) == Rule::kNone) mask |= 1u << k;
  return mask;
}

void BrakeRules::Enumerate(const RuleState& s, double time_s,
                           const std::array<double, kMaxGroups>& speed_mps,
                           std::vector<NotchAction>& out) const {
  out.clear();
  std::array<std::uint32_t, kMaxGroups> mask{};
  std::uint32_t common = ~0u;
  for (int g = 0; g < groups_; ++g) {
    mask[g] = AllowedMask(s.group[g], time_s, speed_mps[g]);
    common &= mask[g];
  }
  if (rules_.same_notch_all_groups) {
    for (int k = 0; k < notches_; ++k) {
      if (!(common & (1u << k))) continue;
      NotchAction a;
      for (int g = 0; g < groups_; ++g) a.notch[g] = static_cast<std::uint8_t>(k);
      out.push_back(a);
    }
    return;
  }
  // Odometer over the per-group masks.
  NotchAction a;
  std::array<int, kMaxGroups> digit{};
  auto first_allowed = [&](int g, int from) {
    for (int k = from; k < notches_; ++k)
      if (mask[g] & (1u << k)) return k;
    return -1;
  };
  for (int g = 0; g < groups_; ++g) {
    digit[g] = first_allowed(g, 0);
    if (digit[g] < 0) return;  // cannot happen: holding is always allowed
  }
  while (true) {
    for (int g = 0; g < groups_; ++g) a.notch[g] = static_cast<std::uint8_t>(digit[g]);
    out.push_back(a);
    int g = groups_ - 1;
    for (; g >= 0; --g) {
      const int nxt = first_allowed(g, digit[g] + 1);
      if (nxt >= 0) {
        digit[g] = nxt;
        break;
      }
      digit[g] = first_allowed(g, 0);
    }
    if (g < 0) return;
  }
}

Rule BrakeRules::Check(const RuleState& s, const NotchAction& a, double time_s,
                       const std::array<double, kMaxGroups>& speed_mps, int* group) const {
  for (int g = 0; g < groups_; ++g) {
    const Rule r = CheckGroup(s.group[g], a.notch[g], time_s, speed_mps[g]);
    if (r != Rule::kNone) {
      if (group) *group = g;
      return r;
    }
    if (rules_.same_notch_all_groups && a.notch[g] != a.notch[0]) {
      if (group) *group = g;
      return Rule::kSameNotch;
    }
  }
  return Rule::kNone;
}

void BrakeRules::Advance(RuleState& s, const NotchAction& a, double time_s) const {
  for (int g = 0; g < groups_; ++g) {
    auto& gs = s.group[g];
    const auto k = a.notch[g];
    if (k != gs.notch) {
      gs.notch = k;
      gs.notch_since_s = time_s;
    }
    if (k != 0) gs.last_braked_epoch_s = time_s;
  }
}

}  // namespace hhadp
