#pragma once
// The closed loop shared by every model: policy -> rule check -> model step ->
// records. Internal to common/ (simulator.cpp and full-model trips instantiate it).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/simulator.h"
#include "common/units.h"

namespace hhadp::detail {

// Adapter concept: State; State Initial(); StepOutcome Step(const State&, const
// NotchAction&, const VecN&, State&, SummaryForSubsteps*); GroupState View(const State&);
// void Record(const State&, EpochRecord&); const char* name(); void Expose(const State&,
// DecisionContext&) (what of the plant the policy may see beyond the group view).
template <class Sim>
TripSummary RunTripLoop(Sim& sim, const GroupModel& gm, Policy& policy, const TripOptions& opt) {
  const Scenario& sc = gm.scenario();
  const int n = gm.groups();
  const BrakeRules rules(sc.rules, n, static_cast<int>(sc.brake.notches_kPa.size()),
                         sc.trip.decision_step_s);
  TripSummary sum;
  sum.policy = policy.name();
  sum.model = sim.name();
  sum.seed = opt.seed;
  sum.path_id = opt.path_id;
  sum.notch_share.assign(sc.brake.notches_kPa.size(), 0.0);
  sum.min_speed_margin_mps = INFINITY;
  policy.Reset();

  auto state = sim.Initial();
  decltype(state) next = state;
  RuleState rs;
  std::vector<NotchAction> allowed;
  const double route = sc.trip.route_length_m;
  const int max_epochs = static_cast<int>(std::ceil(opt.time_cap_factor * sc.epochs()));
  NotchAction previous{};
  double cost_sum = 0.0;
  for (int epoch = 0; epoch < max_epochs; ++epoch) {
    const GroupState view = sim.View(state);
    rules.Enumerate(rs, view.time_s, view.speed_mps, allowed);
    DecisionContext ctx{gm, rules, view, rs, epoch, allowed};
    sim.Expose(state, ctx);
    const NotchAction a = policy.Decide(ctx);
    int bad_group = -1;
    const Rule r = rules.Check(rs, a, view.time_s, view.speed_mps, &bad_group);
    if (r != Rule::kNone) {
      sum.violations.push_back(
          {epoch, bad_group, r,
           fmt::format("group {} notch {} kPa at t = {} s", bad_group + 1,
                       sc.brake.notches_kPa[std::min<size_t>(a.notch[std::max(0, bad_group)],
                                                             sc.brake.notches_kPa.size() - 1)],
                       view.time_s)});
      if (opt.stop_on_violation) break;
    }
    for (int g = 0; g < n; ++g) {
      if (epoch > 0 && a.notch[g] != previous.notch[g]) ++sum.notch_changes;
      if (a.notch[g] < sum.notch_share.size()) sum.notch_share[a.notch[g]] += 1.0;
    }
    previous = a;
    rules.Advance(rs, a, view.time_s);
    const VecN w =
        opt.no_disturbance ? VecN::Zero(n) : DrawDisturbance(sc, n, opt.seed, opt.path_id, epoch);
    const StepOutcome o = sim.Step(state, a, w, next, opt.keep_substeps ? &sum : nullptr);
    const double d0 = view.distance_m;
    const GroupState after = sim.View(next);
    cost_sum += o.cost_N2;
    for (int g = 0; g < n; ++g)
      sum.dynamic_brake_energy_J +=
          0.5 * (view.dynamic_brake_N[g] + after.dynamic_brake_N[g]) * (after.distance_m - d0);
    sum.peak_coupler_N = std::max(sum.peak_coupler_N, o.peak_coupler_force_N);
    sum.min_speed_margin_mps = std::min(sum.min_speed_margin_mps, o.min_speed_margin_mps);
    if (o.min_speed_margin_mps < 0.0) {
      ++sum.speed_violation_epochs;
      sum.violations.push_back(
          {epoch, -1, Rule::kSpeedLimit,
           fmt::format("over the limit by {:.2f} km/h", mps_to_kmh(-o.min_speed_margin_mps))});
    }
    sum.stalled = sum.stalled || o.stalled;
    ++sum.epochs;
    if (opt.keep_records) {
      EpochRecord rec;
      rec.epoch = epoch;
      rec.time_s = after.time_s;
      rec.distance_m = after.distance_m;
      rec.cost_N2 = o.cost_N2;
      rec.peak_coupler_N = o.peak_coupler_force_N;
      rec.min_speed_margin_mps = o.min_speed_margin_mps;
      for (int g = 0; g < n; ++g) {
        rec.speed_mps.push_back(after.speed_mps[g]);
        rec.notch.push_back(a.notch[g]);
        rec.disturbance_mps2.push_back(w(g));
      }
      sim.Record(next, rec);
      sum.records.push_back(std::move(rec));
    }
    state = next;
    if (after.distance_m >= route) {
      sum.arrived = true;
      sum.arrival_time_s = ArrivalTime_s(view, after, route, sc.trip.decision_step_s);
      break;
    }
    if (o.stalled) break;
  }
  if (!sum.arrived) sum.arrival_time_s = sim.View(state).time_s;
  if (!sum.arrived || sum.arrival_time_s > sc.trip.trip_time_s + 1e-9)
    sum.violations.push_back({sum.epochs, -1, Rule::kArrival,
                              sum.arrived
                                  ? fmt::format("arrived at {:.1f} s > T = {} s",
                                                sum.arrival_time_s, sc.trip.trip_time_s)
                                  : fmt::format("not arrived after {:.0f} s", sum.arrival_time_s)});
  sum.objective_N2 = cost_sum;
  sum.rms_coupler_N = sum.epochs > 0 ? std::sqrt(cost_sum / sum.epochs) : 0.0;
  const double total = std::max(1.0, static_cast<double>(sum.epochs) * n);
  for (double& s : sum.notch_share) s /= total;
  sum.fallbacks = policy.fallbacks();
  return sum;
}

}  // namespace hhadp::detail
