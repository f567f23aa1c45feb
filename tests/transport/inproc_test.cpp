// The in-process transport: delivery rules, filtering, durability, wait().
#include <gtest/gtest.h>

#include "tests/transport/test_util.h"
#include "transport/transport.h"

namespace hhadp::test {
namespace {

template <class M>
std::vector<M> TakeAll(Transport& t) {
  std::vector<M> out;
  t.take(out);
  return out;
}

template <class M>
void ExpectRoundTrip(Transport& pub, Transport& sub, const M& m) {
  pub.publish(m);
  const auto got = TakeAll<M>(sub);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(Same(got[0], m));
}

TEST(InProcTransport, EveryMessageTypeRoundTrips) {
  auto hub = MakeInProcHub();
  auto a = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  auto b = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  ExpectRoundTrip(*a, *b, MakeAnnouncement("r1", 1));
  ExpectRoundTrip(*a, *b, MakeWorkRequest("r1", 2));
  ExpectRoundTrip(*a, *b, MakeLease("r1", 3));
  ExpectRoundTrip(*a, *b, MakeObservations("r1", 4, 2000));
  ExpectRoundTrip(*a, *b, MakeChunk("r1", 5, 4096));
  ExpectRoundTrip(*a, *b, MakeChunk("r1", 6, 100, false));
  ExpectRoundTrip(*a, *b, MakeHeartbeat("r1", 7));
  ExpectRoundTrip(*a, *b, MakeControl("r1", 8));
  EXPECT_EQ(a->stats().published, 8u);
  EXPECT_EQ(b->stats().received, 8u);
  EXPECT_EQ(a->vendor(), "inproc");
}

TEST(InProcTransport, PublisherReceivesItsOwnSamplesLikeDds) {
  auto hub = MakeInProcHub();
  auto a = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  a->publish(MakeControl("r1", 1));
  EXPECT_EQ(TakeAll<wire::Control>(*a).size(), 1u);
}

TEST(InProcTransport, OtherRunsAreInvisibleLikeAPartition) {
  auto hub = MakeInProcHub();
  auto a = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  auto b = MakeInProcTransport(hub, InProcOptions("r2", TransportRole::kObserver));
  a->publish(MakeControl("r1", 1));
  EXPECT_TRUE(TakeAll<wire::Control>(*b).empty());
  EXPECT_EQ(b->stats().rejected_foreign_run, 0u);  // never delivered, as across partitions
  EXPECT_EQ(a->matched_peers(), 0);
}

TEST(InProcTransport, DropsAndCountsForeignRunIdAndSchema) {
  auto hub = MakeInProcHub();
  auto a = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  auto b = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  a->publish(MakeLease("someone-else", 1));  // partition r1, but stamped with another run
  auto bad_schema = MakeLease("r1", 2);
  bad_schema.schema_version = wire::kSchemaVersion + 1;
  a->publish(bad_schema);
  a->publish(MakeLease("r1", 3));
  const auto got = TakeAll<wire::Lease>(*b);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].lease_id, 3u);
  EXPECT_EQ(b->stats().rejected_foreign_run, 1u);
  EXPECT_EQ(b->stats().rejected_schema, 1u);
  EXPECT_EQ(b->stats().received, 1u);
}

TEST(InProcTransport, RolesReadOnlyTheirTopics) {
  auto hub = MakeInProcHub();
  auto coordinator = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kCoordinator));
  auto worker = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kWorker));
  coordinator->publish(MakeChunk("r1", 1));
  coordinator->publish(MakeLease("r1", 2));
  worker->publish(MakeObservations("r1", 3));
  worker->publish(MakeWorkRequest("r1", 4));
  EXPECT_EQ(TakeAll<wire::TableChunk>(*worker).size(), 1u);
  EXPECT_EQ(TakeAll<wire::Lease>(*worker).size(), 1u);
  EXPECT_EQ(TakeAll<wire::ObservationBatch>(*worker).size(), 0u);
  EXPECT_EQ(TakeAll<wire::ObservationBatch>(*coordinator).size(), 1u);
  EXPECT_EQ(TakeAll<wire::WorkRequest>(*coordinator).size(), 1u);
  EXPECT_EQ(TakeAll<wire::TableChunk>(*coordinator).size(), 0u);
  EXPECT_EQ(coordinator->matched_peers(), 1);
  EXPECT_EQ(worker->matched_peers(), 1);
}

