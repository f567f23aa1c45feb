#pragma once
// Rollout (Bertsekas, "Rollout, Policy Iteration, and Distributed Reinforcement
// Learning", 2020): one step of policy improvement over a base policy, computed online.
// At each decision every candidate of the learning problem (the controller's candidates:
// air notch × dynamic-brake choice, filtered by its guard) and the base's own action are
// scored by the epoch cost plus the cost of running the base from the state it leads to
// until the end of the trip on the group model, with w = 0. The lowest score
// decides; ties keep the base's action. A speed-limit epoch, a broken rule or a late
// arrival in a rollout costs violation_penalty_N2 each.
//
// On a deterministic trip of the group model the rollout costs at most what its base
// costs: the base's action is always scored, and its score is the base's own cost-to-go
// (docs/LEARNING.md "Rollout"). On the full train it is an estimate that the
// evaluation judges. The policy specs refuse a scenario with a disturbance
// (RegisterRolloutPolicies).
#include <string>
#include <vector>

#include "common/policy.h"
#include "trainer/learning_problem.h"

namespace hhadp {

class PolicyFactory;

class RolloutPolicy : public Policy {
 public:
  // `problem` gives the candidates and the model, `base` the policy improved on; both
  // must outlive the policy. `base` must decide from the context alone (rules and
  // table policies do).
  RolloutPolicy(const LearningProblem& problem, Policy& base, std::string label);
  std::string name() const override { return label_; }
  NotchAction Decide(const DecisionContext& ctx) override;

  // The base's cost from (state, rules) at `epoch` to the end of the trip, penalties
  // included.
  double CostToGo_N2(const GroupState& state, const RuleState& rules, int epoch);

 private:
  // Adds the cost of one epoch of `a` from (s, rs) to `cost_N2`, penalties included;
  // advances `rs` and writes the state to `next`. True once the trip is over (the
  // route's end reached, or the train stalled).
  bool StepCost(const GroupState& s, RuleState& rs, const NotchAction& a, GroupState& next,
                double& cost_N2) const;
  const LearningProblem& problem_;
  Policy& base_;
  std::string label_;
  BrakeRules rules_;
  VecN w_;
  std::vector<NotchAction> allowed_;  // of the decision
  std::vector<NotchAction> rollout_allowed_;
  std::vector<Candidate> candidates_;
};

// Adds "rollout:DIR" (the table of `hhadp train --out DIR` as the base) and
// "rollout_rule:DIR" (the table's base rule, LearnerBaseRule, with DIR's candidates),
// for scenarios without disturbance only (InputError otherwise).
void RegisterRolloutPolicies(PolicyFactory& factory);

}  // namespace hhadp
