#include "common/rule_policies.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <fmt/format.h>
#include <fmt/ranges.h>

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

FenceFrame MakeFenceFrame(const GroupModel& model, const GroupState& state,
                          std::span<const double> mode_damping_Ns_per_m) {
  FenceFrame f;
  const int n = model.groups();
  const auto& tp = model.scenario().train;
  f.groups = n;
  f.f_max_N = tp.rheostatic_brake_max_N;
  double mean_mass_kg = 0.0;
  for (int g = 0; g < n; ++g) {
    double tail, head;
    model.Span(state, g, tail, head);
    f.line_N[g] = -LineForce_N(model.track(), model.mass(g).mass_kg, tail, head);
    f.mean_line_N += f.line_N[g] / n;
    f.top_N[g] = tp.dynamic_brake_envelope_N(state.speed_mps[g]);
    f.top_sum_N += f.top_N[g];
    mean_mass_kg += model.mass(g).mass_kg / n;
  }
  const auto& modes = model.modes();
  for (size_t k = 0; k < mode_damping_Ns_per_m.size() && k < modes.size(); ++k) {
    const auto& phi = modes[k].shape;
    double num = 0.0, den = 0.0;
    for (int g = 0; g < n; ++g) {
      num += model.mass(g).mass_kg * phi[g] * state.speed_mps[g];
      den += model.mass(g).mass_kg * phi[g] * phi[g];
    }
    const double force_N = mode_damping_Ns_per_m[k] * num / den;
    for (int g = 0; g < n; ++g)
      f.damper_N[g] += force_N * model.mass(g).mass_kg / mean_mass_kg * phi[g];
  }
  return f;
}

void FenceCommands(const FenceFrame& f, double base_N, bool keep_total, NotchAction& action) {
  const int n = f.groups;
  std::array<double, kMaxGroups> target{};
  for (int g = 0; g < n; ++g) target[g] = base_N + f.line_N[g] - f.mean_line_N + f.damper_N[g];
  auto fill = [&](double shift) {
    double sum = 0.0;
    for (int g = 0; g < n; ++g) {
      action.dynamic_brake_N[g] = std::clamp(target[g] + shift, 0.0, f.top_N[g]);
      sum += action.dynamic_brake_N[g];
    }
    return sum;
  };
  if (!keep_total) {
    fill(0.0);
    return;
  }
  // S(λ) = Σ clip(t_i + λ, 0, top_i) is piecewise linear and nondecreasing, with kinks
  // at −t_i and top_i − t_i: the least λ with S(λ) = want lies on the first piece that
  // reaches it.
  const double want = std::min(n * base_N, f.top_sum_N);
  std::array<double, 2 * kMaxGroups> kink{};
  for (int g = 0; g < n; ++g) {
    kink[2 * g] = -target[g];
    kink[2 * g + 1] = f.top_N[g] - target[g];
  }
  std::sort(kink.begin(), kink.begin() + 2 * n);
  double lambda = kink[0];
  double below = fill(kink[0]);
  for (int j = 1; j < 2 * n && below < want; ++j) {
    const double above = fill(kink[j]);
    if (above >= want) {
      lambda = kink[j - 1] + (kink[j] - kink[j - 1]) * (want - below) / (above - below);
      below = want;
    } else {
      lambda = kink[j];
      below = above;
    }
  }
  fill(lambda);
}

void FenceCommands(const GroupModel& model, const GroupState& state, double base_N,
                   std::span<const double> mode_damping_Ns_per_m, bool keep_total,
                   NotchAction& action) {
  FenceCommands(MakeFenceFrame(model, state, mode_damping_Ns_per_m), base_N, keep_total, action);
}

void RulePolicy::DynamicBrakeOf(RuleKind kind, const DecisionContext& ctx, NotchAction& a) {
  const GroupModel& m = ctx.model;
  const auto& sc = m.scenario();
  const auto& tp = sc.train;
  const int n = m.groups();
  const GroupState& s = ctx.state;
  if (!m.controlled_dynamic_brake()) return;  // "max": the model holds F_max itself
  switch (kind) {
    case RuleKind::kLcs:
    case RuleKind::kIcs:
      EnvelopeCommands(ctx, a);
      return;
    case RuleKind::kLcsConstDb:
      for (int g = 0; g < n; ++g)
        a.dynamic_brake_N[g] = std::min(sc.baselines.const_db_fraction * tp.rheostatic_brake_max_N,
                                        tp.dynamic_brake_envelope_N(s.speed_mps[g]));
      return;
    case RuleKind::kLcsFence:
    case RuleKind::kLcsFenceDamped:
      FenceCommands(m, s, sc.baselines.fence_base_fraction * tp.rheostatic_brake_max_N,
                    kind == RuleKind::kLcsFenceDamped
                        ? std::span<const double>(sc.baselines.fence_mode_damping_Ns_per_m)
                        : std::span<const double>(),
                    /*keep_total=*/false, a);
      return;
    case RuleKind::kLcsSyncDb: {
      // Released: the envelope (the air rule plans with it). Applied: the level that
      // holds the lead at the target, corrected in kHoldTime_s:
      // D = (Σ forces without dynamic brake + M (v − v*) / T) / n.
      if (a.notch[0] == 0) {
        EnvelopeCommands(ctx, a);
        return;
      }
      constexpr double kHoldTime_s = 10.0;
      constexpr double kAhead_m = 500.0;
      double tail, head, unused;
      m.Span(s, n - 1, tail, unused);
      m.Span(s, 0, unused, head);
      const double target = m.track().min_speed_limit_mps(tail, head + kAhead_m) -
                            kmh_to_mps(sc.baselines.sync_db_margin_kmh);
      double force = 0.0, mass = 0.0;
      for (int g = 0; g < n; ++g) {
        double t, h;
        m.Span(s, g, t, h);
        const auto& mg = m.mass(g);
        force += ExternalForce_N(tp, sc.brake, m.track(), mg, s.speed_mps[g], t, h,
                                 s.brake[g].level, 0.0, 0.0);
        mass += mg.mass_kg;
      }
      const double level = (force + mass * (s.speed_mps[0] - target) / kHoldTime_s) / n;
      for (int g = 0; g < n; ++g)
        a.dynamic_brake_N[g] = std::clamp(level, 0.0, tp.dynamic_brake_envelope_N(s.speed_mps[g]));
      return;
    }
  }
}

