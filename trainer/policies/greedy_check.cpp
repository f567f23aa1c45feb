#include "trainer/policies/greedy_check.h"

#include <algorithm>
#include <limits>

#include "common/error.h"
#include "common/rule_policies.h"
#include "trainer/policies/table_policy.h"

namespace hhadp {
namespace {

// Counts the greedy action per pre-decision cell (the policy table).
class Recorder : public Policy {
 public:
  Recorder(TablePolicy& inner, const LearningProblem& problem, GreedyRun& run)
      : inner_(inner), problem_(problem), run_(run) {}
  std::string name() const override { return inner_.name(); }
  void Reset() override { inner_.Reset(); }
  long fallbacks() const override { return inner_.fallbacks(); }
  NotchAction Decide(const DecisionContext& ctx) override {
    const NotchAction a = inner_.Decide(ctx);
    ++run_.decisions[problem_.aggregation().Index(ctx.state, ctx.rule_state, ctx.epoch)]
                    [problem_.ActionCode(a)];
    return a;
  }

 private:
  TablePolicy& inner_;
  const LearningProblem& problem_;
  GreedyRun& run_;
};

}  // namespace

GreedyRun RunGreedy(const LearningProblem& problem, const TableReader& table, Algorithm algorithm,
                    int trips, bool keep_first_trip) {
  const Scenario& sc = problem.scenario();
  GreedyRun run;
  TablePolicy greedy(
      problem, table, algorithm,
      std::make_unique<RulePolicy>(LearnerBaseRule(problem.model()), RulePolicyOptions{}));
  Recorder rec(greedy, problem, run);
  GreedyCheck& g = run.check;
  g.trips = trips;
  g.objective_min_N2 = std::numeric_limits<double>::infinity();
  g.notch_share.assign(sc.brake.notches_kPa.size(), 0.0);
  double sum = 0.0;
  for (int r = 0; r < trips; ++r) {
    TripOptions topt;
    topt.seed = sc.trip.seed;
    topt.path_id = static_cast<std::uint64_t>(r);
    topt.keep_records = r == 0 && keep_first_trip;
    TripSummary s = RunTrip(problem.model(), rec, topt);
    sum += s.objective_N2;
    g.objective_max_N2 = std::max(g.objective_max_N2, s.objective_N2);
    g.objective_min_N2 = std::min(g.objective_min_N2, s.objective_N2);
    g.latest_arrival_s = std::max(g.latest_arrival_s, s.arrival_time_s);
    g.rule_violations += static_cast<long>(s.violations.size());
    g.speed_violation_epochs += s.speed_violation_epochs;
    g.fallbacks += s.fallbacks;
    for (size_t k = 0; k < g.notch_share.size() && k < s.notch_share.size(); ++k)
      g.notch_share[k] += s.notch_share[k] / trips;
    if (topt.keep_records) run.first = std::move(s);
  }
  g.objective_mean_N2 = trips > 0 ? sum / trips : 0.0;
  return run;
}

GreedyCheck RunGreedyTrips(const LearningProblem& problem, const TableReader& table,
                           Algorithm algorithm, int trips) {
  return RunGreedy(problem, table, algorithm, trips, false).check;
}

int GreedyTrips(const Scenario& sc, int eval_trips) {
  const bool stochastic = sc.trip.disturbance_max_mps2 > 0.0;
  return eval_trips > 0 ? eval_trips : (stochastic ? 20 : 1);
}

bool BreaksNoRule(const GreedyCheck& c) {
  return c.trips > 0 && c.rule_violations == 0 && c.speed_violation_epochs == 0;
}

}  // namespace hhadp
