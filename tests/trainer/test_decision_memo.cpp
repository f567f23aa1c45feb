// The decision memo is exact: training with it gives the table and the curve that
// training without it gives; it hits where states recur, stops at its memory limit and
// turns itself off where they do not.
#include <gtest/gtest.h>

#include "tests/trainer/small_instance.h"
#include "trainer/learning/decision_memo.h"
#include "trainer/learning/learner.h"

namespace hhadp {
namespace {

// Trains `o` with and without the memo and expects the same curve and table.
void ExpectSameTraining(const LearningProblem& problem, LearnerOptions o) {
  o.decision_memo_mb = 0;
  ValueTable off(TableCells(problem, o.algorithm), TableOptions{});
  const TrainingSummary a = Train(problem, o, off);
  o.decision_memo_mb = 64;
  ValueTable on(TableCells(problem, o.algorithm), TableOptions{});
  const TrainingSummary b = Train(problem, o, on);
  EXPECT_EQ(a.objective_N2, b.objective_N2);
  EXPECT_EQ(a.explored_steps, b.explored_steps);
  EXPECT_EQ(a.forced_violations, b.forced_violations);
  EXPECT_EQ(a.initial_value_N2, b.initial_value_N2);
  ASSERT_EQ(off.cells(), on.cells());
  std::uint64_t differing = 0;
  for (std::uint64_t c = 0; c < off.cells(); ++c)
    differing += off.visits(c) != on.visits(c) || off.value(c) != on.value(c) ? 1 : 0;
  EXPECT_EQ(differing, 0u);
  EXPECT_GT(on.touched(), 0u);
}

TEST(DecisionMemo, TrainingIsTheSameWithAndWithoutIt) {
  const Scenario calm = testing::SmallScenario(0.0);
  const LearningProblem deterministic(calm, testing::SmallAggregation());
  LearnerOptions o;
  o.iterations = 120;
  ExpectSameTraining(deterministic, o);
  // A guide reads the enumerated actions; Q-learning scores by the state's cell.
  o.guide = GuideRule::kLcs;
  o.guided_paths = 20;
  ExpectSameTraining(deterministic, o);
  o.guide = GuideRule::kNone;
  o.guided_paths = 0;
  o.algorithm = Algorithm::kQLearning;
  ExpectSameTraining(deterministic, o);
  // A disturbance path reused by 25 consecutive paths.
  const Scenario windy = testing::SmallScenario(0.02);
  const LearningProblem stochastic(windy, testing::SmallAggregation());
  o = LearnerOptions{};
  o.iterations = 100;
  o.resample_every = 25;
  ExpectSameTraining(stochastic, o);
}

TEST(DecisionMemo, HitsRecurringStatesAndStopsAtItsLimit) {
  const Scenario calm = testing::SmallScenario(0.0);
  const LearningProblem problem(calm, testing::SmallAggregation());
  LearnerOptions o;
  o.exploration = ExplorationRule::kNone;
  ValueTable t(TableCells(problem, o.algorithm), TableOptions{});
  DecisionMemo memo(problem, std::size_t{16} << 20);
  const PathResult first = SimulatePath(problem, t, 1, o, true, &memo);
  const DecisionMemo::Stats after_one = memo.stats();
  EXPECT_EQ(after_one.hits, 0u);
  EXPECT_EQ(after_one.entries, static_cast<std::uint64_t>(first.epochs));
  // The same table, no exploration, no disturbance: the same states again.
  const PathResult again = SimulatePath(problem, t, 2, o, true, &memo);
  EXPECT_EQ(memo.stats().hits, static_cast<std::uint64_t>(again.epochs));
  EXPECT_EQ(again.actions, first.actions);
  EXPECT_EQ(again.observations, first.observations);
  EXPECT_LE(memo.stats().bytes, std::size_t{16} << 20);

  // Room for a few entries only: it stores no more, and the path is unchanged.
  DecisionMemo small(problem, 20000);
  const PathResult limited = SimulatePath(problem, t, 1, o, true, &small);
  EXPECT_GT(small.stats().entries, 0u);
  EXPECT_LT(small.stats().entries, static_cast<std::uint64_t>(limited.epochs));
  EXPECT_LE(small.stats().bytes, 20000u);
  EXPECT_EQ(limited.observations, first.observations);
}

TEST(DecisionMemo, TurnsItselfOffWhereStatesDoNotRecur) {
  const Scenario windy = testing::SmallScenario(0.02);
  const LearningProblem problem(windy, testing::SmallAggregation());
  LearnerOptions o;  // a fresh disturbance path every path
  ValueTable t(TableCells(problem, o.algorithm), TableOptions{});
  DecisionMemo memo(problem, std::size_t{64} << 20);
  std::uint64_t path = 0;
  while (memo.stats().active && path < 2000) {
    const PathResult with = SimulatePath(problem, t, path, o, false, &memo);
    if (path % 97 == 0) {
      EXPECT_EQ(with.observations, SimulatePath(problem, t, path, o).observations);
    }
    ++path;
  }
  EXPECT_FALSE(memo.stats().active);
  EXPECT_GE(memo.stats().lookups, DecisionMemo::kProbeLookups);
  EXPECT_EQ(memo.stats().entries, 0u);
  EXPECT_EQ(memo.stats().bytes, 0u);
}

}  // namespace
}  // namespace hhadp
