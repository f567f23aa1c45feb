#include "trainer/rule_policies.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/error.h"
#include "common/units.h"

namespace hhadp {

void RulePolicyOptions::Validate() const {
  auto check = [](const char* key, double v) {
    if (!(v >= 0.0) || !std::isfinite(v))
      throw InputError(fmt::format("rules.{} = {}: must be a finite number >= 0", key, v));
  };
  check("apply_margin_kmh", apply_margin_kmh);
  check("release_margin_kmh", release_margin_kmh);
  check("deepen_margin_kmh", deepen_margin_kmh);
  check("low_speed_margin_kmh", low_speed_margin_kmh);
  check("lookahead_s", lookahead_s);
}

RulePolicy::RulePolicy(RuleKind kind, RulePolicyOptions options) : kind_(kind), opt_(options) {
  opt_.Validate();
}

double RulePolicy::PlanMargin_mps(const DecisionContext& ctx, int g, const NotchAction& others,
                                  int first, double first_s, int then, double horizon_s) const {
  const GroupModel& m = ctx.model;
  const auto& sc = m.scenario();
  const double dt = m.decision_step_s();
  const int n = m.groups();
  NotchAction a = others;
  GroupState s = ctx.state, next;
  // Plan for the worst disturbance the scenario allows, so the rule stays safe.
  const VecN w = VecN::Constant(n, sc.trip.disturbance_max_mps2);
  double margin = INFINITY;
  for (double t = 0.0; t < horizon_s - 1e-9; t += dt) {
    const auto k = static_cast<std::uint8_t>(t + 1e-9 < first_s ? first : then);
    if (kind_ == RuleKind::kLcs)
      for (int j = 0; j < n; ++j) a.notch[static_cast<size_t>(j)] = k;
    else
      a.notch[static_cast<size_t>(g)] = k;
    m.Step(s, a, w, next);
    for (int j = 0; j < n; ++j) {
      if (kind_ == RuleKind::kIcs && j != g) continue;
      margin = std::min(margin, m.SpeedLimit_mps(next, j) - next.speed_mps[static_cast<size_t>(j)]);
    }
    s = next;
    if (next.distance_m >= sc.trip.route_length_m) break;
  }
  return margin;
}

int RulePolicy::GroupDecision(const DecisionContext& ctx, int g, const NotchAction& others) const {
  const auto gi = static_cast<size_t>(g);
  const GroupModel& m = ctx.model;
  const auto& sc = m.scenario();
  const GroupRuleState& rs = ctx.rule_state.group[gi];
  const double v = ctx.state.speed_mps[gi];
  const double t = ctx.state.time_s;
  const double dt = m.decision_step_s();
  const int notches = static_cast<int>(sc.brake.notches_kPa.size());
  auto allowed = [&](int k) { return ctx.rules.CheckGroup(rs, k, t, v) == Rule::kNone; };

  if (rs.notch == 0) {
    // Apply now if waiting one more epoch before applying would be too late.
    if (allowed(1) && PlanMargin_mps(ctx, g, others, 0, dt, 1, dt + opt_.lookahead_s) <
                          kmh_to_mps(opt_.apply_margin_kmh))
      return 1;
    return 0;
  }
  const double min_release = kmh_to_mps(sc.rules.min_release_speed_kmh);
  if (allowed(0)) {
    if (v <= min_release + kmh_to_mps(opt_.low_speed_margin_kmh)) return 0;
    // Release only if coasting for σ, then re-applying the lightest notch until the
    // build-up has turned the speed around, stays under the limits.
    const double reapply_s = sc.rules.air_filled_time_s;
    const double horizon_s = reapply_s + m.brake_delay_s(g) + 2.0 * sc.brake.apply_time_constant_s;
    if (PlanMargin_mps(ctx, g, others, 0, reapply_s, 1, horizon_s) >=
        kmh_to_mps(opt_.release_margin_kmh))
      return 0;
  }
  const int deeper = rs.notch + 1;
  if (deeper < notches && allowed(deeper) &&
      PlanMargin_mps(ctx, g, others, rs.notch, opt_.lookahead_s, rs.notch, opt_.lookahead_s) <
          kmh_to_mps(opt_.deepen_margin_kmh))
    return deeper;
  return rs.notch;
}

NotchAction RulePolicy::Decide(const DecisionContext& ctx) {
  const int n = ctx.model.groups();
  NotchAction current;
  for (int g = 0; g < n; ++g)
    current.notch[static_cast<size_t>(g)] = ctx.rule_state.group[static_cast<size_t>(g)].notch;
  NotchAction a = current;
  if (kind_ == RuleKind::kLcs) {
    // The lead decides on its own speed assuming every group copies it.
    const int k = GroupDecision(ctx, 0, current);
    for (int g = 0; g < n; ++g) a.notch[static_cast<size_t>(g)] = static_cast<std::uint8_t>(k);
  } else {
    for (int g = 0; g < n; ++g)
      a.notch[static_cast<size_t>(g)] = static_cast<std::uint8_t>(GroupDecision(ctx, g, current));
  }
  // A copied notch may be illegal for a follower (its own hold or σ): keep the
  // closest legal action, so the strategy never breaks a rule.
  if (std::find(ctx.allowed.begin(), ctx.allowed.end(), a) != ctx.allowed.end()) return a;
  const NotchAction* best = &ctx.allowed.front();
  int best_diff = 1 << 30;
  for (const auto& cand : ctx.allowed) {
    int diff = 0;
    for (int g = 0; g < n; ++g)
      diff += cand.notch[static_cast<size_t>(g)] != a.notch[static_cast<size_t>(g)] ? 1 : 0;
    if (diff < best_diff) {
      best_diff = diff;
      best = &cand;
    }
  }
  return *best;
}

}  // namespace hhadp
