#pragma once
// Timing of one air-brake channel (a group, or a wagon in the full model), MODEL.md §3:
// a command changes nothing until its delay has passed; then the developed service
// coefficient approaches the new target exponentially with T_apply (rising) or
// T_release (falling). Exact in time: no integration error.
#include <array>
#include <cmath>

namespace hhadp {

struct BrakeChannel {
  struct Pending {
    double activation_time_s = 0.0;
    double target = 0.0;
  };
  static constexpr int kMaxPending = 4;

  double level = 0.0;   // developed service coefficient β (0 = released)
  double target = 0.0;  // the level it is moving towards
  std::array<Pending, kMaxPending> pending{};
  int pending_count = 0;

  // Queue a command issued at time_s that takes effect after delay_s. If the queue
  // is full the oldest pending command is applied early (cannot happen under the
  // brake rules, whose minimum hold is far longer than any delay).
  void command(double time_s, double delay_s, double new_target) {
    if (pending_count == kMaxPending) {
      target = pending[0].target;
      pop_front();
    }
    pending[static_cast<size_t>(pending_count++)] = {time_s + delay_s, new_target};
  }

  // Time of the next activation, or +inf.
  double next_activation_s() const {
    return pending_count > 0 ? pending[0].activation_time_s : INFINITY;
  }

  // Activate every command due at or before time_s (call at segment boundaries).
  void activate_due(double time_s, double tolerance_s = 1e-9) {
    while (pending_count > 0 && pending[0].activation_time_s <= time_s + tolerance_s) {
      target = pending[0].target;
      pop_front();
    }
  }

  // Level after dt with no activation inside (exact exponential law).
  double level_after(double dt_s, double apply_tc_s, double release_tc_s) const {
    if (level == target) return level;
    const double tc = target > level ? apply_tc_s : release_tc_s;
    return target + (level - target) * std::exp(-dt_s / tc);
  }
  // Same with a precomputed decay factor e^{-dt/T} for each direction.
  double level_after_factor(double apply_factor, double release_factor) const {
    if (level == target) return level;
    return target + (level - target) * (target > level ? apply_factor : release_factor);
  }

 private:
  void pop_front() {
    for (int i = 1; i < pending_count; ++i)
      pending[static_cast<size_t>(i - 1)] = pending[static_cast<size_t>(i)];
    --pending_count;
  }
};

}  // namespace hhadp
