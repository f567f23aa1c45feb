#pragma once
// The control model that every learner and the exact DP share (MODEL.md §6):
// the group model, the brake rules, the aggregation, the disturbance model and the
// candidate evaluation of one decision epoch (Eq 22 prediction of every legal
// action, its rule state, cell, cost and feasibility).
//
// Feasibility (MODEL.md §6): an action is infeasible when its worst-case one-step
// outcome breaks the speed limit (w = w_max on every group, applied through the
// exact linear disturbance map: margin − max_g Δv_g(w_max)) or, at the last epoch
// N−1, when even with w = 0 it leaves the route unfinished. Infeasible actions are
// removed when a feasible one remains; otherwise every remaining action carries the
// penalty case.violation_penalty_N2 per broken condition in its cost. Among the
// feasible actions, those the rule look-ahead (trainer/learning/lookahead.h) predicts to make a
// later overspeed or a locked brake certain are removed too, when at least one
// feasible action passes it (no penalty: it is a prediction).
// Terminal: a post-decision state whose predicted lead distance reaches the route
// has value 0 (w ≥ 0 only adds distance); a pre-decision state at epoch N that has
// not arrived, or a stalled train, ends the path with the lateness cost
// violation_penalty_N2 · (1 + remaining distance / route length).
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "common/brake_rules.h"
#include "common/group_model.h"
#include "common/scenario.h"
#include "trainer/learning/aggregation.h"
#include "trainer/learning/lookahead.h"

namespace hhadp {

class AggregatedMdp;
struct TrainConfig;

// One legal action at a decision epoch, evaluated with the w = 0 prediction.
struct Candidate {
  NotchAction action;
  GroupState post;            // S^x_t (Eq 22)
  RuleState rules;            // rule state after the action
  std::uint64_t cell = 0;     // aggregation cell of S^x_t (unused when terminal)
  double step_cost_N2 = 0.0;  // C_t of MODEL.md §6 (mean over sub-steps of Σ f²/(n−1))
  double cost_N2 = 0.0;       // C_t + penalties
  bool feasible = true;
  bool terminal = false;        // the predicted lead distance reaches the route: V = 0
  bool lookahead_safe = true;   // trainer/learning/lookahead.h: no later violation predicted
  bool close_to_limit = false;  // within the controller's extra margin of a limit
};

class LearningProblem {
 public:
  // The problem a training configuration describes (aggregation, look-ahead and
  // disturbance model): what the trainer, its workers, the products and a loaded
  // policy all build.
  LearningProblem(const Scenario& scenario, const TrainConfig& config);
  // Parts of a configuration, for tests and the exact-DP oracle.
  LearningProblem(const Scenario& scenario, const AggregationConfig& aggregation,
                  const LookaheadOptions& lookahead = {}, const ControllerOptions& controller = {});

  const Scenario& scenario() const { return model_.scenario(); }
  const GroupModel& model() const { return model_; }
  const BrakeRules& rules() const { return rules_; }
  const Aggregation& aggregation() const { return aggregation_; }
  const Lookahead& lookahead() const { return lookahead_; }
  // The guard of the online controller (TablePolicy, rollouts): the training guard with
  // the controller's margins ([controller]), covering the gap between the group model
  // the table was learned on and the train it drives.
  const Lookahead& controller_lookahead() const {
    return controller_lookahead_ ? *controller_lookahead_ : lookahead_;
  }
  const ControllerOptions& controller() const { return controller_; }
  int horizon_epochs() const { return horizon_; }  // N = T / Δt
  double route_m() const { return route_m_; }

  // Disturbance model. 0 (default): w_g ~ U[0, w_max] i.i.d. (MODEL.md §3). L ≥ 1:
  // w_g uniform on the L levels {0, w_max/(L−1), ..., w_max} (L = 1: w = 0), the
  // discretized distribution of the aggregated MDP (trainer/learning/exact_dp.h).
  void set_disturbance_levels(int levels);
  int disturbance_levels() const { return levels_; }
  // w of one epoch of disturbance path `path` (all randomness from RandomStream).
  VecN Disturbance(std::uint64_t seed, std::uint64_t path, int epoch) const;
  // The L^n outcomes of the discretized disturbance (levels ≥ 1), equally likely.
  std::vector<VecN> DisturbanceOutcomes() const;

  // Representative-state snapping of the aggregated MDP (nullptr: none).
  void set_mdp(std::shared_ptr<const AggregatedMdp> mdp) { mdp_ = std::move(mdp); }
  const AggregatedMdp* mdp() const { return mdp_.get(); }

