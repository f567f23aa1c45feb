// ADP (Algorithm 1) trained on the aggregated MDP converges to the exact DP optimum.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/trainer/small_instance.h"
#include "trainer/learning/exact_dp.h"
#include "trainer/learning/learner.h"

namespace hhadp {
namespace {

struct DpCheck {
  double dp_value, adp_value, greedy_cost;
  std::size_t states;
};

// BAKF: the adaptive stepsize (George & Powell 2006) forgets the optimistic early
// estimates (V̄^0 = 0) quickly; the harmonic rule of Eq 25 gets the greedy policy but
// its value estimate lags for far longer (docs/LEARNING.md).
DpCheck RunAdpAgainstDp(double w_max, int levels, std::uint64_t iterations) {
  const Scenario sc = testing::SmallScenario(w_max);
  LearningProblem problem(sc, testing::SmallAggregation());
  problem.set_disturbance_levels(levels);
  const auto mdp = AggregatedMdp::Build(problem);
  const AggregatedMdp::Solution dp = mdp->Solve();
  problem.set_mdp(mdp);
  LearnerOptions opt;
  opt.iterations = iterations;
  opt.seed = 11;
  opt.stepsize = StepsizeRule::kBakf;
  TableOptions to;
  to.bakf = true;
  ValueTable table(TableCells(problem, opt.algorithm), to);
  const TrainingSummary s = Train(problem, opt, table);
  return {dp.initial_value_N2, s.initial_value_N2, mdp->EvaluateGreedy(table), mdp->size()};
}

TEST(ExactDp, OptimalValueIsALowerBoundOfEveryGreedyPolicy) {
  const Scenario sc = testing::SmallScenario(0.02);
  LearningProblem problem(sc, testing::SmallAggregation());
  problem.set_disturbance_levels(2);
  const auto mdp = AggregatedMdp::Build(problem);
  const auto dp = mdp->Solve();
  ASSERT_GT(mdp->size(), 100u);
  EXPECT_GT(dp.initial_value_N2, 0.0);
  // The untrained table (all zeros) is greedy on immediate cost: never better than optimal.
  ValueTable zero(problem.aggregation().size(), TableOptions{});
  EXPECT_GE(mdp->EvaluateGreedy(zero), dp.initial_value_N2 * (1 - 1e-12));
  // The optimal values themselves give back the optimal cost.
  ValueTable opt(problem.aggregation().size(), TableOptions{});
  mdp->Export(dp, opt);
  EXPECT_NEAR(mdp->EvaluateGreedy(opt), dp.initial_value_N2, 1e-9 * dp.initial_value_N2);
}

TEST(ExactDp, AdpMatchesDpOnDeterministicInstance) {
  const DpCheck c = RunAdpAgainstDp(0.0, 1, 4000);
  RecordProperty("dp_states", static_cast<int>(c.states));
  EXPECT_NEAR(c.adp_value, c.dp_value, 0.01 * c.dp_value);
  EXPECT_NEAR(c.greedy_cost, c.dp_value, 0.01 * c.dp_value);
  EXPECT_GE(c.greedy_cost, c.dp_value * (1 - 1e-12));
}

}  // namespace
}  // namespace hhadp
