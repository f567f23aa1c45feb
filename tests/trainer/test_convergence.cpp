// ConvergenceMonitor: tests when due, the window, the policy and value changes, and the
// stop of --until-converged.
#include <gtest/gtest.h>

#include <string>

#include "common/error.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/train_config.h"
#include "trainer/policies/convergence.h"

namespace hhadp {
namespace {

// The small instance of the exact-DP tests: a few milliseconds per path even under the
// sanitizers.
const std::string kSmall = std::string(HHADP_SOURCE_DIR) + "/scenarios/small/small.toml";
const std::string kSmallTrain = std::string(HHADP_SOURCE_DIR) + "/scenarios/small/small.train.toml";

struct Trained {
  Scenario sc = LoadScenario(kSmall);
  TrainConfig tc = LoadTrainConfig(kSmallTrain, sc);
  LearningProblem problem{sc, tc};
  ValueTable table{TableCells(problem, tc.learner.algorithm), tc.table};
  explicit Trained(std::uint64_t paths) {
    tc.learner.iterations = paths;
    Train(problem, tc.learner, table, {});
  }
};

// One trained table for the tests that do not change it.
const Trained& Shared() {
  static const Trained t(3000);
  return t;
}

TEST(Convergence, AnUnchangedLegalTableConvergesAfterTheWindow) {
  const Trained& t = Shared();
  ConvergenceOptions o;
  o.convergence_every_paths = 100;
  o.convergence_window = 3;
  ConvergenceMonitor m(t.problem, t.tc.learner.algorithm, o, 1000);
  EXPECT_TRUE(m.Offer(t.table, 50));  // not due yet
  EXPECT_TRUE(m.checks().empty());
  for (std::uint64_t p = 100; p <= 300; p += 100) {
    EXPECT_TRUE(m.Offer(t.table, p));
    EXPECT_FALSE(m.converged()) << p;  // the first test has nothing to compare with
  }
  ASSERT_EQ(m.checks().size(), 3u);
  EXPECT_FALSE(m.checks()[0].passed);
  ASSERT_TRUE(m.checks()[1].greedy_legal) << "3000 paths give a legal greedy trip";
  EXPECT_EQ(m.checks()[1].policy_change, 0.0);
  EXPECT_EQ(m.checks()[1].value_change, 0.0);
  EXPECT_TRUE(m.Offer(t.table, 400));
  EXPECT_TRUE(m.converged());
  EXPECT_EQ(m.converged_at_path(), 200u);
  EXPECT_NE(m.Status().find("converged at path 200"), std::string::npos) << m.Status();
  const ConvergenceReport r = m.Report();
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.checks, 4);
  EXPECT_EQ(r.every_paths, 100u);
  EXPECT_FALSE(r.stopped_when_converged);
  // A final offer between two due paths tests once more; the same path does not.
  m.Offer(t.table, 450, true);
  m.Offer(t.table, 450, true);
  EXPECT_EQ(m.checks().size(), 5u);
  EXPECT_EQ(m.checks().back().paths, 450u);
}

TEST(Convergence, UntilConvergedStopsAtTheTestThatCompletesTheWindow) {
  const Trained& t = Shared();
  ConvergenceOptions o;
  o.convergence_every_paths = 10;
  o.convergence_window = 2;
  o.until_converged = true;
  ConvergenceMonitor m(t.problem, t.tc.learner.algorithm, o, 1000);
  EXPECT_TRUE(m.Offer(t.table, 10));
  EXPECT_TRUE(m.Offer(t.table, 20));
  EXPECT_FALSE(m.Offer(t.table, 30));  // tests 2 and 3 passed: stop
  EXPECT_TRUE(m.Report().stopped_when_converged);
  EXPECT_EQ(m.converged_at_path(), 20u);
  EXPECT_FALSE(m.Offer(t.table, 40));  // stays stopped, no more tests
  EXPECT_EQ(m.checks().size(), 3u);
}

TEST(Convergence, ValueAndPolicyChangesBreakTheRun) {
  Trained t(3000);
  ConvergenceOptions o;
  o.convergence_every_paths = 1;
  o.convergence_window = 1;
  ConvergenceMonitor m(t.problem, t.tc.learner.algorithm, o, 1000);
  m.Offer(t.table, 1);
  m.Offer(t.table, 2);
  ASSERT_TRUE(m.converged());
  // Double every visited value: the value change is |2v − v| / |2v| = 0.5.
  std::vector<CellEntry> visited;
  t.table.Visited(visited);
  ASSERT_FALSE(visited.empty());
  for (const CellEntry& e : visited) t.table.Set(e.cell, 2.0 * e.value, e.visits);
  m.Offer(t.table, 3);
  EXPECT_NEAR(m.checks().back().value_change, 0.5, 1e-12);
  // A greedy objective that moved more than the tolerance fails the test.
  ConvergenceOptions strict = o;
  strict.cost_tolerance = 0.0;
  Trained early(200);
  ConvergenceMonitor s(early.problem, early.tc.learner.algorithm, strict, 1000);
  s.Offer(early.table, 1);
  early.tc.learner.iterations = 2000;
  early.tc.learner.first_path_id = 200;
  Train(early.problem, early.tc.learner, early.table, {});
  s.Offer(early.table, 2);
  const ConvergenceCheck& a = s.checks()[0];
  const ConvergenceCheck& b = s.checks()[1];
  EXPECT_EQ(b.passed, b.greedy_legal && b.greedy_objective_N2 == a.greedy_objective_N2 &&
                          b.policy_change <= strict.policy_tolerance);
  EXPECT_GT(b.value_change, 0.0);  // more paths moved the values
}

TEST(Convergence, BadOptionsNameTheKey) {
  ConvergenceOptions o;
  o.convergence_window = 0;
  EXPECT_THROW(o.Validate(), InputError);
  o = {};
  o.cost_tolerance = -0.1;
  try {
    o.Validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("convergence.cost_tolerance"), std::string::npos);
  }
}

}  // namespace
}  // namespace hhadp
