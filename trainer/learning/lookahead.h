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
//     notch; a released group applies the deepest notch once σ has passed; a
//     controlled dynamic brake rises from its state to the envelope at its rate), with a
//     constant disturbance `disturbance_fraction`·w_max on every group; unsafe if the
//     speed exceeds the lowest limit over the train's span minus `speed_margin_kmh`
//     before it turns around;
//   release-trap check — w = 0, every applied group holds its notch to the end of its
//     hold and releases then; unsafe if at that moment the speed is below the minimum
//     release speed plus kReleaseMargin_kmh while the train decelerates (a
//     controlled dynamic brake eased to set_least_dynamic_brake_N, default 0);
//   arrival check — the fastest legal running from here: every applied group holds its
//     notch to the end of its hold and releases then (it cannot below the minimum
//     release speed), no group applies again, w = 0, and the speed never exceeds the
//     lowest limit over the train's span minus kArrivalSpeedMargin_kmh (a driver
//     holding the limit), every locomotive at F_max (with arrival_least_dynamic_brake, a
//     controlled dynamic brake eased from its state to set_least_dynamic_brake_N at its
//     rate); unsafe if the route's end is reached later than T − `arrival_margin_s`,
//     i.e. on-time arrival is impossible after this action.
// Point mass, coarse steps and a mean disturbance make this an estimate, not a proof:
// the one-step worst-case filter stays in force, the guard only removes candidates
// when others pass it, and a candidate it removes is never penalised. When none
// passes, the filter keeps the candidates that still run fastest (KeepWhenNoneSafe).
#include <vector>

#include "common/brake_rules.h"
#include "common/group_model.h"
#include "common/name_value.h"

namespace hhadp {

// The guard's settings: the [problem] keys of a training file, and the controller's
// margins ([controller], ControllerOptions) where it guards the online controller.
struct LookaheadOptions {
  double disturbance_fraction = 0.7;  // of w_max, on every group, overspeed check
  double speed_margin_kmh = 1.0;      // overspeed check: kept under every limit
  double arrival_margin_s = 5.0;      // arrival check: the fastest running arrives this early
  // Overspeed check: the fastest group's lead over the train's mean speed is kept
  // throughout (soft group couplings, e.g. train.group_coupling = "equivalent", let the
  // groups swing ±1 km/h around the mean).
  bool group_spread = false;
  // Overspeed check: go on while the train slows down until it is also under the
  // limits of the next 30 s at its speed (a lower limit ahead), not only until it
  // decelerates.
  bool until_clear = false;
  // Arrival check with a controlled dynamic brake: the fastest running holds the
  // policy's least total dynamic brake (set_least_dynamic_brake_N), not F_max on every
  // locomotive (an estimate that errs late, the default).
  bool arrival_least_dynamic_brake = false;
  // Not training-file keys: ablations and tests turn the guard or its arrival check
  // off, or change its step.
  bool enabled = true;
  bool arrival = true;
  double step_s = 5.0;
  void Validate() const;  // throws InputError naming the key (problem.<key>)

  // Keys of the training file's [problem] table.
  template <class A>
  void Serialize(A* a) {
    a->Visit(MakeNameValue("lookahead_disturbance_fraction", &disturbance_fraction));
    a->Visit(MakeNameValue("lookahead_speed_margin_kmh", &speed_margin_kmh));
    a->Visit(MakeNameValue("lookahead_arrival_margin_s", &arrival_margin_s));
    a->Visit(MakeNameValue("lookahead_group_spread", &group_spread));
    a->Visit(MakeNameValue("lookahead_until_clear", &until_clear));
    a->Visit(MakeNameValue("lookahead_arrival_least_dynamic_brake", &arrival_least_dynamic_brake));
  }
};

// The online controller's margins ([controller] of a training file): the table policy's
// guard and one-step check keep them, and a rollout ranks the epochs within
// speed_margin_kmh of a limit after lateness and before cost. The controller drives the
// full train, which runs a little differently from the group model training sees, so
// it may keep more in hand than training does.
struct ControllerOptions {
  double speed_margin_kmh = 1.0;
  double arrival_margin_s = 5.0;
  void Validate() const;  // throws InputError naming the key (controller.<key>)
  // The guard's options with these margins.
  LookaheadOptions Guard(const LookaheadOptions& training) const {
    LookaheadOptions o = training;
    o.speed_margin_kmh = speed_margin_kmh;
    o.arrival_margin_s = arrival_margin_s;
    return o;
  }
  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(speed_margin_kmh));
    a->Visit(HHADP_NVP(arrival_margin_s));
  }
};

class Lookahead;

class Lookahead {
 public:
  // The release-trap check's margin above the minimum release speed, and how far under
  // the limits the arrival check's fastest running holds.
  static constexpr double kReleaseMargin_kmh = 3.0;
  static constexpr double kArrivalSpeedMargin_kmh = 2.0;

  Lookahead(const GroupModel& model, const LookaheadOptions& options);

