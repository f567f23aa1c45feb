#pragma once
// Rule look-ahead for the learners (MODEL.md §6 "enforced by feasibility"; departure
// documented in docs/LEARNING.md "Look-ahead guard"). The one-step feasibility filter
// of LearningProblem sees only the next 2 s, but two brake rules commit the train for
// much longer:
//   - after a release, no group may re-apply before the air-filled time σ = 130 s
//     (Eq 13): a release at too high a speed makes a later overspeed certain;
//   - an applied notch is held at least τ = 60 s (Eq 14) and may not be released
//     below the minimum release speed: an application whose hold ends below that
//     speed locks the brake on until the train stops (a certain late arrival).
// The guard answers, for a post-decision state and its rule state, whether each
// commitment can still be met. It integrates the train as ONE point mass (the group
// forces of MODEL.md §3 summed, grade and curve averaged over the train's span,
// coupler forces cancel) with
// steps of `step_s`, every group's brake level following its target with its delay
// and the first-order lags T_apply / T_release:
//   overspeed check — every group brakes as hard as the rules let it, as soon as they
//     let it (an applied group holds its notch until τ has passed, then the deepest
//     notch; a released group applies the deepest notch once σ has passed), with a
//     constant disturbance `disturbance_fraction`·w_max on every group; unsafe if the
//     speed exceeds the lowest limit over the train's span minus `speed_margin_kmh`
//     before it turns around;
//   release-trap check — w = 0, every applied group holds its notch to the end of its
//     hold and releases then; unsafe if at that moment the speed is below the minimum
//     release speed plus `release_margin_kmh` while the train decelerates.
// Point mass, coarse steps and a mean disturbance make this an estimate, not a proof:
// the one-step worst-case filter stays in force, the guard only removes candidates
// when others pass it, and a candidate it removes is never penalised.
#include "common/brake_rules.h"
#include "common/group_model.h"
#include "common/name_value.h"

namespace hhadp {

struct LookaheadOptions {
  bool enabled = true;
  double step_s = 5.0;
  double disturbance_fraction = 0.7;  // of w_max, on every group, overspeed check
  double speed_margin_kmh = 1.0;
  double release_margin_kmh = 3.0;
  void Validate() const;  // throws InputError naming the key (problem.lookahead_*)

  // Keys of the training file's [problem] table.
  template <class A>
  void Serialize(A* a) {
    a->Visit(MakeNameValue("lookahead", &enabled));
    a->Visit(MakeNameValue("lookahead_step_s", &step_s));
    a->Visit(MakeNameValue("lookahead_disturbance_fraction", &disturbance_fraction));
    a->Visit(MakeNameValue("lookahead_speed_margin_kmh", &speed_margin_kmh));
    a->Visit(MakeNameValue("lookahead_release_margin_kmh", &release_margin_kmh));
  }
};

class Lookahead {
 public:
  Lookahead(const GroupModel& model, const LookaheadOptions& options);

  struct Verdict {
    bool overspeed = false;     // a later overspeed is predicted whatever is done
    bool release_trap = false;  // an applied group cannot release at its hold end
    bool safe() const { return !overspeed && !release_trap; }
  };
  // `post`: S^x (after Predict), `rules`: the rule state after the action.
  Verdict Check(const GroupState& post, const RuleState& rules) const {
    return Run(post, rules, false);
  }
  // Check(...).safe(), without the release-trap run once an overspeed is predicted
  // (the learners' hot path needs only the answer).
  bool Safe(const GroupState& post, const RuleState& rules) const {
    return Run(post, rules, true).safe();
  }
  const LookaheadOptions& options() const { return opt_; }

 private:
  // Brake plan of the overspeed check: per group, target β `first` until `switch_s`
  // (delay included), then `then`.
  struct Plan {
    std::array<double, kMaxGroups> first{};
    std::array<double, kMaxGroups> then{};
    std::array<double, kMaxGroups> switch_s{};
  };
  double NetForce_N(double speed_mps, double distance_m,
                    const std::array<double, kMaxGroups>& level, double w_mps2) const;
  double LevelAfter(double level, double target, double h_s) const;
  // Both checks; with `stop_when_unsafe` the second is skipped after a failed first.
  Verdict Run(const GroupState& post, const RuleState& rules, bool stop_when_unsafe) const;

  const GroupModel& model_;
  LookaheadOptions opt_;
  int n_ = 0;
  double mass_kg_ = 0.0;  // whole train
  double rheostatic_N_ = 0.0;
  double train_length_m_ = 0.0;
  double route_m_ = 0.0;
  double w_max_ = 0.0;
  double hold_s_ = 0.0;  // τ
  double fill_s_ = 0.0;  // σ
  double min_release_mps_ = 0.0;
  double decay_apply_ = 0.0;                  // e^{−step/T_apply}
  double decay_release_ = 0.0;                // e^{−step/T_release}
  double deepest_ = 0.0;                      // β of the deepest notch
  std::vector<double> beta_;                  // β per notch index
  std::array<double, kMaxGroups> delay_s_{};  // per group
};

}  // namespace hhadp