TEST(InProcTransport, LateJoinerGetsTransientLocalHistory) {
  auto hub = MakeInProcHub();
  auto coordinator = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kCoordinator));
  coordinator->publish(MakeAnnouncement("r1", 1));
  coordinator->publish(MakeAnnouncement("r1", 2));  // KEEP_LAST 1: replaces the first
  for (std::uint64_t v = 1; v <= 600; ++v) coordinator->publish(MakeChunk("r1", v, 8));
  coordinator->publish(MakeControl("r1", 9));  // volatile: not replayed
  auto late = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kWorker));
  const auto ann = TakeAll<wire::RunAnnouncement>(*late);
  ASSERT_EQ(ann.size(), 1u);
  EXPECT_EQ(ann[0].coordinator_incarnation, 2u);
  const auto chunks = TakeAll<wire::TableChunk>(*late);
  ASSERT_EQ(chunks.size(), 512u);  // the writer's KEEP_LAST depth in qos.xml
  EXPECT_EQ(chunks.front().to_version, 600u - 511u);
  EXPECT_EQ(chunks.back().to_version, 600u);
  EXPECT_TRUE(TakeAll<wire::Control>(*late).empty());
}

// `sender` is the publishing transport's participant_id(), also for samples replayed to a
// late joiner.
TEST(InProcTransport, SenderIsThePublishingTransport) {
  auto hub = MakeInProcHub();
  auto a = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kCoordinator));
  auto b = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kWorker));
  EXPECT_EQ(a->participant_id().size(), 32u);
  EXPECT_NE(a->participant_id(), b->participant_id());
  a->publish(MakeLease("r1", 1));
  const auto leases = TakeAll<wire::Lease>(*b);
  ASSERT_EQ(leases.size(), 1u);
  EXPECT_EQ(leases[0].sender, a->participant_id());
  b->publish(MakeWorkRequest("r1", 2));
  const auto requests = TakeAll<wire::WorkRequest>(*a);
  ASSERT_EQ(requests.size(), 1u);
  EXPECT_EQ(requests[0].sender, b->participant_id());
  a->publish(MakeAnnouncement("r1", 3));
  auto late = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kWorker));
  const auto ann = TakeAll<wire::RunAnnouncement>(*late);
  ASSERT_EQ(ann.size(), 1u);
  EXPECT_EQ(ann[0].sender, a->participant_id());
  EXPECT_FALSE(a->secured());
}

TEST(InProcTransport, WaitWakesOnDataAndTimesOutOtherwise) {
  auto hub = MakeInProcHub();
  auto a = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  auto b = MakeInProcTransport(hub, InProcOptions("r1", TransportRole::kObserver));
  const auto t0 = Clock::now();
  b->wait(100ms);
  EXPECT_GE(Clock::now() - t0, 90ms);
  // The publisher sends once `b` is about to wait: it then finds the sample there or is
  // woken by it, well before its timeout.
  std::atomic<bool> waiting{false};
  std::thread publisher([&] {
    WaitFor([&] { return waiting.load(); }, 10000ms);
    a->publish(MakeHeartbeat("r1", 1));
  });
  const auto t1 = Clock::now();
  waiting.store(true);
  b->wait(60000ms);
  EXPECT_LT(Clock::now() - t1, 30000ms);
  publisher.join();
  EXPECT_EQ(TakeAll<wire::Heartbeat>(*b).size(), 1u);
}

TEST(InProcTransport, MakeTransportGivesAPrivateHub) {
  TransportOptions o = InProcOptions("r1", TransportRole::kObserver);
  auto t = MakeTransport(o);
  t->publish(MakeControl("r1", 1));
  EXPECT_EQ(TakeAll<wire::Control>(*t).size(), 1u);
}

}  // namespace
}  // namespace hhadp::test