  struct Verdict {
    bool overspeed = false;          // a later overspeed is predicted whatever is done
    bool release_trap = false;       // an applied group cannot release at its hold end
    bool late = false;               // even the fastest legal running arrives after T
    double fastest_arrival_s = 0.0;  // of the arrival check (when it ran)
    bool safe() const { return !overspeed && !release_trap && !late; }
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
  // The least total dynamic brake the policy can command (controlled dynamic brake):
  // what the release-trap check eases to (default 0) and, with
  // arrival_least_dynamic_brake, what the arrival check's fastest running holds.
  void set_least_dynamic_brake_N(double total_N);

  // The candidates a filter keeps when none is safe, from their full verdicts (Check):
  // those only late, if any, and of those the ones with the earliest fastest arrival
  // (within kArrivalTie_s): the train then runs as fast as it still can. If every one
  // breaks the overspeed or release-trap check, all of them. Sets keep[i] to 0 or 1.
  static void KeepWhenNoneSafe(const std::vector<Verdict>& verdicts, std::vector<char>& keep);
  static constexpr double kArrivalTie_s = 0.5;

 private:
  // Brake plan of the overspeed check: per group, target β `first` until `switch_s`
  // (delay included), then `then`.
  struct Plan {
    std::array<double, kMaxGroups> first{};
    std::array<double, kMaxGroups> then{};
    std::array<double, kMaxGroups> switch_s{};
  };
  // `db_N`: the locomotives' dynamic brake in total.
  double NetForce_N(double speed_mps, double distance_m,
                    const std::array<double, kMaxGroups>& level, double w_mps2, double db_N) const;
  double LevelAfter(double level, double target, double h_s) const;
  // Every check; with `stop_when_unsafe` the later ones are skipped after a failed one.
  Verdict Run(const GroupState& post, const RuleState& rules, bool stop_when_unsafe) const;
  // The overspeed and release-trap checks from `post` (v0: the train's mean speed,
  // level0: each group's brake level).
  bool Overspeeds(const GroupState& post, const RuleState& rules, double v0,
                  const std::array<double, kMaxGroups>& level0) const;
  bool ReleaseTrapped(const GroupState& post, const RuleState& rules, double v0,
                      const std::array<double, kMaxGroups>& level0) const;
  // The arrival time of the fastest legal running from `post` (see above).
  double FastestArrival_s(const GroupState& post, const RuleState& rules, double v0,
                          const std::array<double, kMaxGroups>& level0) const;
  // One group's brake in the fastest running: its notch, the end of its hold, and the
  // target level in force and the one that follows at switch_at (after the delay).
  struct FastGroup {
    int notch = 0;
    double release_at = 0.0;
    double now = 0.0, next = 0.0;
    double switch_at = 0.0;
  };
  // The fastest running from time t at (x, v); `free_s`: when the air-filled time of
  // every group has passed. With `use_table`, once every brake is released and free
  // again the rest is read from ttg_ (it starts from such a state).
  // `db_N`: the total dynamic brake at t, eased to fast_db_N_ as the checks ease it.
  double FastRun(double t, double x, double v, std::array<FastGroup, kMaxGroups> grp,
                 std::array<double, kMaxGroups> level, double free_s, bool use_table,
                 double db_N) const;
  // Time to go of the fastest running from (x, v) with every brake released and free,
  // interpolated in ttg_.
  double TimeToGo_s(double x, double v) const;
  // Fills ttg_ (arrival check on), with the fastest running's dynamic brake in force.
  void BuildTimeToGo();

  const GroupModel& model_;
  LookaheadOptions opt_;
  int n_ = 0;
  double mass_kg_ = 0.0;  // whole train
  double rheostatic_N_ = 0.0;
  double least_db_N_ = 0.0;  // the release-trap check's dynamic brake
  double fast_db_N_ = 0.0;   // the fastest running's dynamic brake
  // The total dynamic brake's rate limit (all locomotives): how fast the overspeed
  // check raises it and the fastest running eases it.
  double raise_rate_N_per_s_ = 0.0;
  double train_length_m_ = 0.0;
  double route_m_ = 0.0;
  double w_max_ = 0.0;
  double hold_s_ = 0.0;  // τ
  double fill_s_ = 0.0;  // σ
  double min_release_mps_ = 0.0;
  double trip_time_s_ = 0.0;
  // The track under the whole train after travelling x, every kSpanStep_m: the mean
  // line resistance (interpolated) and the lowest limit (over the step's spans).
  static constexpr double kSpanStep_m = 10.0;
  std::vector<double> span_line_N_per_kN_;
  std::vector<double> span_limit_mps_;
  double SpanLine_N_per_kN(double x) const;
  double SpanLimit_mps(double x) const;
  // TimeToGo_s on a grid: distance every ttg_dx_m_, speed every ttg_dv_mps_.
  std::vector<double> ttg_;
  double ttg_dx_m_ = 50.0, ttg_dv_mps_ = 0.5;
  std::size_t ttg_nx_ = 0, ttg_nv_ = 0;
  double decay_apply_ = 0.0;                    // e^{−step/T_apply}
  double decay_release_ = 0.0;                  // e^{−step/T_release}
  double deepest_ = 0.0;                        // β of the deepest notch
  std::vector<double> beta_;                    // β per notch index
  std::array<double, kMaxGroups> delay_s_{};    // per group
  std::array<double, kMaxGroups> braked_kg_{};  // air-braked mass per group
};

}  // namespace hhadp
