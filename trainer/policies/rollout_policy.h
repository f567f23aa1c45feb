#pragma once
// Rollout (Bertsekas, "Rollout, Policy Iteration, and Distributed Reinforcement
// Learning", 2020): one step of policy improvement over a base policy, computed online.
// At each decision every candidate of the learning problem (the controller's candidates:
// air notch × dynamic-brake choice, filtered by its guard) and the base's own action are
// scored by the epoch cost plus the cost of running the base from the state it leads to
// until the end of the trip, with w = 0: on the group model, or (RolloutModel::kFull) on
// the 220-vehicle model from the full train's state. The lowest score decides; ties
// keep the base's action. Scores compare lexicographically: fewer violations (an epoch
// over a speed limit, a broken rule, a late arrival) first, then less lateness, then
// fewer epochs within [controller] speed_margin_kmh of a limit, then less cost, so
// no penalty scale can trade a violation, or the margin, for force.
//
// On a deterministic trip of the model it rolls out on, the rollout's trip scores no
// worse than its base's: the base's action is always scored, and its score is the
// base's own cost-to-go (docs/LEARNING.md "Rollout"). So it costs no more than its base
// where the base keeps the margin, and may spend force to keep it where the base does
// not. On any other trip it is an estimate that the evaluation judges. The policy specs refuse a
// scenario with a disturbance (RegisterRolloutPolicies).
#include <string>
#include <vector>

#include "common/policy.h"
#include "trainer/learning/learning_problem.h"

namespace hhadp {

class PolicyFactory;

// What a rollout scores, in rank order: violations, a missed arrival's shortfall,
// lateness, epochs near a limit, the trip cost.
struct RolloutScore {
  int violations = 0;    // epochs over a limit, broken rules, a late or missed arrival
  double short_m = 0.0;  // of the route, where the trip ended without arriving
  double late_s = 0.0;   // arrival past T
  int near_limit = 0;    // epochs within the controller's speed margin of a limit, not over it
  double cost_N2 = 0.0;  // Σ C_t
  void NotArrived(double remaining_m) {
    ++violations;
    short_m += remaining_m;
  }
  RolloutScore& operator+=(const RolloutScore& o) {
    violations += o.violations;
    short_m += o.short_m;
    late_s += o.late_s;
    near_limit += o.near_limit;
    cost_N2 += o.cost_N2;
    return *this;
  }
  bool operator<(const RolloutScore& o) const {
    if (violations != o.violations) return violations < o.violations;
    if (short_m != o.short_m) return short_m < o.short_m;
    if (late_s != o.late_s) return late_s < o.late_s;
    if (near_limit != o.near_limit) return near_limit < o.near_limit;
    return cost_N2 < o.cost_N2;
  }
};

// The model the rollouts run on. kFull needs the full train's state in the decision
// context (a trip of the full model) and refuses to decide without it.
enum class RolloutModel { kGroup, kFull };

class RolloutPolicy : public Policy {
 public:
  // `problem` gives the candidates and the model, `base` the policy improved on; both
  // must outlive the policy. `base` must decide from the context alone (rules and
  // table policies do).
  RolloutPolicy(const LearningProblem& problem, Policy& base, std::string label,
                RolloutModel model = RolloutModel::kGroup);
  std::string name() const override { return label_; }
  void Reset() override { base_.Reset(); }
  NotchAction Decide(const DecisionContext& ctx) override;
  bool needs_full_model() const override { return model_ == RolloutModel::kFull; }

  // The base's cost on the group model from (state, rules) at `epoch` to the end of
  // the trip, violation_penalty_N2 per violation included.
  double CostToGo_N2(const GroupState& state, const RuleState& rules, int epoch);

 private:
  // Decide with rollouts on `plant` (trainer/policies/rollout_policy.cpp) from its state `now`.
  template <class Plant>
  NotchAction DecideOn(const Plant& plant, const typename Plant::State& now,
                       const DecisionContext& ctx);
  // The base's cost on `plant` from `state` at `epoch` to the end of the trip.
  template <class Plant>
  RolloutScore CostToGoOn(const Plant& plant, const typename Plant::State& state,
                          const RuleState& rules, int epoch);
  // Adds one epoch of `a` from (s, rs) to `score`, `sv` being s's group view; advances
  // `rs` and writes the state to `next` and its view to `nv`. True once the trip is over
  // (the route's end reached, or the train stalled).
  template <class Plant>
  bool StepCost(const Plant& plant, const typename Plant::State& s, const GroupState& sv,
                RuleState& rs, const NotchAction& a, typename Plant::State& next, GroupState& nv,
                RolloutScore& score) const;
  const LearningProblem& problem_;
  Policy& base_;
  std::string label_;
  RolloutModel model_;
  BrakeRules rules_;
  VecN w_;
  double speed_margin_mps_;           // [controller] speed_margin_kmh
  std::vector<NotchAction> allowed_;  // of the decision
  std::vector<NotchAction> rollout_allowed_;
  std::vector<Candidate> candidates_;
};

// InputError naming `spec` for a scenario a rollout refuses: one with a disturbance,
// which the rollouts' one assumed disturbance underestimates (docs/RESULTS.md "Rollout").
void CheckRolloutScenario(const Scenario& scenario, const std::string& spec);

// Adds "rollout:DIR" (the table of `hhadp train --out DIR` as the base) and
// "rollout_rule:DIR" (the table's base rule, LearnerBaseRule, with DIR's candidates),
// rolling out on the group model, and "rollout_full:DIR", "rollout_rule_full:DIR", the
// same rolling out on the full model (evaluate --model full only); for scenarios
// without disturbance only (InputError otherwise).
void RegisterRolloutPolicies(PolicyFactory& factory);

}  // namespace hhadp