double RulePolicy::PlanMargin_mps(const DecisionContext& ctx, int g, const NotchAction& others,
                                  int first, double first_s, int then, double horizon_s,
                                  double threshold_mps) const {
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
    if (kind_ != RuleKind::kIcs)
      for (int j = 0; j < n; ++j) a.notch[static_cast<size_t>(j)] = k;
    else
      a.notch[static_cast<size_t>(g)] = k;
    m.Step(s, a, w, next);
    for (int j = 0; j < n; ++j) {
      if (kind_ == RuleKind::kIcs && j != g) continue;
      margin = std::min(margin, m.SpeedLimit_mps(next, j) - next.speed_mps[static_cast<size_t>(j)]);
    }
    if (margin < threshold_mps) break;  // the comparison with the threshold is decided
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
    const double apply_mps = kmh_to_mps(opt_.apply_margin_kmh);
    if (allowed(1) &&
        PlanMargin_mps(ctx, g, others, 0, dt, 1, dt + opt_.lookahead_s, apply_mps) < apply_mps)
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
    const double release_mps = kmh_to_mps(opt_.release_margin_kmh);
    if (PlanMargin_mps(ctx, g, others, 0, reapply_s, 1, horizon_s, release_mps) >= release_mps)
      return 0;
  }
  const int deeper = rs.notch + 1;
  const double deepen_mps = kmh_to_mps(opt_.deepen_margin_kmh);
  if (deeper < notches && allowed(deeper) &&
      PlanMargin_mps(ctx, g, others, rs.notch, opt_.lookahead_s, rs.notch, opt_.lookahead_s,
                     deepen_mps) < deepen_mps)
    return deeper;
  return rs.notch;
}

NotchAction RulePolicy::Decide(const DecisionContext& ctx) {
  const int n = ctx.model.groups();
  NotchAction current;
  for (int g = 0; g < n; ++g)
    current.notch[static_cast<size_t>(g)] = ctx.rule_state.group[static_cast<size_t>(g)].notch;
  // The air rule plans with the dynamic brake this rule gives now; the speed-holding
  // rule plans with the envelope, which it reaches whenever the speed asks for it.
  DynamicBrakeOf(kind_ == RuleKind::kLcsSyncDb ? RuleKind::kLcs : kind_, ctx, current);
  NotchAction a = current;
  if (kind_ != RuleKind::kIcs) {
    // The lead decides on its own speed assuming every group copies it.
    const int k = GroupDecision(ctx, 0, current);
    for (int g = 0; g < n; ++g) a.notch[static_cast<size_t>(g)] = static_cast<std::uint8_t>(k);
  } else {
    for (int g = 0; g < n; ++g)
      a.notch[static_cast<size_t>(g)] = static_cast<std::uint8_t>(GroupDecision(ctx, g, current));
  }
  DynamicBrake(ctx, a);
  // A copied notch may be illegal for a follower (its own hold or σ): keep the
  // closest legal action, so the strategy never breaks a rule.
  if (ctx.Allows(a)) return a;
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
  NotchAction legal = *best;
  legal.dynamic_brake_N = a.dynamic_brake_N;
  return legal;
}

std::unique_ptr<RulePolicy> MakeRulePolicy(std::string_view name, const Scenario& scenario) {
  const auto kind = FromString<RuleKind>(name);
  if (!kind)
    throw InputError(fmt::format("rule '{}': unknown (one of {})", name,
                                 fmt::join(EnumNameList<RuleKind>(), ", ")));
  if (SetsDynamicBrake(*kind) && scenario.train.dynamic_brake != DynamicBrakeMode::kControlled)
    throw InputError(fmt::format(
        "rule '{}' sets each locomotive's dynamic brake: scenario '{}' holds it at maximum "
        "(set train.dynamic_brake = \"controlled\")",
        name, scenario.name));
  return std::make_unique<RulePolicy>(*kind, RulePolicyOptions{});
}

}  // namespace hhadp
