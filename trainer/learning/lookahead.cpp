#include "trainer/learning/lookahead.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "common/error.h"
#include "common/forces.h"
#include "common/units.h"

namespace hhadp {

void LookaheadOptions::Validate() const {
  auto fail = [](const char* key, double v, const char* why) {
    throw InputError(fmt::format("problem.{} = {}: {}", key, v, why));
  };
  if (!(step_s > 0.0 && step_s <= 30.0)) fail("lookahead_step_s", step_s, "must be in (0, 30]");
  if (!(disturbance_fraction >= 0.0 && disturbance_fraction <= 1.0))
    fail("lookahead_disturbance_fraction", disturbance_fraction, "must be in [0, 1]");
  if (!(speed_margin_kmh >= 0.0 && speed_margin_kmh <= 20.0))
    fail("lookahead_speed_margin_kmh", speed_margin_kmh, "must be in [0, 20]");
  if (!(arrival_margin_s >= 0.0 && arrival_margin_s <= 600.0))
    fail("lookahead_arrival_margin_s", arrival_margin_s, "must be in [0, 600]");
}

void ControllerOptions::Validate() const {
  auto fail = [](const char* key, double v, const char* why) {
    throw InputError(fmt::format("controller.{} = {}: {}", key, v, why));
  };
  if (!(speed_margin_kmh >= 0.0 && speed_margin_kmh <= 20.0))
    fail("speed_margin_kmh", speed_margin_kmh, "must be in [0, 20]");
  if (!(arrival_margin_s >= 0.0 && arrival_margin_s <= 600.0))
    fail("arrival_margin_s", arrival_margin_s, "must be in [0, 600]");
}

Lookahead::Lookahead(const GroupModel& model, const LookaheadOptions& options)
    : model_(model), opt_(options), n_(model.groups()) {
  opt_.Validate();
  const Scenario& sc = model.scenario();
  for (int g = 0; g < n_; ++g) {
    mass_kg_ += model.mass(g).mass_kg;
    rheostatic_N_ += model.mass(g).rheostatic_N;
    delay_s_[static_cast<size_t>(g)] = model.brake_delay_s(g);
    braked_kg_[static_cast<size_t>(g)] = model.mass(g).braked_mass_kg;
  }
  // The release trap may ease a controlled dynamic brake, and the fastest running hold
  // it lower (arrival_least_dynamic_brake), once the policy's least is known
  // (set_least_dynamic_brake_N).
  least_db_N_ = model.controlled_dynamic_brake() ? 0.0 : rheostatic_N_;
  fast_db_N_ = rheostatic_N_;
  raise_rate_N_per_s_ = n_ * sc.train.dynamic_brake_rate_N_per_s;
  train_length_m_ = sc.train.train_length_m();
  route_m_ = sc.trip.route_length_m;
  w_max_ = sc.trip.disturbance_max_mps2;
  hold_s_ = sc.rules.min_hold_s;
  fill_s_ = sc.rules.air_filled_time_s;
  min_release_mps_ = kmh_to_mps(sc.rules.min_release_speed_kmh);
  trip_time_s_ = sc.trip.trip_time_s;
  for (double kPa : sc.brake.notches_kPa)
    beta_.push_back(kPa > 0.0 ? sc.brake.service_coefficient(kPa) : 0.0);
  decay_apply_ = std::exp(-opt_.step_s / sc.brake.apply_time_constant_s);
  decay_release_ = std::exp(-opt_.step_s / sc.brake.release_time_constant_s);
  deepest_ = beta_.empty() ? 0.0 : *std::max_element(beta_.begin(), beta_.end());
  {
    const Track& track = model.track();
    const auto points = static_cast<std::size_t>(std::ceil(route_m_ / kSpanStep_m)) + 3;
    span_line_N_per_kN_.resize(points);
    span_limit_mps_.resize(points);
    for (std::size_t k = 0; k < points; ++k) {
      const double x = static_cast<double>(k) * kSpanStep_m;
      span_line_N_per_kN_[k] = track.mean_line_resistance_N_per_kN(x, x + train_length_m_);
      span_limit_mps_[k] = track.min_speed_limit_mps(x, x + kSpanStep_m + train_length_m_);
    }
  }
  BuildTimeToGo();
}

void Lookahead::set_least_dynamic_brake_N(double total_N) {
  if (!model_.controlled_dynamic_brake()) return;
  least_db_N_ = total_N;
  if (!opt_.arrival_least_dynamic_brake || fast_db_N_ == total_N) return;
  fast_db_N_ = total_N;
  BuildTimeToGo();
}

void Lookahead::BuildTimeToGo() {
  const Scenario& sc = model_.scenario();
  if (opt_.enabled && opt_.arrival) {
    // The time to go of the fastest running from every grid point, every brake
    // released and free: FastRun reads it once a candidate's commitments are over.
    double v_max = 0.0;
    for (const auto& sec : sc.track.speed_limit_mps) v_max = std::max(v_max, sec.value);
    ttg_nx_ = static_cast<std::size_t>(std::ceil(route_m_ / ttg_dx_m_)) + 2;
    ttg_nv_ = static_cast<std::size_t>(std::ceil((v_max + 2.0) / ttg_dv_mps_)) + 2;
    ttg_.resize(ttg_nx_ * ttg_nv_);
    for (std::size_t i = 0; i < ttg_nx_; ++i)
      for (std::size_t j = 0; j < ttg_nv_; ++j) {
        const double t =
            FastRun(0.0, static_cast<double>(i) * ttg_dx_m_, static_cast<double>(j) * ttg_dv_mps_,
                    {}, {}, 0.0, false, fast_db_N_);
        ttg_[i * ttg_nv_ + j] = std::min(t, 1e9);
      }
  }
}

// The three below run in every step of every look-ahead run: kept inline there.
[[gnu::always_inline]] inline double Lookahead::NetForce_N(
    double speed_mps, double distance_m, const std::array<double, kMaxGroups>& level, double w_mps2,
    double db_N) const {
  // One point mass: the sums of MODEL.md §3's forces over the groups, the grade and
  // curve terms averaged over the whole train's span (mass spread evenly).
  const Scenario& sc = model_.scenario();
  double braked_level_kg = 0.0;
  for (int g = 0; g < n_; ++g)
    braked_level_kg += braked_kg_[static_cast<size_t>(g)] * level[static_cast<size_t>(g)];
  return -db_N - DavisForce_N(sc.train, mass_kg_, speed_mps) -
         mass_kg_ * kGravity_mps2 * SpanLine_N_per_kN(distance_m) * 1e-3 -
         AirBrakeForce_N(sc.brake, braked_level_kg, speed_mps, 1.0) + mass_kg_ * w_mps2;
}

[[gnu::always_inline]] inline double Lookahead::SpanLine_N_per_kN(double x) const {
  const double u =
      std::clamp(x / kSpanStep_m, 0.0, static_cast<double>(span_line_N_per_kN_.size() - 1));
  const auto k = std::min(static_cast<std::size_t>(u), span_line_N_per_kN_.size() - 2);
  const double a = u - static_cast<double>(k);
  return (1 - a) * span_line_N_per_kN_[k] + a * span_line_N_per_kN_[k + 1];
}

[[gnu::always_inline]] inline double Lookahead::SpanLimit_mps(double x) const {
  const double u =
      std::clamp(x / kSpanStep_m, 0.0, static_cast<double>(span_limit_mps_.size() - 1));
  return span_limit_mps_[static_cast<std::size_t>(u)];
}

double Lookahead::LevelAfter(double level, double target, double h_s) const {
  const auto& b = model_.scenario().brake;
  const bool rising = target > level;
  double decay;
  if (h_s == opt_.step_s) {
    decay = rising ? decay_apply_ : decay_release_;
  } else if (h_s == 2.0 * opt_.step_s) {
    decay = rising ? decay_apply_ * decay_apply_ : decay_release_ * decay_release_;
  } else {
    decay = std::exp(-h_s / (rising ? b.apply_time_constant_s : b.release_time_constant_s));
  }
  return target + (level - target) * decay;
}

Lookahead::Verdict Lookahead::Run(const GroupState& post, const RuleState& rules,
                                  bool stop_when_unsafe) const {
  Verdict verdict;
  if (!opt_.enabled) return verdict;
  double v0 = 0.0;
  for (int g = 0; g < n_; ++g)
    v0 += post.speed_mps[static_cast<size_t>(g)] * model_.mass(g).mass_kg;
  v0 /= mass_kg_;
  std::array<double, kMaxGroups> level0{};
  for (int g = 0; g < n_; ++g)
    level0[static_cast<size_t>(g)] = post.brake[static_cast<size_t>(g)].level;

  verdict.overspeed = Overspeeds(post, rules, v0, level0);
  if (stop_when_unsafe && verdict.overspeed) return verdict;

  if (opt_.arrival) {
    verdict.fastest_arrival_s = FastestArrival_s(post, rules, v0, level0);
    verdict.late = verdict.fastest_arrival_s > trip_time_s_ - opt_.arrival_margin_s;
    if (stop_when_unsafe && verdict.late) return verdict;
  }

  verdict.release_trap = ReleaseTrapped(post, rules, v0, level0);
  return verdict;
}

// Overspeed check: every group brakes as hard and as soon as the rules allow.
bool Lookahead::Overspeeds(const GroupState& post, const RuleState& rules, double v0,
                           const std::array<double, kMaxGroups>& level0) const {
  const double t0 = post.time_s;
  Plan p;
  double last_switch = t0;
  for (int g = 0; g < n_; ++g) {
    const auto gi = static_cast<size_t>(g);
    const GroupRuleState& r = rules.group[gi];
    const double free_s =
        r.notch != 0 ? r.notch_since_s + hold_s_ : r.last_braked_epoch_s + fill_s_;
    p.first[gi] = beta_[r.notch];
    p.then[gi] = deepest_;
    p.switch_s[gi] = std::max(t0, free_s) + delay_s_[gi];
    last_switch = std::max(last_switch, p.switch_s[gi]);
  }
  const double w = opt_.disturbance_fraction * w_max_;
  double margin = kmh_to_mps(opt_.speed_margin_kmh);
  if (opt_.group_spread) {
    double fastest = 0.0;
    for (int g = 0; g < n_; ++g)
      fastest = std::max(fastest, post.speed_mps[static_cast<size_t>(g)]);
    margin += std::max(0.0, fastest - v0);
  }
  std::array<double, kMaxGroups> level = level0;
  double v = v0, x = post.distance_m, t = t0;
  const auto& tp = model_.scenario().train;
  const bool ramp = model_.controlled_dynamic_brake();
  double db = ramp ? TotalDynamicBrake_N(post, n_) : rheostatic_N_;
  const double horizon = last_switch + 4.0 * model_.scenario().brake.apply_time_constant_s +
                         (opt_.until_clear ? 60.0 : 0.0);
  while (t < horizon && x < route_m_) {
    // Steps of step_s over the first 6, then twice as long (the far plan is coarse anyway).
    const double h = t - t0 < 6.0 * opt_.step_s ? opt_.step_s : 2.0 * opt_.step_s;
    for (int g = 0; g < n_; ++g) {
      const auto gi = static_cast<size_t>(g);
      level[gi] =
          LevelAfter(level[gi], t + 0.5 * h >= p.switch_s[gi] ? p.then[gi] : p.first[gi], h);
    }
    double f;
    if (ramp) {
      // The step's mean dynamic brake on its way to the envelope.
      const double top = n_ * tp.dynamic_brake_envelope_N(v);
      const double end = std::min(top, db + raise_rate_N_per_s_ * h);
      f = NetForce_N(v, x, level, w, 0.5 * (std::min(db, top) + end));
      db = end;
    } else {
      f = NetForce_N(v, x, level, w, rheostatic_N_);
    }
    const double v1 = v + h * f / mass_kg_;
    x += 0.5 * h * (v + v1);
    t += h;
    v = v1;
    if (v > SpanLimit_mps(x) - margin) return true;
    // Every brake at its deepest and slowing down (and, until_clear, under the limits
    // of the next 30 s).
    if (t >= last_switch && f < 0.0 &&
        (!opt_.until_clear || v <= SpanLimit_mps(x + 30.0 * v) - margin))
      break;
  }
  return false;
}

// Release-trap check: every applied notch held to its end and released there, w = 0.
bool Lookahead::ReleaseTrapped(const GroupState& post, const RuleState& rules, double v0,
                               const std::array<double, kMaxGroups>& level0) const {
  bool any_applied = false;
  for (int g = 0; g < n_; ++g) any_applied |= rules.group[static_cast<size_t>(g)].notch != 0;
  if (!any_applied) return false;
  const double t0 = post.time_s;
  std::array<double, kMaxGroups> hold_end{};
  std::array<bool, kMaxGroups> pending{};
  double last = t0;
  for (int g = 0; g < n_; ++g) {
    const auto gi = static_cast<size_t>(g);
    const GroupRuleState& r = rules.group[gi];
    pending[gi] = r.notch != 0;
    hold_end[gi] = pending[gi] ? std::max(t0, r.notch_since_s + hold_s_) : t0;
    if (pending[gi]) last = std::max(last, hold_end[gi]);
  }
  const double need = min_release_mps_ + kmh_to_mps(kReleaseMargin_kmh);
  std::array<double, kMaxGroups> level = level0;
  double v = v0, x = post.distance_m, t = t0;
  // The dynamic brake eases at once to the least the policy commands.
  const double db = least_db_N_;
  for (;;) {
    // Groups whose hold has ended by now must be releasable at this speed (the force
    // is needed only when the speed is below it).
    for (int g = 0; g < n_; ++g) {
      const auto gi = static_cast<size_t>(g);
      if (pending[gi] && t + 1e-9 >= hold_end[gi]) {
        if (v < need && NetForce_N(v, x, level, 0.0, db) < 0.0) return true;
        pending[gi] = false;
      }
    }
    if (t >= last || x >= route_m_) break;
    const double step = opt_.step_s;  // a hold end inside a step is checked at its end (later,
                                      // slower: conservative)
    for (int g = 0; g < n_; ++g) {
      const auto gi = static_cast<size_t>(g);
      const int notch = rules.group[gi].notch;
      level[gi] =
          LevelAfter(level[gi], pending[gi] ? beta_[static_cast<size_t>(notch)] : 0.0, step);
    }
    const double f = NetForce_N(v, x, level, 0.0, db);
    const double v1 = std::max(0.0, v + step * f / mass_kg_);
    x += 0.5 * step * (v + v1);
    t += step;
    v = v1;
  }
  return false;
}

void Lookahead::KeepWhenNoneSafe(const std::vector<Verdict>& v, std::vector<char>& keep) {
  keep.assign(v.size(), 0);
  double earliest = std::numeric_limits<double>::infinity();
  bool any_only_late = false;
  for (const Verdict& x : v)
    if (!x.overspeed && !x.release_trap) {
      any_only_late = true;
      earliest = std::min(earliest, x.fastest_arrival_s);
    }
  for (size_t i = 0; i < v.size(); ++i)
    keep[i] = !any_only_late || (!v[i].overspeed && !v[i].release_trap &&
                                 v[i].fastest_arrival_s <= earliest + kArrivalTie_s);
}

double Lookahead::FastestArrival_s(const GroupState& post, const RuleState& rules, double v0,
                                   const std::array<double, kMaxGroups>& level0) const {
  std::array<FastGroup, kMaxGroups> grp{};
  double free_s = post.time_s;
  for (int g = 0; g < n_; ++g) {
    const auto gi = static_cast<size_t>(g);
    const GroupRuleState& r = rules.group[gi];
    FastGroup& q = grp[gi];
    q.notch = r.notch;
    q.release_at = std::max(post.time_s, r.notch_since_s + hold_s_);
    q.now = q.next = beta_[r.notch];
    free_s = std::max(free_s, (r.notch != 0 ? q.release_at : r.last_braked_epoch_s) + fill_s_);
  }
  // With arrival_least_dynamic_brake the dynamic brake eases from its developed force
  // to the least, at the rate the policy or the brakes allow; else F_max throughout.
  const double db = opt_.arrival_least_dynamic_brake && model_.controlled_dynamic_brake()
                        ? std::max(TotalDynamicBrake_N(post, n_), fast_db_N_)
                        : fast_db_N_;
  return FastRun(post.time_s, post.distance_m, v0, grp, level0, free_s, true, db);
}

double Lookahead::FastRun(double t, double x, double v, std::array<FastGroup, kMaxGroups> grp,
                          std::array<double, kMaxGroups> level, double free_s, bool use_table,
                          double db_N) const {
  const double ease_N_per_s = raise_rate_N_per_s_;
  // The groups as one driver runs them fast: an applied group holds its notch to the
  // end of its hold and releases then (not below the minimum release speed); once the
  // air-filled time has passed since the last release, every group applies the
  // lightest notch as the speed comes within arrival_speed_margin of the limit and
  // holds it for the minimum hold. Between applications the speed is capped at that
  // margin below the limit. A command acts after the group's brake delay.
  const int lightest = beta_.size() > 1 ? 1 : 0;
  const double margin = kmh_to_mps(kArrivalSpeedMargin_kmh);
  auto command = [&](FastGroup& q, int notch, double at_s, double delay_s) {
    q.notch = notch;
    q.now = q.next;
    q.next = beta_[static_cast<size_t>(notch)];
    q.switch_at = at_s + delay_s;
  };
  const double t0 = t;
  while (x < route_m_) {
    if (t > trip_time_s_) return t;  // late whatever follows
    const double limit = SpanLimit_mps(x);
    bool any_applied = false, any_level = false;
    for (int g = 0; g < n_; ++g) {
      const auto gi = static_cast<size_t>(g);
      FastGroup& q = grp[gi];
      if (q.notch != 0 && t >= q.release_at && v >= min_release_mps_) {
        command(q, 0, t, delay_s_[gi]);
        free_s = std::max(free_s, t + fill_s_);
      }
      any_applied |= q.notch != 0;
      any_level |= level[gi] > 1e-4 || q.next > 0.0;
    }
    if (use_table && t >= free_s && !any_applied && !any_level && db_N <= fast_db_N_)
      return t + TimeToGo_s(x, v);  // released and free again: the grid's start
    if (!any_applied && lightest > 0 && t >= free_s && v >= limit - margin)
      for (int g = 0; g < n_; ++g) {
        FastGroup& q = grp[static_cast<size_t>(g)];
        command(q, lightest, t, delay_s_[static_cast<size_t>(g)]);
        q.release_at = t + hold_s_;
      }
    const double h = t - t0 < 6.0 * opt_.step_s ? opt_.step_s : 2.0 * opt_.step_s;
    for (int g = 0; g < n_; ++g) {
      FastGroup& q = grp[static_cast<size_t>(g)];
      if (t + 0.5 * h >= q.switch_at) q.now = q.next;
      level[static_cast<size_t>(g)] = LevelAfter(level[static_cast<size_t>(g)], q.now, h);
    }
    const double f = NetForce_N(v, x, level, 0.0, db_N);
    db_N = std::max(fast_db_N_, db_N - ease_N_per_s * h);
    const double v1 = std::clamp(v + h * f / mass_kg_, 0.0, std::max(0.0, limit - margin));
    const double dx = 0.5 * h * (v + v1);
    if (dx <= 0.0) return std::numeric_limits<double>::infinity();  // stopped: never arrives
    if (x + dx >= route_m_) return t + h * (route_m_ - x) / dx;
    x += dx;
    t += h;
    v = v1;
  }
  return t;
}

double Lookahead::TimeToGo_s(double x, double v) const {
  const double u = std::clamp(x / ttg_dx_m_, 0.0, static_cast<double>(ttg_nx_ - 1));
  const double w = std::clamp(v / ttg_dv_mps_, 0.0, static_cast<double>(ttg_nv_ - 1));
  const auto i = std::min(static_cast<std::size_t>(u), ttg_nx_ - 2);
  const auto j = std::min(static_cast<std::size_t>(w), ttg_nv_ - 2);
  const double a = u - static_cast<double>(i), b = w - static_cast<double>(j);
  auto at = [this](std::size_t ii, std::size_t jj) { return ttg_[ii * ttg_nv_ + jj]; };
  return (1 - a) * ((1 - b) * at(i, j) + b * at(i, j + 1)) +
         a * ((1 - b) * at(i + 1, j) + b * at(i + 1, j + 1));
}

}  // namespace hhadp
