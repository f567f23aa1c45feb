#include "trainer/policies/rollout_policy.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "common/error.h"
#include "common/full_model.h"
#include "common/rule_policies.h"
#include "common/simulator.h"
#include "common/units.h"
#include "trainer/policies/evaluation.h"
#include "trainer/policies/table_policy.h"

namespace hhadp {

namespace {

// The models a rollout runs on: their state, step and group view (what the base sees).
struct GroupPlant {
  using State = GroupState;
  const GroupModel& model;
  StepOutcome Step(const State& s, const NotchAction& a, const VecN& w, State& next) const {
    return model.Step(s, a, w, next);
  }
  GroupState View(const State& s) const { return s; }
};

struct FullPlant {
  using State = FullState;
  const FullModel& model;
  StepOutcome Step(const State& s, const NotchAction& a, const VecN& w, State& next) const {
    return model.Step(s, a, w, next);
  }
  GroupState View(const State& s) const { return model.GroupView(s); }
};

}  // namespace

RolloutPolicy::RolloutPolicy(const LearningProblem& problem, Policy& base, std::string label,
                             RolloutModel model)
    : problem_(problem),
      base_(base),
      label_(std::move(label)),
      model_(model),
      rules_(problem.rules()),
      w_(VecN::Zero(problem.model().groups())),
      speed_margin_mps_(kmh_to_mps(problem.controller().speed_margin_kmh)) {}

template <class Plant>
bool RolloutPolicy::StepCost(const Plant& plant, const typename Plant::State& s,
                             const GroupState& sv, RuleState& rs, const NotchAction& a,
                             typename Plant::State& next, GroupState& nv,
                             RolloutScore& score) const {
  const GroupModel& m = problem_.model();
  const Scenario& sc = m.scenario();
  if (rules_.Check(rs, a, sv.time_s, sv.speed_mps) != Rule::kNone) ++score.violations;
  rules_.Advance(rs, a, sv.time_s);
  const StepOutcome o = plant.Step(s, a, w_, next);
  score.cost_N2 += o.cost_N2;
  if (o.min_speed_margin_mps < 0.0)
    ++score.violations;
  else if (o.min_speed_margin_mps < speed_margin_mps_)
    ++score.near_limit;
  nv = plant.View(next);
  const double route_m = problem_.route_m();
  if (nv.distance_m >= route_m) {
    const double late_s = ArrivalTime_s(sv, nv, route_m, m.decision_step_s()) - sc.trip.trip_time_s;
    if (late_s > 1e-9) {
      ++score.violations;
      score.late_s += late_s;
    }
    return true;
  }
  if (o.stalled) {
    score.NotArrived(route_m - nv.distance_m);
    return true;
  }
  return false;
}

template <class Plant>
RolloutScore RolloutPolicy::CostToGoOn(const Plant& plant, const typename Plant::State& state,
                                       const RuleState& rules, int epoch) {
  const GroupModel& m = problem_.model();
  // As long as the simulator runs a trip.
  const int cap =
      static_cast<int>(std::ceil(TripOptions{}.time_cap_factor * m.scenario().epochs()));
  typename Plant::State s = state;
  typename Plant::State next = state;
  GroupState view = plant.View(s);
  GroupState next_view;
  RuleState rs = rules;
  RolloutScore score;
  for (; epoch < cap; ++epoch) {
    rules_.Enumerate(rs, view.time_s, view.speed_mps, rollout_allowed_);
    const DecisionContext ctx{m, rules_, view, rs, epoch, rollout_allowed_};
    if (StepCost(plant, s, view, rs, base_.Decide(ctx), next, next_view, score)) return score;
    std::swap(s, next);
    std::swap(view, next_view);
  }
  score.NotArrived(problem_.route_m() - view.distance_m);
  return score;
}

double RolloutPolicy::CostToGo_N2(const GroupState& state, const RuleState& rules, int epoch) {
  const RolloutScore score = CostToGoOn(GroupPlant{problem_.model()}, state, rules, epoch);
  return score.cost_N2 + score.violations * problem_.model().scenario().trip.violation_penalty_N2;
}

template <class Plant>
NotchAction RolloutPolicy::DecideOn(const Plant& plant, const typename Plant::State& now,
                                    const DecisionContext& ctx) {
  typename Plant::State post = now;
  GroupState post_view;
  auto score = [&](const NotchAction& a) {
    RuleState rs = ctx.rule_state;
    RolloutScore sc;
    if (!StepCost(plant, now, ctx.state, rs, a, post, post_view, sc))
      sc += CostToGoOn(plant, post, rs, ctx.epoch + 1);
    return sc;
  };
  // The base's own action first: ties keep it, so the rollout never scores worse than
  // its base on a deterministic trip of the plant.
  NotchAction best = base_.Decide(ctx);
  RolloutScore best_score = score(best);
  // Already filtered: only feasible candidates where any is, guard-safe ones where any is.
  problem_.EvaluateControllerCandidates(ctx.state, ctx.rule_state, ctx.epoch, allowed_,
                                        candidates_);
  for (const Candidate& c : candidates_) {
    if (!ctx.Allows(c.action)) continue;
    const RolloutScore s = score(c.action);
    if (s < best_score) {
      best_score = s;
      best = c.action;
    }
  }
  return best;
}

NotchAction RolloutPolicy::Decide(const DecisionContext& ctx) {
  if (model_ == RolloutModel::kGroup) return DecideOn(GroupPlant{problem_.model()}, ctx.state, ctx);
  if (ctx.full_model == nullptr || ctx.full_state == nullptr)
    CheckPolicyModel(*this, label_, EvaluationModel::kGroup);  // throws: no full state here
  return DecideOn(FullPlant{*ctx.full_model}, *ctx.full_state, ctx);
}

void CheckRolloutScenario(const Scenario& scenario, const std::string& spec) {
  if (scenario.trip.disturbance_max_mps2 > 0.0)
    throw InputError(
        fmt::format("policy '{}': a rollout needs a scenario without disturbance "
                    "(case.disturbance_max_mps2 = {} m/s^2 here)",
                    spec, scenario.trip.disturbance_max_mps2));
}

void RegisterRolloutPolicies(PolicyFactory& factory) {
  // Owns the loaded table (its problem and, for "rollout:DIR", the base policy).
  class Loaded : public Policy {
   public:
    Loaded(const std::string& dir, const Scenario& sc, bool table_base, RolloutModel model,
           std::string label)
        : table_(dir, sc, Algorithm::kAdp, "adp"),
          rule_(LearnerBaseRule(table_.problem().model()), RulePolicyOptions{}),
          rollout_(table_.problem(), table_base ? static_cast<Policy&>(table_) : rule_,
                   std::move(label), model) {}
    std::string name() const override { return rollout_.name(); }
    void Reset() override { rollout_.Reset(); }
    NotchAction Decide(const DecisionContext& ctx) override { return rollout_.Decide(ctx); }
    bool needs_full_model() const override { return rollout_.needs_full_model(); }

   private:
    LoadedTablePolicy table_;
    RulePolicy rule_;
    RolloutPolicy rollout_;
  };
  auto maker = [](bool table_base, RolloutModel model, const char* name) {
    return [table_base, model, name](const std::string& dir,
                                     const Scenario& sc) -> std::unique_ptr<Policy> {
      if (dir.empty()) throw InputError(fmt::format("policy '{}': give {}:DIR", name, name));
      CheckRolloutScenario(sc, fmt::format("{}:{}", name, dir));
      return std::make_unique<Loaded>(dir, sc, table_base, model, name);
    };
  };
  factory.Register("rollout", maker(true, RolloutModel::kGroup, "rollout"),
                   "rollout:DIR  rollout over the ADP table of DIR (its policy as the base)");
  factory.Register("rollout_rule", maker(false, RolloutModel::kGroup, "rollout_rule"),
                   "rollout_rule:DIR  rollout over the table's base rule, with DIR's choices");
  factory.Register("rollout_full", maker(true, RolloutModel::kFull, "rollout_full"),
                   "rollout_full:DIR  rollout:DIR rolling out on the full model (--model full)");
  factory.Register(
      "rollout_rule_full", maker(false, RolloutModel::kFull, "rollout_rule_full"),
      "rollout_rule_full:DIR  rollout_rule:DIR rolling out on the full model (--model full)");
}

}  // namespace hhadp
