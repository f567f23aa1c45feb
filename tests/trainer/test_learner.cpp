// SimulatePath purity/determinism, ApplyObservations semantics, Q-learning, Train.
#include <gtest/gtest.h>

#include "tests/trainer/small_instance.h"
#include "trainer/learning/learner.h"

namespace hhadp {
namespace {

struct Fixture {
  Scenario sc = testing::SmallScenario(0.02);
  LearningProblem problem{sc, testing::SmallAggregation()};
};

TEST(SimulatePath, SameSeedAndPathGiveIdenticalObservations) {
  Fixture f;
  LearnerOptions o;
  o.seed = 4;
  ValueTable t(TableCells(f.problem, o.algorithm), TableOptions{});
  // A non-trivial snapshot: train a few paths first.
  o.iterations = 30;
  Train(f.problem, o, t);
  const PathResult a = SimulatePath(f.problem, t, 77, o, true);
  const PathResult b = SimulatePath(f.problem, t, 77, o, true);
  ASSERT_FALSE(a.observations.empty());
  EXPECT_EQ(a.observations, b.observations);
  EXPECT_EQ(a.objective_N2, b.objective_N2);
  EXPECT_EQ(a.actions, b.actions);
  const PathResult c = SimulatePath(f.problem, t, 78, o, true);
  EXPECT_NE(a.observations, c.observations);  // another disturbance path
  // resample_every: paths 77 and 78 share the disturbance path 77/100 = 78/100.
  o.resample_every = 100;
  o.exploration = ExplorationRule::kNone;
  const PathResult d = SimulatePath(f.problem, t, 77, o);
  const PathResult e = SimulatePath(f.problem, t, 78, o);
  EXPECT_EQ(d.observations, e.observations);
  // One observation v̂_t per decision t >= 1 (for S^x_{t−1}), plus v̂ = 0 for the last
  // post-decision state unless its prediction already reached the route (V = 0 known).
  EXPECT_GE(a.observations.size() + 1, static_cast<size_t>(a.epochs));
  EXPECT_LE(a.observations.size(), static_cast<size_t>(a.epochs));
}

TEST(SimulatePath, ExplorationRateFollowsKappa) {
  Fixture f;
  LearnerOptions o;
  ValueTable t(TableCells(f.problem, o.algorithm), TableOptions{});
  o.kappa = 0.0;
  EXPECT_EQ(SimulatePath(f.problem, t, 1, o).explored_steps, 0);
  o.exploration = ExplorationRule::kEpsilonGreedy;
  o.epsilon = 1.0;
  const PathResult r = SimulatePath(f.problem, t, 1, o);
  EXPECT_GT(r.explored_steps, 5);
}

TEST(ApplyObservations, SequentialHarmonicUpdatesInPathOrder) {
  ValueTable t(10, TableOptions{});
  LearnerOptions o;  // harmonic a = 5
  PathResult r;
  r.observations = {{3, 10.0}, {5, 4.0}, {3, 20.0}};
  ApplyObservations(t, r, o);
  // Cell 3: first α = 1 → 10; second α = 5/6 → 10/6 + 20·5/6.
  EXPECT_DOUBLE_EQ(t.value(3), 10.0 / 6.0 + 20.0 * 5.0 / 6.0);
  EXPECT_EQ(t.visits(3), 2u);
  EXPECT_DOUBLE_EQ(t.value(5), 4.0);
  EXPECT_EQ(t.version(), 1u);
  // Order matters: the reversed path gives another value.
  ValueTable u(10, TableOptions{});
  PathResult rev;
  rev.observations = {{3, 20.0}, {5, 4.0}, {3, 10.0}};
  ApplyObservations(u, rev, o);
  EXPECT_DOUBLE_EQ(u.value(3), 20.0 / 6.0 + 10.0 * 5.0 / 6.0);
  EXPECT_NE(u.value(3), t.value(3));
}

// A cell merged from k observations (a worker's batch, wire::ObservationBatch::merged_*)
// is applied as k observations of their mean, each with its own stepsize and visit, for
// every stepsize rule; the version is left to the paths.
TEST(ApplyMergedObservations, IsCountObservationsOfTheMeanOneAfterTheOther) {
  for (const StepsizeRule rule : {StepsizeRule::kHarmonic, StepsizeRule::kOneOverN,
                                  StepsizeRule::kConstant, StepsizeRule::kBakf}) {
    LearnerOptions o;
    o.stepsize = rule;
    TableOptions to;
    to.bakf = rule == StepsizeRule::kBakf;
    ValueTable merged(10, to), sequential(10, to);
    PathResult seed;  // both tables start from the same visited cells
    seed.observations = {{3, 7.0}, {4, 2.0}};
    ApplyObservations(merged, seed, o);
    ApplyObservations(sequential, seed, o);
    const std::vector<std::uint64_t> cells = {3, 8};
    const std::vector<double> means = {12.0, 5.0};
    const std::vector<std::uint32_t> counts = {3, 1};
    ApplyMergedObservations(merged, cells, means, counts, o);
    PathResult r;
    r.observations = {{3, 12.0}, {3, 12.0}, {3, 12.0}, {8, 5.0}};
    ApplyObservations(sequential, r, o);
    EXPECT_EQ(merged.value(3), sequential.value(3)) << ToString(rule);
    EXPECT_EQ(merged.value(8), sequential.value(8)) << ToString(rule);
    EXPECT_EQ(merged.visits(3), 4u);
    EXPECT_EQ(merged.visits(8), 1u);
    EXPECT_EQ(merged.value(4), 2.0);
    EXPECT_EQ(merged.version(), 1u);  // only the seeding path's
  }
}

TEST(SimulatePath, DoesNotTouchTheSnapshotAndTrainingReducesCost) {
  Fixture f;
  LearnerOptions o;
  o.iterations = 400;
  ValueTable t(TableCells(f.problem, o.algorithm), TableOptions{});
  const PathResult first = SimulatePath(f.problem, t, 0, o);
  EXPECT_EQ(t.version(), 0u);
  EXPECT_EQ(t.touched(), 0u);
  const TrainingSummary s = Train(f.problem, o, t);
  EXPECT_EQ(s.iterations, 400u);
  EXPECT_EQ(s.version, 400u);
  EXPECT_GT(s.cells_touched, 100u);
  double early = 0, late = 0;
  for (int i = 0; i < 50; ++i) {
    early += s.objective_N2[static_cast<size_t>(i)];
    late += s.objective_N2[s.objective_N2.size() - 1 - static_cast<size_t>(i)];
  }
  EXPECT_LT(late, early);
  EXPECT_GT(first.epochs, 50);
}

TEST(QLearning, LearnsOverStateActionCells) {
  Fixture f;
  LearnerOptions o;
  o.algorithm = Algorithm::kQLearning;
  o.iterations = 300;
  ValueTable t(TableCells(f.problem, o.algorithm), TableOptions{});
  EXPECT_EQ(t.cells(), f.problem.aggregation().size() * 9u);  // 3 notches ^ 2 groups
  const TrainingSummary s = Train(f.problem, o, t);
  EXPECT_GT(s.cells_touched, 50u);
  EXPECT_GT(s.initial_value_N2, 0.0);
  const PathResult a = SimulatePath(f.problem, t, 5, o);
  const PathResult b = SimulatePath(f.problem, t, 5, o);
  EXPECT_EQ(a.observations, b.observations);
}

}  // namespace
}  // namespace hhadp
