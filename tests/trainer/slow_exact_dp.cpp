// ADP on the stochastic aggregated MDP (2 disturbance levels per group) against the DP.
#include <gtest/gtest.h>

#include "tests/trainer/small_instance.h"
#include "trainer/learning/exact_dp.h"
#include "trainer/learning/learner.h"

namespace hhadp {
namespace {

TEST(ExactDpSlow, AdpMatchesDpOnStochasticInstance) {
  const Scenario sc = testing::SmallScenario(0.01);
  LearningProblem problem(sc, testing::SmallAggregation());
  problem.set_disturbance_levels(2);
  const auto mdp = AggregatedMdp::Build(problem);
  const double dp = mdp->Solve().initial_value_N2;
  problem.set_mdp(mdp);
  LearnerOptions opt;
  opt.iterations = 15000;
  opt.seed = 11;
  opt.stepsize = StepsizeRule::kBakf;
  TableOptions to;
  to.bakf = true;
  ValueTable table(TableCells(problem, opt.algorithm), to);
  const TrainingSummary s = Train(problem, opt, table);
  EXPECT_NEAR(s.initial_value_N2, dp, 0.01 * dp);
  const double greedy = mdp->EvaluateGreedy(table);
  EXPECT_NEAR(greedy, dp, 0.01 * dp);
  EXPECT_GE(greedy, dp * (1 - 1e-12));
}

}  // namespace
}  // namespace hhadp
