#include <gtest/gtest.h>

#include "trainer/distributed/lease_book.h"

namespace hhadp {
namespace {

TEST(LeaseBook, GrantsLowestIdsAndAcceptsOnce) {
  LeaseBook b;
  b.Enqueue(10, 5);
  const LeaseGrant g = b.Grant("w1", 3, 0, 1000);
  EXPECT_EQ(g.path_ids, (std::vector<std::uint64_t>{10, 11, 12}));
  EXPECT_TRUE(b.Accept("w1", g.lease_id, 10));
  EXPECT_FALSE(b.Accept("w1", g.lease_id, 10));  // duplicate
  EXPECT_FALSE(b.Accept("w2", g.lease_id, 11));  // not that worker's path
  EXPECT_EQ(b.stats().duplicates, 1u);
  EXPECT_EQ(b.stats().unknown, 1u);
  EXPECT_EQ(b.waiting(), 2u);
  EXPECT_EQ(b.outstanding(), 2u);
}

TEST(LeaseBook, ExpiredLeaseIsReissuedAndLateResultRefused) {
  LeaseBook b;
  b.Enqueue(0, 2);
  const LeaseGrant slow = b.Grant("slow", 2, 0, 100);
  EXPECT_EQ(b.ExpireLeases(99).size(), 0u);
  EXPECT_EQ(b.ExpireLeases(100).size(), 2u);
  const LeaseGrant g = b.Grant("fast", 2, 150, 100);
  EXPECT_EQ(g.path_ids.size(), 2u);
  EXPECT_FALSE(b.Accept("slow", slow.lease_id, 0));  // the stopped worker came back too late
  EXPECT_TRUE(b.Accept("fast", g.lease_id, 0));
  EXPECT_TRUE(b.Accept("fast", g.lease_id, 1));
  EXPECT_EQ(b.done(), 2u);
  EXPECT_EQ(b.stats().reissued_paths, 2u);
}

TEST(LeaseBook, ExpiredButNotYetReleasedPathIsRefused) {
  LeaseBook b;
  b.Enqueue(0, 1);
  const LeaseGrant g = b.Grant("w", 1, 0, 100);
  b.ExpireLeases(200);
  EXPECT_FALSE(b.Accept("w", g.lease_id, 0));  // back in the queue: not this lease's any more
  EXPECT_EQ(b.waiting(), 1u);
}

TEST(LeaseBook, ForgedLeaseIdIsRefusedAndRealOneStillCounts) {
  LeaseBook b;
  b.Enqueue(0, 2);
  const LeaseGrant g = b.Grant("w", 2, 0, 1000);
  EXPECT_FALSE(b.Accept("w", g.lease_id + 7, 0));
  EXPECT_EQ(b.stats().wrong_lease, 1u);
  EXPECT_TRUE(b.Accept("w", g.lease_id, 0));
  EXPECT_EQ(b.done(), 1u);
}

TEST(LeaseBook, ReleasedStalePathIsGrantedAgainAtOnce) {
  LeaseBook b;
  b.Enqueue(0, 1);
  const LeaseGrant g = b.Grant("w", 1, 0, 100000);
  EXPECT_FALSE(b.Release("other", g.lease_id, 0));
  EXPECT_TRUE(b.Release("w", g.lease_id, 0));
  EXPECT_FALSE(b.Accept("w", g.lease_id, 0));
  const LeaseGrant again = b.Grant("w", 1, 1, 100000);
  EXPECT_EQ(again.path_ids, std::vector<std::uint64_t>{0});
  EXPECT_NE(again.lease_id, g.lease_id);
  EXPECT_TRUE(b.Accept("w", again.lease_id, 0));
  EXPECT_EQ(b.stats().reissued_paths, 1u);
}

TEST(LeaseBook, DroppedWorkerPathsGoBack) {
  LeaseBook b;
  b.Enqueue(0, 4);
  b.Grant("a", 2, 0, 1000);
  b.Grant("b", 2, 0, 1000);
  EXPECT_EQ(b.DropWorker("a").size(), 2u);
  EXPECT_EQ(b.waiting(), 2u);
  const auto pending = b.Pending();
  EXPECT_EQ(pending.size(), 4u);
}

}  // namespace
}  // namespace hhadp

#include <nlohmann/json.hpp>

#include "trainer/learning/train_config.h"

namespace hhadp {
namespace {

// The coordinator sends its resolved training configuration as TOML: it must
// come back identical on the worker.
TEST(TrainConfigToml, RoundTripsThroughParse) {
  for (const char* name : {"case1", "case2"}) {
    const Scenario s = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name + ".toml");
    TrainConfig c = DefaultTrainConfig(s);
    c.learner.kappa = 0.123456789012345;
    c.learner.iterations = 777;
    c.learner.stepsize = StepsizeRule::kBakf;
    c.table.bakf = true;
    const TrainConfig back = ParseTrainConfig(TrainConfigToToml(c), "wire", s);
    EXPECT_EQ(FieldsToJson(back).dump(), FieldsToJson(c).dump()) << name;
    EXPECT_EQ(back.learner.kappa, c.learner.kappa);
    EXPECT_TRUE(back.table.bakf);
  }
}

}  // namespace
}  // namespace hhadp