  // Evaluates every legal action at pre-decision state (s, rs, epoch) and applies the
  // feasibility filter. `out` is resized (no allocation once it has grown).
  // with_lookahead = false skips the rule look-ahead filter (every lookahead_safe stays
  // true): the learner applies it lazily, to the best-scored candidates first, with
  // LookaheadApplies() and the same result (trainer/learning/learner.cpp).
  void EvaluateCandidates(const GroupState& s, const RuleState& rs, int epoch,
                          std::vector<NotchAction>& allowed_scratch, std::vector<Candidate>& out,
                          bool with_lookahead = true) const;
  // The same, filtered by the controller's guard (controller_lookahead()); its wider
  // margin also holds in the one-step feasibility check (a candidate predicted to come
  // closer to a limit than the extra margin is infeasible when another is not).
  void EvaluateControllerCandidates(const GroupState& s, const RuleState& rs, int epoch,
                                    std::vector<NotchAction>& allowed_scratch,
                                    std::vector<Candidate>& out) const;
  // Lookahead::KeepWhenNoneSafe for the first `count` candidates of `c`, judged by
  // `guard` (`verdicts`: scratch); keep[i] is 0 or 1. Of candidates kept although an
  // overspeed is predicted, only those with the strongest dynamic-brake choice among
  // them stay (controlled dynamic brake; every choice is 0 otherwise).
  static void KeepWhenNoneSafe(const Lookahead& guard, const std::vector<Candidate>& c,
                               size_t count, std::vector<Lookahead::Verdict>& verdicts,
                               std::vector<char>& keep);
  // Whether the look-ahead filter applies to the feasibility-filtered candidates `c`:
  // the guard is on, there is a choice, and the candidates are feasible (it never
  // filters forced violations).
  bool LookaheadApplies(const std::vector<Candidate>& c) const {
    return lookahead_.options().enabled && c.size() > 1 && c.front().feasible;
  }
  // Lateness cost of a path that ends unarrived at `s`.
  double LatenessCost_N2(const GroupState& s) const;

  // Q-learning: joint actions (air notches × dynamic-brake choices) are coded
  // 0 .. action_count()−1.
  int action_count() const { return action_count_; }
  int ActionCode(const NotchAction& a) const;
  // The notches and dynamic-brake choice of a code (the inverse of ActionCode; the
  // choice's commands depend on the state and are not part of the code).
  NotchAction ActionOfCode(int code) const;
  // The learner's dynamic-brake choices (0: the dynamic brake is not a control).
  int dynamic_brake_options() const { return db_options_; }
  std::uint64_t QCell(std::uint64_t state_cell, const NotchAction& a) const {
    return state_cell * static_cast<std::uint64_t>(action_count_) +
           static_cast<std::uint64_t>(ActionCode(a));
  }
  std::uint64_t q_cells() const;

  // Heuristic value of a post-decision state no observation has reached yet
  // (learner.initial_value = "heuristic", docs/LEARNING.md "Initial values"):
  //   c̄ · remaining route (m) + 2 · violation_penalty_N2 if behind the LCS pace,
  // c̄ = the LCS trip's objective per metre on disturbance path 0; "behind the pace":
  // (T − t) · p < the rest of the route's time at the limit, p = (route time at the
  // limit) / (LCS trip time) ≤ 1. Computed once on first use (thread safe and
  // deterministic: every worker agrees).
  double PriorValue_N2(const GroupState& post) const;
  double prior_cost_per_m_N2() const;

  // Worst-case one-step speed gain of group g from w = w_max on every group.
  double worst_speed_gain_mps(int g) const { return worst_gain_mps_[static_cast<size_t>(g)]; }

 private:
  GroupModel model_;
  BrakeRules rules_;
  Aggregation aggregation_;
  Lookahead lookahead_;
  ControllerOptions controller_;
  std::unique_ptr<Lookahead> controller_lookahead_;  // null: the same margins as lookahead_
  // `extra_margin_mps`: kept below every limit in the one-step feasibility check too.
  void Evaluate(const GroupState& s, const RuleState& rs, int epoch,
                std::vector<NotchAction>& allowed, std::vector<Candidate>& out,
                const Lookahead* guard, double extra_margin_mps) const;
  // Pairs every legal air action with each dynamic-brake choice (controlled mode).
  void ExpandDynamicBrake(const GroupState& s, std::vector<NotchAction>& allowed) const;
  int db_options_ = 0;  // the learner's dynamic-brake choices; 0: "max" mode
  int horizon_ = 0;
  double route_m_ = 0.0;
  double w_max_ = 0.0;
  double penalty_N2_ = 0.0;
  int levels_ = 0;
  int action_count_ = 1;
  std::array<double, kMaxGroups> worst_gain_mps_{};
  std::shared_ptr<const AggregatedMdp> mdp_;
  mutable std::once_flag prior_once_;
  mutable double prior_per_m_N2_ = 0.0;
  mutable double prior_pace_ = 1.0;
};

}  // namespace hhadp
