#include "trainer/rollout_policy.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "common/error.h"
#include "common/simulator.h"
#include "trainer/evaluation.h"
#include "trainer/rule_policies.h"
#include "trainer/table_policy.h"

namespace hhadp {

RolloutPolicy::RolloutPolicy(const LearningProblem& problem, Policy& base, std::string label)
    : problem_(problem),
      base_(base),
      label_(std::move(label)),
      rules_(problem.rules()),
      w_(VecN::Zero(problem.model().groups())) {}

bool RolloutPolicy::StepCost(const GroupState& s, RuleState& rs, const NotchAction& a,
                             GroupState& next, double& cost_N2) const {
  const GroupModel& m = problem_.model();
  const Scenario& sc = m.scenario();
  const double penalty_N2 = sc.trip.violation_penalty_N2;
  if (rules_.Check(rs, a, s.time_s, s.speed_mps) != Rule::kNone) cost_N2 += penalty_N2;
  rules_.Advance(rs, a, s.time_s);
  const StepOutcome o = m.Step(s, a, w_, next);
  cost_N2 += o.cost_N2;
  if (o.min_speed_margin_mps < 0.0) cost_N2 += penalty_N2;
  const double route_m = problem_.route_m();
  if (next.distance_m >= route_m) {
    if (ArrivalTime_s(s, next, route_m, m.decision_step_s()) > sc.trip.trip_time_s + 1e-9)
      cost_N2 += penalty_N2;
    return true;
  }
  if (o.stalled) {
    cost_N2 += problem_.LatenessCost_N2(next);
    return true;
  }
  return false;
}

double RolloutPolicy::CostToGo_N2(const GroupState& state, const RuleState& rules, int epoch) {
  const GroupModel& m = problem_.model();
  // As long as the simulator runs a trip.
  const int cap =
      static_cast<int>(std::ceil(TripOptions{}.time_cap_factor * m.scenario().epochs()));
  GroupState s = state;
  GroupState next = state;
  RuleState rs = rules;
  double cost_N2 = 0.0;
  for (; epoch < cap; ++epoch) {
    rules_.Enumerate(rs, s.time_s, s.speed_mps, rollout_allowed_);
    const DecisionContext ctx{m, rules_, s, rs, epoch, rollout_allowed_};
    if (StepCost(s, rs, base_.Decide(ctx), next, cost_N2)) return cost_N2;
    s = next;
  }
  return cost_N2 + problem_.LatenessCost_N2(s);
}

NotchAction RolloutPolicy::Decide(const DecisionContext& ctx) {
  auto score = [&](const NotchAction& a) {
    RuleState rs = ctx.rule_state;
    GroupState post;
    double cost_N2 = 0.0;
    if (!StepCost(ctx.state, rs, a, post, cost_N2)) cost_N2 += CostToGo_N2(post, rs, ctx.epoch + 1);
    return cost_N2;
  };
  // The base's own action first: ties keep it, so the rollout is never worse on a
  // deterministic trip.
  NotchAction best = base_.Decide(ctx);
  double best_score = score(best);
  // Already filtered: only feasible candidates where any is, guard-safe ones where any is.
  problem_.EvaluateControllerCandidates(ctx.state, ctx.rule_state, ctx.epoch, allowed_,
                                        candidates_);
  for (const Candidate& c : candidates_) {
    if (!ctx.Allows(c.action)) continue;
    const double s = score(c.action);
    if (s < best_score) {
      best_score = s;
      best = c.action;
    }
  }
  return best;
}

void RegisterRolloutPolicies(PolicyFactory& factory) {
  // Owns the loaded table (its problem and, for "rollout:DIR", the base policy).
  class Loaded : public Policy {
   public:
    Loaded(const std::string& dir, const Scenario& sc, bool table_base, std::string label)
        : table_(dir, sc, Algorithm::kAdp, "adp"),
          rule_(LearnerBaseRule(table_.problem().model()), RulePolicyOptions{}),
          rollout_(table_.problem(), table_base ? static_cast<Policy&>(table_) : rule_,
                   std::move(label)) {}
    std::string name() const override { return rollout_.name(); }
    void Reset() override {
      table_.Reset();
      rollout_.Reset();
    }
    NotchAction Decide(const DecisionContext& ctx) override { return rollout_.Decide(ctx); }

   private:
    LoadedTablePolicy table_;
    RulePolicy rule_;
    RolloutPolicy rollout_;
  };
  auto maker = [](bool table_base, const char* name) {
    return
        [table_base, name](const std::string& dir, const Scenario& sc) -> std::unique_ptr<Policy> {
          if (dir.empty()) throw InputError(fmt::format("policy '{}': give {}:DIR", name, name));
          // With a disturbance the rollouts' one assumed disturbance underestimates the
          // worst case, and the rollout ran over the limits (docs/RESULTS.md "Rollout").
          if (sc.trip.disturbance_max_mps2 > 0.0)
            throw InputError(
                fmt::format("policy '{}:{}': a rollout needs a scenario without disturbance "
                            "(case.disturbance_max_mps2 = {} m/s^2 here)",
                            name, dir, sc.trip.disturbance_max_mps2));
          return std::make_unique<Loaded>(dir, sc, table_base, name);
        };
  };
  factory.Register("rollout", maker(true, "rollout"),
                   "rollout:DIR  rollout over the ADP table of DIR (its policy as the base)");
  factory.Register("rollout_rule", maker(false, "rollout_rule"),
                   "rollout_rule:DIR  rollout over the table's base rule, with DIR's choices");
}

}  // namespace hhadp
