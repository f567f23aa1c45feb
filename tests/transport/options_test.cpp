// TransportOptions::Validate, the QoS profile reader and the vendor dispatch.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "common/error.h"
#include "tests/transport/test_util.h"
#include "transport/internal.h"

namespace hhadp::test {
namespace {

using transport_internal::LoadEndpointQos;

TransportOptions Valid() {
  TransportOptions o;
  o.in_process = true;
  o.run_id = "run-1";
  return o;
}

std::string ErrorOf(const TransportOptions& o) {
  try {
    o.Validate();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TransportOptions, ValidOptionsPass) {
  EXPECT_NO_THROW(Valid().Validate());
}

// The tools' --vendor: a DDS vendor's name or "inproc", nothing else.
TEST(TransportOptions, SelectTransportTakesTheVendorNames) {
  TransportOptions o;
  SelectTransport(o, "fastdds");
  EXPECT_EQ(o.vendor, DdsVendor::kFastDds);
  EXPECT_FALSE(o.in_process);
  SelectTransport(o, "inproc");
  EXPECT_TRUE(o.in_process);
  SelectTransport(o, "cyclone");
  EXPECT_EQ(o.vendor, DdsVendor::kCyclone);
  EXPECT_FALSE(o.in_process);
  try {
    SelectTransport(o, "zeromq");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "transport.vendor = zeromq: must be fastdds, cyclone or inproc");
  }
}

TEST(TransportOptions, NamesTheBadField) {
  auto o = Valid();
  o.domain_id = 233;
  EXPECT_EQ(ErrorOf(o), "transport.domain_id = 233: must be in [0, 232]");
  o = Valid();
  o.run_id = "";
  EXPECT_EQ(ErrorOf(o), "transport.run_id = \"\": must not be empty (it is the DDS partition)");
  o = Valid();
  o.run_id = "run*";
  EXPECT_EQ(ErrorOf(o), "transport.run_id = run*: only [A-Za-z0-9._:-] are allowed");
  o = Valid();
  o.qos_profiles_file = "/nonexistent/qos.xml";
  EXPECT_EQ(ErrorOf(o), "transport.qos_profiles_file = /nonexistent/qos.xml: cannot open the file");
  o = Valid();
  o.security.enabled = true;
  EXPECT_EQ(ErrorOf(o), "transport.security.enabled = true: the inproc transport has no security");
  o = Valid();
  o.in_process = false;
  o.vendor = DdsVendor::kFastDds;
  o.security.enabled = true;
  EXPECT_EQ(ErrorOf(o), "transport.security.identity_ca_pem = \"\": a file path is required");
  o = Valid();
  o.cyclone_config_uri = "file:///nonexistent.xml";
  EXPECT_EQ(ErrorOf(o), "transport.cyclone_config_uri = /nonexistent.xml: cannot open the file");
}

TEST(TransportOptions, MakeTransportValidates) {
  auto o = Valid();
  o.run_id = "";
  EXPECT_THROW(MakeTransport(o), InputError);
}

// A vendor library built without DDS-Security would ignore the dds.sec.* properties and
// run unsecured: asked for security, the transport refuses to start, in one line.
TEST(TransportOptions, SecurityFromALibraryWithoutItIsRefused) {
  auto o = Valid();
  o.in_process = false;
  o.vendor = DdsVendor::kFastDds;
  EXPECT_NO_THROW(transport_internal::RequireSecuritySupport(o, false));  // not asked for
  o.security.enabled = true;
  EXPECT_NO_THROW(transport_internal::RequireSecuritySupport(o, true));
  try {
    transport_internal::RequireSecuritySupport(o, false);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("fastdds library was built without DDS-Security"), std::string::npos)
        << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

// Each role writes and reads exactly the topics deploy/security/make-certs.sh grants it
// (the permissions test in security_test.cpp reads the grants themselves).
TEST(TransportRoles, PublishAndReadTheirTopics) {
  using transport_internal::Publishes;
  using transport_internal::Subscribes;
  using transport_internal::Topic;
  auto topics = [](auto pred) {
    std::set<Topic> out;
    for (int i = 0; i < transport_internal::kTopicCount; ++i)
      if (pred(static_cast<Topic>(i))) out.insert(static_cast<Topic>(i));
    return out;
  };
  const auto pub = [&](TransportRole r) {
    return topics([&](Topic t) { return Publishes(r, t); });
  };
  const auto sub = [&](TransportRole r) {
    return topics([&](Topic t) { return Subscribes(r, t); });
  };
  using T = Topic;
  EXPECT_EQ(
      pub(TransportRole::kCoordinator),
      (std::set<T>{T::kRunAnnouncement, T::kLease, T::kTableChunk, T::kHeartbeat, T::kControl}));
  EXPECT_EQ(sub(TransportRole::kCoordinator),
            (std::set<T>{T::kRunAnnouncement, T::kWorkRequest, T::kObservationBatch, T::kHeartbeat,
                         T::kControl}));
  EXPECT_EQ(pub(TransportRole::kWorker),
            (std::set<T>{T::kWorkRequest, T::kObservationBatch, T::kHeartbeat}));
  EXPECT_EQ(sub(TransportRole::kWorker), (std::set<T>{T::kRunAnnouncement, T::kLease,
                                                      T::kTableChunk, T::kHeartbeat, T::kControl}));
  EXPECT_EQ(pub(TransportRole::kOperator), (std::set<T>{T::kControl}));
  EXPECT_EQ(sub(TransportRole::kOperator), (std::set<T>{T::kHeartbeat}));
  EXPECT_EQ(pub(TransportRole::kObserver).size(), 7u);
  EXPECT_EQ(sub(TransportRole::kObserver).size(), 7u);
}

#if !defined(HHADP_WITH_DDS)
TEST(TransportOptions, DdsVendorWithoutDdsBuildIsAnInputError) {
  auto o = Valid();
  o.in_process = false;
  o.vendor = DdsVendor::kCyclone;
  EXPECT_THROW(MakeTransport(o), InputError);
}
#endif

const std::string kQos = kDdsDir + "/qos.xml";

TEST(QosProfiles, ReadsTheShippedProfiles) {
  const auto obs_writer = LoadEndpointQos(kQos, "hhadp.observation_batch.writer", true);
  EXPECT_TRUE(obs_writer.reliable);
  EXPECT_TRUE(obs_writer.keep_all);
  EXPECT_FALSE(obs_writer.transient_local);
  EXPECT_EQ(obs_writer.max_blocking_time_ns, 2'000'000'000);
  const auto chunk_reader = LoadEndpointQos(kQos, "hhadp.table_chunk.reader", false);
  EXPECT_TRUE(chunk_reader.transient_local);
  EXPECT_TRUE(chunk_reader.keep_all);  // paced snapshots: refuse when full, never overwrite
  EXPECT_EQ(chunk_reader.max_samples, 512);
  const auto chunk_writer = LoadEndpointQos(kQos, "hhadp.table_chunk.writer", true);
  EXPECT_FALSE(chunk_writer.keep_all);
  EXPECT_EQ(chunk_writer.depth, 512);
  const auto hb = LoadEndpointQos(kQos, "hhadp.heartbeat.reader", false);
  EXPECT_FALSE(hb.reliable);
  EXPECT_EQ(hb.depth, 1);
  EXPECT_EQ(hb.max_instances, 4096);
}

TEST(QosProfiles, EveryTopicHasBothProfiles) {
  using transport_internal::Info;
  using transport_internal::Topic;
  for (int i = 0; i < transport_internal::kTopicCount; ++i) {
    const auto& info = Info(static_cast<Topic>(i));
    EXPECT_NO_THROW(LoadEndpointQos(kQos, info.writer_profile, true)) << info.writer_profile;
    EXPECT_NO_THROW(LoadEndpointQos(kQos, info.reader_profile, false)) << info.reader_profile;
  }
}

TEST(QosProfiles, RefusesIncompleteProfiles) {
  const std::string path =
      std::filesystem::temp_directory_path() / ("hhadp-qos-" + std::to_string(::getpid()) + ".xml");
  std::ofstream(path) << R"(<dds><profiles><data_writer profile_name="w"><qos>
      <reliability><kind>RELIABLE</kind></reliability></qos></data_writer></profiles></dds>)";
  try {
    LoadEndpointQos(path, "w", true);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("does not set durability kind"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(LoadEndpointQos(path, "missing", true), InputError);
  EXPECT_THROW(LoadEndpointQos(path, "w", false), InputError);  // no data_reader "w"
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace hhadp::test
