// Fast DDS and Cyclone DDS transports: in-process participants (both vendors),
// and real separate processes for every vendor pairing (transport_probe).
#include <gtest/gtest.h>

#include <algorithm>

#include "common/error.h"
#include "tests/transport/test_util.h"
#include "transport/transport.h"

namespace hhadp::test {
namespace {

constexpr auto kMatchTimeout = 20000ms;
constexpr auto kLeaseExpiry = 60000ms;  // past a silent leaver's default lease (Fast DDS 20 s)

class DdsTransport : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<Transport> Make(TransportRole role, const std::string& name,
                                  const std::string& run) {
    return MakeTransport(LoopbackOptions(GetParam(), run, domain_, role, name));
  }
  std::unique_ptr<Transport> Make(TransportRole role, const std::string& name) {
    return Make(role, name, run_);
  }
  const int domain_ = UniqueDomain();
  const std::string run_ = UniqueRun("dds");
};

template <class M>
void ExpectDelivered(Transport& pub, Transport& sub, const M& m) {
  const auto got = PublishUntilReceived(pub, sub, m, kMatchTimeout);
  ASSERT_TRUE(got.has_value()) << "no sample of this type arrived";
  EXPECT_TRUE(Same(*got, m));
}

TEST_P(DdsTransport, EveryMessageTypeRoundTrips) {
  auto pub = Make(TransportRole::kObserver, "pub");
  auto sub = Make(TransportRole::kObserver, "sub");
  EXPECT_EQ(pub->vendor(), GetParam());
  ExpectDelivered(*pub, *sub, MakeAnnouncement(run_, 1));
  ExpectDelivered(*pub, *sub, MakeWorkRequest(run_, 2));
  ExpectDelivered(*pub, *sub, MakeWorkRequest(run_, 9));  // needs_snapshot = true
  ExpectDelivered(*pub, *sub, MakeLease(run_, 3));
  ExpectDelivered(*pub, *sub, MakeObservations(run_, 4));
  ExpectDelivered(*pub, *sub, MakeChunk(run_, 5));
  ExpectDelivered(*pub, *sub, MakeChunk(run_, 6, 10, false));
  ExpectDelivered(*pub, *sub, MakeHeartbeat(run_, 7));
  ExpectDelivered(*pub, *sub, MakeControl(run_, 8));
  EXPECT_EQ(pub->stats().publish_failures, 0u);
  EXPECT_GE(sub->stats().received, 8u);
}

TEST_P(DdsTransport, DropsAndCountsForeignRunIdAndSchema) {
  auto pub = Make(TransportRole::kObserver, "pub");
  auto sub = Make(TransportRole::kObserver, "sub");
  ExpectDelivered(*pub, *sub, MakeControl(run_, 1));  // matched from here on
  pub->publish(MakeControl("another-run", 2));        // our partition, foreign run id
  auto bad = MakeControl(run_, 3);
  bad.schema_version = wire::kSchemaVersion + 1;
  pub->publish(bad);
  pub->publish(MakeControl(run_, 4));  // same writer, so it arrives after the two above
  std::vector<wire::Control> seen;
  ASSERT_TRUE(TakeTagged<wire::Control>(*sub, 4, 10000ms, &seen).has_value());
  for (const auto& c : seen) EXPECT_TRUE(c.sequence == 1 || c.sequence == 4) << c.sequence;
  EXPECT_EQ(sub->stats().rejected_foreign_run, 1u);
  EXPECT_EQ(sub->stats().rejected_schema, 1u);
}

TEST_P(DdsTransport, OtherRunsDoNotArrive) {
  auto pub = Make(TransportRole::kObserver, "pub");
  auto other = Make(TransportRole::kObserver, "other", run_ + "-other");
  auto sub = Make(TransportRole::kObserver, "sub");
  ExpectDelivered(*pub, *sub, MakeControl(run_, 1));
  std::vector<wire::Control> got;
  other->wait(300ms);
  other->take(got);
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(other->stats().rejected_foreign_run, 0u);  // the partition kept them out
}

TEST_P(DdsTransport, LargeSamplesArriveIntact) {
  auto pub = Make(TransportRole::kObserver, "pub");
  auto sub = Make(TransportRole::kObserver, "sub");
  ExpectDelivered(*pub, *sub, MakeChunk(run_, 1, 4));
  ExpectDelivered(*pub, *sub, MakeObservations(run_, 1, 4));
  const auto chunk_32k = MakeChunk(run_, 2, 4096);          // 32 KB of values (80 KB in all)
  const auto chunk_1m = MakeChunk(run_, 3, 131072, false);  // 2.5 MB: fragmented
  const auto obs_2000 = MakeObservations(run_, 2, 2000);
  pub->publish(chunk_32k);
  pub->publish(chunk_1m);
  pub->publish(obs_2000);
  std::vector<wire::TableChunk> chunks;  // tags 2 and 3 may come in one take()
  ASSERT_TRUE(TakeTagged<wire::TableChunk>(*sub, 3, 10000ms, &chunks).has_value());
  const auto tagged = [&](std::uint64_t tag) {
    return std::find_if(chunks.begin(), chunks.end(), [&](const auto& c) { return Tag(c) == tag; });
  };
  ASSERT_NE(tagged(2), chunks.end());
  EXPECT_TRUE(Same(*tagged(2), chunk_32k));
  EXPECT_TRUE(Same(*tagged(3), chunk_1m));
  const auto obs = TakeTagged<wire::ObservationBatch>(*sub, 2, 10000ms);
  ASSERT_TRUE(obs.has_value());
  EXPECT_TRUE(Same(*obs, obs_2000));
  EXPECT_EQ(pub->stats().publish_failures, 0u);
}

TEST_P(DdsTransport, LateJoinerGetsAnnouncementAndTableHistory) {
  auto coordinator = Make(TransportRole::kCoordinator, "coordinator");
  coordinator->publish(MakeAnnouncement(run_, 1));
  coordinator->publish(MakeAnnouncement(run_, 2));
  for (std::uint64_t v = 1; v <= 20; ++v) coordinator->publish(MakeChunk(run_, v, 16));
  auto late = Make(TransportRole::kWorker, "late-worker");
  std::vector<wire::TableChunk> chunks;
  ASSERT_TRUE(TakeTagged<wire::TableChunk>(*late, 20, kMatchTimeout, &chunks).has_value());
  ASSERT_EQ(chunks.size(), 20u);
  for (std::uint64_t v = 1; v <= 20; ++v) EXPECT_EQ(chunks[v - 1].to_version, v);
  std::vector<wire::RunAnnouncement> ann;
  ASSERT_TRUE(TakeTagged<wire::RunAnnouncement>(*late, 2, 5000ms, &ann).has_value());
  EXPECT_EQ(ann.size(), 1u);  // writer KEEP_LAST 1: the first announcement is gone
}

TEST_P(DdsTransport, MatchedPeersCountsRemoteParticipants) {
  auto coordinator = Make(TransportRole::kCoordinator, "coordinator");
  EXPECT_EQ(coordinator->matched_peers(), 0);
  {
    auto worker = Make(TransportRole::kWorker, "worker");
    EXPECT_TRUE(WaitFor([&] { return coordinator->matched_peers() == 1; }, kMatchTimeout));
    EXPECT_TRUE(WaitFor([&] { return worker->matched_peers() == 1; }, kMatchTimeout));
  }
  // A participant that leaves says so, but that one message may be lost; then the peer
  // notices only when the participant's lease runs out (by default 20 s in Fast DDS,
  // 10 s in Cyclone).
  EXPECT_TRUE(WaitFor([&] { return coordinator->matched_peers() == 0; }, kLeaseExpiry));
}

TEST_P(DdsTransport, WaitWakesOnData) {
  auto pub = Make(TransportRole::kObserver, "pub");
  auto sub = Make(TransportRole::kObserver, "sub");
  ExpectDelivered(*pub, *sub, MakeHeartbeat(run_, 1));
  sub->wait(0ms);  // consume any pending wake-up
  const auto t0 = Clock::now();
  sub->wait(200ms);
  EXPECT_GE(Clock::now() - t0, 150ms);
  // The publisher sends once the subscriber is about to wait: it then finds the sample
  // there or is woken by it, well before its timeout.
  std::atomic<bool> waiting{false};
  std::thread publisher([&] {
    WaitFor([&] { return waiting.load(); }, 10000ms);
    pub->publish(MakeControl(run_, 2));
  });
  const auto t1 = Clock::now();
  waiting.store(true);
  sub->wait(60000ms);
  EXPECT_LT(Clock::now() - t1, 30000ms);
  publisher.join();
  EXPECT_TRUE(TakeTagged<wire::Control>(*sub, 2, 5000ms).has_value());
}

// `sender` of a received sample is the publishing participant (participant_id()), on
// every topic, and a participant's own samples come back as its own.
TEST_P(DdsTransport, SenderIsThePublishingParticipant) {
  auto a = Make(TransportRole::kObserver, "a");
  auto b = Make(TransportRole::kObserver, "b");
  EXPECT_EQ(a->participant_id().size(), 32u);
  EXPECT_NE(a->participant_id(), b->participant_id());
  const auto lease = PublishUntilReceived(*a, *b, MakeLease(run_, 1), kMatchTimeout);
  ASSERT_TRUE(lease.has_value());
  EXPECT_EQ(lease->sender, a->participant_id());
  const auto batch = PublishUntilReceived(*a, *b, MakeObservations(run_, 2, 4), kMatchTimeout);
  ASSERT_TRUE(batch.has_value());
  EXPECT_EQ(batch->sender, a->participant_id());
  const auto beat = PublishUntilReceived(*b, *a, MakeHeartbeat(run_, 3), kMatchTimeout);
  ASSERT_TRUE(beat.has_value());
  EXPECT_EQ(beat->sender, b->participant_id());
  b->publish(MakeControl(run_, 4));
  const auto own = TakeTagged<wire::Control>(*b, 4, 5000ms);
  ASSERT_TRUE(own.has_value());
  EXPECT_EQ(own->sender, b->participant_id());
}

// A topic outside the role's (transport_internal::Publishes) gets its writer on the first
// publish; without security nothing refuses it.
TEST_P(DdsTransport, WriterOutsideTheRoleIsMadeOnItsFirstPublish) {
  auto worker = Make(TransportRole::kWorker, "worker");
  auto other = Make(TransportRole::kWorker, "other");
  ExpectDelivered(*worker, *other, MakeControl(run_, 1));
  ExpectDelivered(*worker, *other, MakeChunk(run_, 2, 8));
  EXPECT_EQ(worker->stats().writers_refused, 0u);
  EXPECT_FALSE(worker->secured());
}

INSTANTIATE_TEST_SUITE_P(Vendors, DdsTransport, ::testing::Values("fastdds", "cyclone"),
                         [](const auto& p) { return p.param; });

// Every shipped participant-level profile is accepted by its vendor.
TEST(DeployProfiles, FastDdsParticipantProfilesLoad) {
  const std::vector<std::pair<std::string, std::string>> profiles = {
      {"fastdds-loopback.xml", "hhadp_loopback"},
      {"fastdds-lan.xml", "hhadp_lan"},
      {"fastdds-peers.xml", "hhadp_peers"},
      {"fastdds-discovery-client.xml", "hhadp_discovery_client"}};
  for (const auto& [file, profile] : profiles) {
    TransportOptions o =
        LoopbackOptions("fastdds", UniqueRun("prof"), UniqueDomain(), TransportRole::kObserver);
    o.participant_profiles_file = kDdsDir + "/" + file;
    o.participant_profile = profile;
    EXPECT_NO_THROW(MakeTransport(o)) << file;
  }
}

TEST(DeployProfiles, CycloneConfigsLoad) {
  for (const std::string file : {"cyclone-loopback.xml", "cyclone-lan.xml", "cyclone-peers.xml"}) {
    TransportOptions o =
        LoopbackOptions("cyclone", UniqueRun("prof"), UniqueDomain(), TransportRole::kObserver);
    o.cyclone_config_uri = "file://" + kDdsDir + "/" + file;
    EXPECT_NO_THROW(MakeTransport(o)) << file;
  }
}

TEST(DeployProfiles, UnknownFastDdsProfileIsAnInputError) {
  TransportOptions o =
      LoopbackOptions("fastdds", UniqueRun("prof"), UniqueDomain(), TransportRole::kObserver);
  o.participant_profile = "no_such_profile";
  EXPECT_THROW(MakeTransport(o), InputError);
}

// Two clients of the discovery server (deploy/dds/fastdds-discovery-client.xml,
// server on 127.0.0.1:11811) find each other through it, and only through it.
// One test, so nothing else in this suite uses port 11811 at the same time.
TEST(DeployProfiles, FastDdsDiscoveryServerConnectsClients) {
  const std::string run = UniqueRun("ds");
  const int domain = UniqueDomain();
  auto options = [&](const char* name) {
    TransportOptions o = LoopbackOptions("fastdds", run, domain, TransportRole::kObserver, name);
    o.participant_profiles_file = kDdsDir + "/fastdds-discovery-client.xml";
    o.participant_profile = "hhadp_discovery_client";
    return o;
  };
  {
    auto a = MakeTransport(options("lonely-a"));
    auto b = MakeTransport(options("lonely-b"));
    EXPECT_FALSE(PublishUntilReceived(*a, *b, MakeControl(run, 1), 3000ms).has_value())
        << "clients matched without a server: the profile is not in effect";
  }
  ChildProcess server(
      {"/usr/bin/fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p", "11811"},
      ScratchLog("discovery-server"));
  auto a = MakeTransport(options("client-a"));
  auto b = MakeTransport(options("client-b"));
  const auto got = PublishUntilReceived(*a, *b, MakeControl(run, 2), kMatchTimeout);
  EXPECT_TRUE(got.has_value());
  EXPECT_TRUE(server.running()) << server.log();
}

// ---- separate processes ----------------------------------------------------------------

struct Pairing {
  std::string local;
  std::string probe;
};

class CrossProcess : public ::testing::TestWithParam<Pairing> {};

std::vector<std::string> ProbeArgs(const TransportOptions& o, const std::string& mode,
                                   const std::string& seconds) {
  std::vector<std::string> a = {HHADP_TRANSPORT_PROBE,
                                "--mode",
                                mode,
                                "--vendor",
                                std::string(ToString(o.vendor)),
                                "--domain",
                                std::to_string(o.domain_id),
                                "--run",
                                o.run_id,
                                "--name",
                                o.participant_name,
                                "--seconds",
                                seconds};
  if (!o.participant_profiles_file.empty()) {
    a.insert(a.end(), {"--participant-file", o.participant_profiles_file, "--participant-profile",
                       o.participant_profile});
  }
  if (!o.cyclone_config_uri.empty()) a.insert(a.end(), {"--cyclone-uri", o.cyclone_config_uri});
  return a;
}

template <class M>
void ExpectEchoed(Transport& pub, Transport& echo, M m, const std::string& echo_run) {
  const auto got = PublishUntilReceived(pub, echo, m, kMatchTimeout);
  ASSERT_TRUE(got.has_value()) << "no echo of this type";
  m.run_id = echo_run;
  EXPECT_TRUE(Same(*got, m));
}

TEST_P(CrossProcess, EchoesEveryTypeAndLargeSamplesIntact) {
  const int domain = UniqueDomain();
  const std::string run = UniqueRun("xp");
  const std::string echo_run = run + ".echo";
  ChildProcess probe(
      ProbeArgs(LoopbackOptions(GetParam().probe, run, domain, TransportRole::kObserver, "probe"),
                "echo", "50"),
      ScratchLog("probe"));
  const std::string v = GetParam().local;
  auto pub = MakeTransport(LoopbackOptions(v, run, domain, TransportRole::kObserver, "pub"));
  auto echo = MakeTransport(LoopbackOptions(v, echo_run, domain, TransportRole::kObserver, "echo"));
  ExpectEchoed(*pub, *echo, MakeAnnouncement(run, 1), echo_run);
  ExpectEchoed(*pub, *echo, MakeWorkRequest(run, 2), echo_run);
  ExpectEchoed(*pub, *echo, MakeLease(run, 3), echo_run);
  ExpectEchoed(*pub, *echo, MakeObservations(run, 4), echo_run);
  ExpectEchoed(*pub, *echo, MakeChunk(run, 5, 10, false), echo_run);
  ExpectEchoed(*pub, *echo, MakeHeartbeat(run, 6), echo_run);
  ExpectEchoed(*pub, *echo, MakeControl(run, 7), echo_run);
  EXPECT_GE(pub->matched_peers(), 1);

  // Every topic is matched both ways now: large samples are published once.
  auto chunk = MakeChunk(run, 100, 4096);
  auto obs = MakeObservations(run, 100, 2000);
  pub->publish(chunk);
  pub->publish(obs);
  const auto chunk_back = TakeTagged<wire::TableChunk>(*echo, 100, 15000ms);
  const auto obs_back = TakeTagged<wire::ObservationBatch>(*echo, 100, 15000ms);
  chunk.run_id = obs.run_id = echo_run;
  ASSERT_TRUE(chunk_back.has_value());
  EXPECT_TRUE(Same(*chunk_back, chunk));
  ASSERT_TRUE(obs_back.has_value());
  EXPECT_TRUE(Same(*obs_back, obs));

  wire::Control exit_cmd = MakeControl(run, 999);
  exit_cmd.command = "exit";
  pub->publish(exit_cmd);
  EXPECT_EQ(probe.WaitOrKill(15000ms), 0) << probe.log();
}

// A coordinator that stops taking (its run is over) while a worker keeps sending requests:
// its KEEP_ALL reader fills, and the process must still end when asked to (Cyclone's
// receive thread waits for room in a full KEEP_ALL reader, and deleting a reader waits for
// that thread; docs/DDS.md, vendor note 13). Both are transport_probe processes.
class FullReader : public ::testing::TestWithParam<std::string> {};

TEST_P(FullReader, AProcessWhoseKeepAllReaderIsFullStillEnds) {
  const int domain = UniqueDomain();
  const std::string run = UniqueRun("full");
  auto probe = [&](const std::string& name, std::vector<std::string> extra) {
    std::vector<std::string> args = ProbeArgs(
        LoopbackOptions(GetParam(), run, domain, TransportRole::kObserver, name), "chatter", "120");
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  ChildProcess coordinator(
      probe("coordinator", {"--role", "coordinator", "--publish", "", "--stop-taking", "1"}),
      ScratchLog("full-coordinator"));
  ChildProcess flooder(probe("flooder", {"--role", "worker", "--publish", "WorkRequest",
                                         "--period-ms", "2", "--mark-after", "100"}),
                       ScratchLog("flooder"));
  // The coordinator has matched the flooder and stopped taking; 100 requests later (or a
  // failed one: the flooder's own history is full too) its limit of 16 per worker id is long
  // reached.
  ASSERT_TRUE(WaitFor(
      [&] { return coordinator.log().find("first_heard WorkRequest") != std::string::npos; },
      kMatchTimeout))
      << coordinator.log() << flooder.log();
  ASSERT_TRUE(WaitFor(
      [&] {
        const std::string log = flooder.log();
        return log.find("first_publish_failure") != std::string::npos ||
               log.find("mark ") != std::string::npos;
      },
      30000ms))
      << flooder.log();
  coordinator.Signal(SIGINT);
  EXPECT_EQ(coordinator.WaitOrKill(40000ms), 0) << coordinator.log();
  std::printf("%s: %s\n", GetParam().c_str(),
              coordinator.log().find("did not finish") != std::string::npos
                  ? "the participant's deletion was left to the end of the process"
                  : "the participant was deleted");
}

INSTANTIATE_TEST_SUITE_P(Vendors, FullReader, ::testing::Values("fastdds", "cyclone"),
                         [](const auto& p) { return p.param; });

INSTANTIATE_TEST_SUITE_P(Vendors, CrossProcess,
                         ::testing::Values(Pairing{"fastdds", "fastdds"},
                                           Pairing{"cyclone", "cyclone"},
                                           Pairing{"fastdds", "cyclone"},
                                           Pairing{"cyclone", "fastdds"}),
                         [](const auto& p) { return p.param.local + "_to_" + p.param.probe; });

}  // namespace
}  // namespace hhadp::test
