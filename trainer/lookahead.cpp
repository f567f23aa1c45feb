#include "trainer/lookahead.h"

#include <algorithm>
#include <cmath>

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
  if (!(speed_margin_kmh >= 0.0 && std::isfinite(speed_margin_kmh)))
    fail("lookahead_speed_margin_kmh", speed_margin_kmh, "must be a finite number >= 0");
  if (!(release_margin_kmh >= 0.0 && std::isfinite(release_margin_kmh)))
    fail("lookahead_release_margin_kmh", release_margin_kmh, "must be a finite number >= 0");
}

Lookahead::Lookahead(const GroupModel& model, const LookaheadOptions& options)
    : model_(model), opt_(options), n_(model.groups()) {
  opt_.Validate();
  const Scenario& sc = model.scenario();
  for (int g = 0; g < n_; ++g) {
    mass_kg_ += model.mass(g).mass_kg;
    rheostatic_N_ += model.mass(g).rheostatic_N;
    delay_s_[static_cast<size_t>(g)] = model.brake_delay_s(g);
  }
  train_length_m_ = sc.train.train_length_m();
  route_m_ = sc.trip.route_length_m;
  w_max_ = sc.trip.disturbance_max_mps2;
  hold_s_ = sc.rules.min_hold_s;
  fill_s_ = sc.rules.air_filled_time_s;
  min_release_mps_ = kmh_to_mps(sc.rules.min_release_speed_kmh);
  for (double kPa : sc.brake.notches_kPa)
    beta_.push_back(kPa > 0.0 ? sc.brake.service_coefficient(kPa) : 0.0);
  decay_apply_ = std::exp(-opt_.step_s / sc.brake.apply_time_constant_s);
  decay_release_ = std::exp(-opt_.step_s / sc.brake.release_time_constant_s);
  deepest_ = beta_.empty() ? 0.0 : *std::max_element(beta_.begin(), beta_.end());
}

double Lookahead::NetForce_N(double speed_mps, double distance_m,
                             const std::array<double, kMaxGroups>& level, double w_mps2) const {
  // One point mass: the sums of MODEL.md §3's forces over the groups, the grade and
  // curve terms averaged over the whole train's span (mass spread evenly).
  const Scenario& sc = model_.scenario();
  double braked_level_kg = 0.0;
  for (int g = 0; g < n_; ++g)
    braked_level_kg += model_.mass(g).braked_mass_kg * level[static_cast<size_t>(g)];
  const double head = train_length_m_ + distance_m;
  return -rheostatic_N_ - DavisForce_N(sc.train, mass_kg_, speed_mps) -
         LineForce_N(model_.track(), mass_kg_, head - train_length_m_, head) -
         AirBrakeForce_N(sc.brake, braked_level_kg, speed_mps, 1.0) + mass_kg_ * w_mps2;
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
  const double t0 = post.time_s;
  double v0 = 0.0;
  for (int g = 0; g < n_; ++g)
    v0 += post.speed_mps[static_cast<size_t>(g)] * model_.mass(g).mass_kg;
  v0 /= mass_kg_;
  std::array<double, kMaxGroups> level0{};
  for (int g = 0; g < n_; ++g)
    level0[static_cast<size_t>(g)] = post.brake[static_cast<size_t>(g)].level;

  // Overspeed check: brake as hard and as soon as the rules allow.
  {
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
    const double margin = kmh_to_mps(opt_.speed_margin_kmh);
    std::array<double, kMaxGroups> level = level0;
    double v = v0, x = post.distance_m, t = t0;
    const double horizon = last_switch + 4.0 * model_.scenario().brake.apply_time_constant_s;
    while (t < horizon && x < route_m_) {
      // Steps of step_s over the first 6, then twice as long (the far plan is coarse anyway).
      const double h = t - t0 < 6.0 * opt_.step_s ? opt_.step_s : 2.0 * opt_.step_s;
      for (int g = 0; g < n_; ++g) {
        const auto gi = static_cast<size_t>(g);
        level[gi] =
            LevelAfter(level[gi], t + 0.5 * h >= p.switch_s[gi] ? p.then[gi] : p.first[gi], h);
      }
      const double f = NetForce_N(v, x, level, w);
      const double v1 = v + h * f / mass_kg_;
      x += 0.5 * h * (v + v1);
      t += h;
      v = v1;
      if (v > model_.track().min_speed_limit_mps(x, x + train_length_m_) - margin) {
        verdict.overspeed = true;
        break;
      }
      if (t >= last_switch && f < 0.0) break;  // every brake at its deepest and slowing down
    }
  }

  if (stop_when_unsafe && verdict.overspeed) return verdict;

  // Release-trap check: hold every applied notch to its end, release there, w = 0.
  bool any_applied = false;
  for (int g = 0; g < n_; ++g) any_applied |= rules.group[static_cast<size_t>(g)].notch != 0;
  if (any_applied) {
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
    const double need = min_release_mps_ + kmh_to_mps(opt_.release_margin_kmh);
    std::array<double, kMaxGroups> level = level0;
    double v = v0, x = post.distance_m, t = t0;
    for (;;) {
      // Groups whose hold has ended by now must be releasable at this speed (the force
      // is needed only when the speed is below it).
      for (int g = 0; g < n_; ++g) {
        const auto gi = static_cast<size_t>(g);
        if (pending[gi] && t + 1e-9 >= hold_end[gi]) {
          if (v < need && NetForce_N(v, x, level, 0.0) < 0.0) {
            verdict.release_trap = true;
            return verdict;
          }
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
      const double f = NetForce_N(v, x, level, 0.0);
      const double v1 = std::max(0.0, v + step * f / mass_kg_);
      x += 0.5 * step * (v + v1);
      t += step;
      v = v1;
    }
  }
  return verdict;
}

}  // namespace hhadp
