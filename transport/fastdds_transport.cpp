// Fast DDS 2.9 transport: DomainParticipant / Publisher / Subscriber API with the
// types fastddsgen generates from idl/hhadp.idl.
//
// * QoS: every DataWriter / DataReader is created from its named profile in
//   qos_profiles_file (deploy/dds/qos.xml); nothing QoS-related is set in code
//   except the partition (= run id).
// * Participant: participant_profile from participant_profiles_file when given,
//   otherwise Fast DDS's default participant QoS (which honours
//   FASTRTPS_DEFAULT_PROFILES_FILE).
// * publish(): converts into a per-topic generated sample that is reused (no
//   allocation once its vectors have grown) and calls DataWriter::write(), which
//   only blocks when a KEEP_ALL history is full, bounded by max_blocking_time.
// * take(): take_next_sample() into a reused sample, then moves its vectors and
//   strings into the wire struct (one allocation per vector per sample, which
//   the caller owns afterwards anyway). `sender` is the participant of the writer
//   (the GUID prefix of SampleInfo::publication_handle).
// * Endpoints: topics, writers and readers of the role (Uses / Publishes /
//   Subscribes in internal.h) at construction; any other writer on its first publish.
#include <fastrtps/config.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <array>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <tuple>

#include "common/error.h"
#include "fastdds_gen/hhadpPubSubTypes.h"
#include "transport/internal.h"

namespace hhadp::transport_internal {
namespace {

namespace fdds = eprosima::fastdds::dds;
using ReturnCode = eprosima::fastrtps::types::ReturnCode_t;
namespace gen = hhadp::idl;

bool Ok(const ReturnCode& rc) {
  return rc == ReturnCode::RETCODE_OK;
}

// Whether this Fast DDS library has the DDS-Security plugins (fastrtps/config.h).
#if HAVE_SECURITY
constexpr bool kLibraryHasSecurity = true;
#else
constexpr bool kLibraryHasSecurity = false;
#endif

// ---- wire <-> generated type -------------------------------------------------
// Out-going: copy into the reused sample (vector assignment reuses capacity).
// In-coming: move out of the reused sample.

void ToIdl(const wire::RunAnnouncement& m, gen::RunAnnouncement& d) {
  d.schema_version(m.schema_version);
  d.run_id(m.run_id);
  d.scenario_hash(m.scenario_hash);
  d.scenario_toml(m.scenario_toml);
  d.aggregation_json(m.aggregation_json);
  d.training_toml(m.training_toml);
  d.table_cells(m.table_cells);
  d.coordinator_incarnation(m.coordinator_incarnation);
  d.mode(m.mode);
}
void FromIdl(gen::RunAnnouncement& d, wire::RunAnnouncement& m) {
  m.schema_version = d.schema_version();
  m.run_id = std::move(d.run_id());
  m.scenario_hash = std::move(d.scenario_hash());
  m.scenario_toml = std::move(d.scenario_toml());
  m.aggregation_json = std::move(d.aggregation_json());
  m.training_toml = std::move(d.training_toml());
  m.table_cells = d.table_cells();
  m.coordinator_incarnation = d.coordinator_incarnation();
  m.mode = std::move(d.mode());
}

void ToIdl(const wire::WorkRequest& m, gen::WorkRequest& d) {
  d.schema_version(m.schema_version);
  d.run_id(m.run_id);
  d.worker_id(m.worker_id);
  d.credit(m.credit);
  d.table_version(m.table_version);
  d.needs_snapshot(m.needs_snapshot);
}
void FromIdl(gen::WorkRequest& d, wire::WorkRequest& m) {
  m.schema_version = d.schema_version();
  m.run_id = std::move(d.run_id());
  m.worker_id = std::move(d.worker_id());
  m.credit = d.credit();
  m.table_version = d.table_version();
  m.needs_snapshot = d.needs_snapshot();
}

void ToIdl(const wire::Lease& m, gen::Lease& d) {
  d.schema_version(m.schema_version);
  d.run_id(m.run_id);
  d.worker_id(m.worker_id);
  d.lease_id(m.lease_id);
  d.path_ids(m.path_ids);
  d.table_version(m.table_version);
  d.timeout_ms(m.timeout_ms);
}
void FromIdl(gen::Lease& d, wire::Lease& m) {
  m.schema_version = d.schema_version();
  m.run_id = std::move(d.run_id());
  m.worker_id = std::move(d.worker_id());
  m.lease_id = d.lease_id();
  m.path_ids = std::move(d.path_ids());
  m.table_version = d.table_version();
  m.timeout_ms = d.timeout_ms();
}

void ToIdl(const wire::ObservationBatch& m, gen::ObservationBatch& d) {
  d.schema_version(m.schema_version);
  d.run_id(m.run_id);
  d.worker_id(m.worker_id);
  d.lease_id(m.lease_id);
  auto& paths = d.paths();
  paths.resize(m.paths.size());
  for (std::size_t i = 0; i < m.paths.size(); ++i) {
    const wire::PathObservations& p = m.paths[i];
    gen::PathObservations& g = paths[i];
    g.path_id(p.path_id);
    g.table_version(p.table_version);
    g.cells(p.cells);
    g.values(p.values);
    g.path_objective_N2(p.path_objective_N2);
    g.explored_steps(p.explored_steps);
    g.observation_count(p.observation_count);
  }
  d.credit(m.credit);
  d.table_version(m.table_version);
  d.merged_cells(m.merged_cells);
  d.merged_values(m.merged_values);
  d.merged_counts(m.merged_counts);
}
void FromIdl(gen::ObservationBatch& d, wire::ObservationBatch& m) {
  m.schema_version = d.schema_version();
  m.run_id = std::move(d.run_id());
  m.worker_id = std::move(d.worker_id());
  m.lease_id = d.lease_id();
  auto& paths = d.paths();
  m.paths.resize(paths.size());
  for (std::size_t i = 0; i < paths.size(); ++i) {
    gen::PathObservations& g = paths[i];
    wire::PathObservations& p = m.paths[i];
    p.path_id = g.path_id();
    p.table_version = g.table_version();
    p.cells = std::move(g.cells());
    p.values = std::move(g.values());
    p.path_objective_N2 = g.path_objective_N2();
    p.explored_steps = g.explored_steps();
    p.observation_count = g.observation_count();
  }
  m.credit = d.credit();
  m.table_version = d.table_version();
  m.merged_cells = std::move(d.merged_cells());
  m.merged_values = std::move(d.merged_values());
  m.merged_counts = std::move(d.merged_counts());
}

void ToIdl(const wire::TableChunk& m, gen::TableChunk& d) {
  d.schema_version(m.schema_version);
  d.run_id(m.run_id);
  d.from_version(m.from_version);
  d.to_version(m.to_version);
  d.chunk_index(m.chunk_index);
  d.chunk_count(m.chunk_count);
  d.snapshot(m.snapshot);
  d.first_cell(m.first_cell);
  d.cells(m.cells);
  d.values(m.values);
  d.visits(m.visits);
}
void FromIdl(gen::TableChunk& d, wire::TableChunk& m) {
  m.schema_version = d.schema_version();
  m.run_id = std::move(d.run_id());
  m.from_version = d.from_version();
  m.to_version = d.to_version();
  m.chunk_index = d.chunk_index();
  m.chunk_count = d.chunk_count();
  m.snapshot = d.snapshot();
  m.first_cell = d.first_cell();
  m.cells = std::move(d.cells());
  m.values = std::move(d.values());
  m.visits = std::move(d.visits());
}

void ToIdl(const wire::Heartbeat& m, gen::Heartbeat& d) {
  d.schema_version(m.schema_version);
  d.run_id(m.run_id);
  d.sender_id(m.sender_id);
  d.role(m.role);
  d.state(m.state);
  d.table_version(m.table_version);
  d.paths_done(m.paths_done);
  d.paths_per_s(m.paths_per_s);
  d.time_unix_ms(m.time_unix_ms);
}
void FromIdl(gen::Heartbeat& d, wire::Heartbeat& m) {
  m.schema_version = d.schema_version();
  m.run_id = std::move(d.run_id());
  m.sender_id = std::move(d.sender_id());
  m.role = std::move(d.role());
  m.state = std::move(d.state());
  m.table_version = d.table_version();
  m.paths_done = d.paths_done();
  m.paths_per_s = d.paths_per_s();
  m.time_unix_ms = d.time_unix_ms();
}

void ToIdl(const wire::Control& m, gen::Control& d) {
  d.schema_version(m.schema_version);
  d.run_id(m.run_id);
  d.sequence_number(m.sequence);
  d.command(m.command);
}
void FromIdl(gen::Control& d, wire::Control& m) {
  m.schema_version = d.schema_version();
  m.run_id = std::move(d.run_id());
  m.sequence = d.sequence_number();
  m.command = std::move(d.command());
}

template <class W>
struct Gen;
template <>
struct Gen<wire::RunAnnouncement> {
  using Type = gen::RunAnnouncement;
  using PubSub = gen::RunAnnouncementPubSubType;
};
template <>
struct Gen<wire::WorkRequest> {
  using Type = gen::WorkRequest;
  using PubSub = gen::WorkRequestPubSubType;
};
template <>
struct Gen<wire::Lease> {
  using Type = gen::Lease;
  using PubSub = gen::LeasePubSubType;
};
template <>
struct Gen<wire::ObservationBatch> {
  using Type = gen::ObservationBatch;
  using PubSub = gen::ObservationBatchPubSubType;
};
template <>
struct Gen<wire::TableChunk> {
  using Type = gen::TableChunk;
  using PubSub = gen::TableChunkPubSubType;
};
template <>
struct Gen<wire::Heartbeat> {
  using Type = gen::Heartbeat;
  using PubSub = gen::HeartbeatPubSubType;
};
template <>
struct Gen<wire::Control> {
  using Type = gen::Control;
  using PubSub = gen::ControlPubSubType;
};

// One topic's entities plus the reused samples.
template <class W>
struct Channel {
  fdds::Topic* topic = nullptr;              // null until the role uses the topic
  fdds::DataWriter* writer = nullptr;        // null until the first publish (other roles)
  bool writer_refused = false;               // the middleware would not create the writer
  fdds::DataReader* reader = nullptr;        // null when the role does not read the topic
  std::chrono::nanoseconds retry_budget{0};  // > 0 for KEEP_ALL writers, see send()
  std::mutex write_mutex;                    // writer, writer_refused, retry_budget, out
  typename Gen<W>::Type out;
  std::mutex take_mutex;
  typename Gen<W>::Type in;
};

using Prefix = std::array<unsigned char, 12>;

// Counts matched remote endpoints per remote participant (GUID prefix).
class MatchTracker {
 public:
  void set_own(const Prefix& own) { own_ = own; }
  void change(const fdds::InstanceHandle_t& endpoint, int delta) {
    Prefix p{};
    const auto* bytes = static_cast<const eprosima::fastrtps::rtps::octet*>(endpoint.value);
    std::copy(bytes, bytes + p.size(), p.begin());
    if (p == own_) return;  // our own readers matching our own writers
    std::lock_guard lock(mutex_);
    int& n = per_participant_[p];
    n += delta;
    if (n <= 0) per_participant_.erase(p);
  }
  int peers() const {
    std::lock_guard lock(mutex_);
    return static_cast<int>(per_participant_.size());
  }

 private:
  Prefix own_{};
  mutable std::mutex mutex_;
  std::map<Prefix, int> per_participant_;
};

class ReaderListener final : public fdds::DataReaderListener {
 public:
  ReaderListener(Doorbell& bell, MatchTracker& matches) : bell_(bell), matches_(matches) {}
  void on_data_available(fdds::DataReader*) override { bell_.ring(); }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& s) override {
    matches_.change(s.last_publication_handle, s.current_count_change);
  }

 private:
  Doorbell& bell_;
  MatchTracker& matches_;
};

class WriterListener final : public fdds::DataWriterListener {
 public:
  explicit WriterListener(MatchTracker& matches) : matches_(matches) {}
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    matches_.change(s.last_subscription_handle, s.current_count_change);
  }

 private:
  MatchTracker& matches_;
};

std::string FileUri(const std::string& path) {
  return "file://" + std::filesystem::absolute(path).string();
}

void AddSecurity(const SecurityOptions& s, fdds::DomainParticipantQos& qos) {
  if (!s.enabled) return;
  auto& p = qos.properties().properties();
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back(auth + "identity_ca", FileUri(s.identity_ca_pem));
  p.emplace_back(auth + "identity_certificate", FileUri(s.identity_cert_pem));
  p.emplace_back(auth + "private_key", FileUri(s.identity_key_pem));
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back(access + "permissions_ca", FileUri(s.permissions_ca_pem));
  p.emplace_back(access + "governance", FileUri(s.governance_p7s));
  p.emplace_back(access + "permissions", FileUri(s.permissions_p7s));
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

fdds::DomainParticipantFactory& Factory() {
  return *fdds::DomainParticipantFactory::get_instance();
}

void LoadProfiles(const std::string& field, const std::string& file) {
  // Loading a file a second time is a no-op for Fast DDS ("already parsed").
  if (!Ok(Factory().load_XML_profiles_file(file))) {
    throw InputError("transport." + field + " = " + file +
                     ": Fast DDS cannot load the XML (malformed, or it redefines profiles "
                     "already loaded from another file, e.g. FASTRTPS_DEFAULT_PROFILES_FILE)");
  }
}

fdds::DomainParticipantQos ParticipantQos(const TransportOptions& o) {
  fdds::DomainParticipantQos qos = Factory().get_default_participant_qos();
  if (!o.participant_profiles_file.empty()) {
    LoadProfiles("participant_profiles_file", o.participant_profiles_file);
  }
  if (!o.participant_profile.empty() &&
      !Ok(Factory().get_participant_qos_from_profile(o.participant_profile, qos))) {
    throw InputError("transport.participant_profile = " + o.participant_profile +
                     ": no such Fast DDS participant profile loaded");
  }
  qos.name(o.participant_name.empty() ? "hhadp" : o.participant_name);
  AddSecurity(o.security, qos);
  return qos;
}

class FastDdsTransport final : public Dispatching<FastDdsTransport> {
  friend Dispatching<FastDdsTransport>;  // calls send() and drain()

 public:
  explicit FastDdsTransport(const TransportOptions& options)
      : options_(options),
        qos_file_(ResolvedQosFile(options)),
        reader_listener_(bell_, matches_),
        writer_listener_(matches_) {
    RequireSecuritySupport(options_, kLibraryHasSecurity);
    LoadProfiles("qos_profiles_file", qos_file_);
    participant_ = Factory().create_participant(options_.domain_id, ParticipantQos(options_));
    if (participant_ == nullptr && options_.security.enabled) {
      // The files were readable (TransportOptions::Validate): their content is wrong.
      throw InputError(
          "transport.security: Fast DDS cannot create the secured participant "
          "(domain " +
          std::to_string(options_.domain_id) +
          "): a certificate not signed by the identity CA or not in RFC 2253 "
          "subject order, a governance or permissions file not signed by the "
          "permissions CA, or no grant for the certificate's subject");
    }
    if (participant_ == nullptr) {
      throw std::runtime_error("fastdds: cannot create the participant (domain " +
                               std::to_string(options_.domain_id) + ")");
    }
    // The authentication plugin derives a secured participant's GUID prefix from its
    // certificate and sets its first bit; Fast DDS's own prefixes start with its vendor
    // id (0x01). A clear bit means the dds.sec.* properties were ignored.
    if (options_.security.enabled && (participant_->guid().guidPrefix.value[0] & 0x80) == 0) {
      Destroy();
      throw InputError(
          "transport.security.enabled = true: this Fast DDS library created the "
          "participant without authentication (it ignores the dds.sec.* properties) and "
          "would run unsecured; use a build with security or run without --security-*");
    }
    secured_ = options_.security.enabled;
    try {
      CreateEntities();
    } catch (...) {
      Destroy();
      throw;
    }
  }
  ~FastDdsTransport() override { Destroy(); }

  void wait(std::chrono::milliseconds timeout) override { bell_.wait(timeout); }
  bool table_chunks_acknowledged() override {
    Channel<wire::TableChunk>& ch = channel<wire::TableChunk>();
    std::lock_guard lock(ch.write_mutex);
    return ch.writer == nullptr ||
           Ok(ch.writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 0)));
  }
  int matched_peers() const override { return matches_.peers(); }
  bool secured() const override { return secured_; }
  std::string participant_id() const override { return own_id_; }
  TransportStats stats() const override { return stats_.snapshot(); }
  std::string vendor() const override { return std::string(ToString(DdsVendor::kFastDds)); }

 private:
  void CreateEntities() {
    Prefix own{};
    const auto& prefix = participant_->guid().guidPrefix;
    std::copy(prefix.value, prefix.value + own.size(), own.begin());
    matches_.set_own(own);
    const eprosima::fastrtps::rtps::GUID_t guid = participant_->guid();
    std::array<unsigned char, 16> bytes{};
    std::copy(guid.guidPrefix.value, guid.guidPrefix.value + 12, bytes.begin());
    std::copy(guid.entityId.value, guid.entityId.value + 4, bytes.begin() + 12);
    own_id_ = GuidHex(bytes.data(), bytes.size());

    fdds::PublisherQos pub_qos = fdds::PUBLISHER_QOS_DEFAULT;
    pub_qos.partition().push_back(options_.run_id.c_str());
    publisher_ = participant_->create_publisher(pub_qos);
    fdds::SubscriberQos sub_qos = fdds::SUBSCRIBER_QOS_DEFAULT;
    sub_qos.partition().push_back(options_.run_id.c_str());
    subscriber_ = participant_->create_subscriber(sub_qos);
    if (publisher_ == nullptr || subscriber_ == nullptr) {
      throw std::runtime_error("fastdds: cannot create publisher/subscriber");
    }
    std::apply([&](auto&... ch) { (Open(ch), ...); }, channels_);
  }

  template <class W>
  void Open(Channel<W>& ch) {
    constexpr Topic topic = TopicOf<W>();
    if (!Uses(options_.role, topic)) return;  // made on the first publish, if any
    OpenTopic(ch);
    if (Publishes(options_.role, topic) && !OpenWriter(ch)) {
      const TopicInfo& info = Info(topic);
      if (secured_) {
        throw InputError(
            std::string("transport.security: Fast DDS will not create the writer of ") +
            info.topic_name +
            ": the permissions do not grant this identity its role's topics "
            "(deploy/security/make-certs.sh), or data_writer profile " +
            info.writer_profile + " in " + qos_file_ + " is invalid");
      }
      throw InputError("transport.qos_profiles_file = " + qos_file_ +
                       ": Fast DDS rejects data_writer profile " + info.writer_profile);
    }
    if (Subscribes(options_.role, topic)) OpenReader(ch, Info(topic));
  }

  template <class W>
  void OpenTopic(Channel<W>& ch) {
    if (ch.topic != nullptr) return;
    const TopicInfo& info = Info(TopicOf<W>());
    fdds::TypeSupport type(new typename Gen<W>::PubSub());
    type.register_type(participant_);
    ch.topic =
        participant_->create_topic(info.topic_name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (ch.topic == nullptr)
      throw std::runtime_error(std::string("fastdds: topic ") + info.topic_name);
  }

  // False when Fast DDS will not create the writer (permissions, or a profile it rejects).
  template <class W>
  bool OpenWriter(Channel<W>& ch) {
    const TopicInfo& info = Info(TopicOf<W>());
    fdds::DataWriterQos wq;
    if (!Ok(publisher_->get_datawriter_qos_from_profile(info.writer_profile, wq))) {
      throw InputError("transport.qos_profiles_file = " + qos_file_ + ": no data_writer profile " +
                       info.writer_profile);
    }
    ch.writer = publisher_->create_datawriter(ch.topic, wq, &writer_listener_,
                                              fdds::StatusMask::publication_matched());
    if (ch.writer == nullptr) return false;
    if (wq.history().kind == fdds::KEEP_ALL_HISTORY_QOS) {
      const auto& t = wq.reliability().max_blocking_time;
      ch.retry_budget = std::chrono::seconds(t.seconds) + std::chrono::nanoseconds(t.nanosec);
    }
    return true;
  }

  template <class W>
  void OpenReader(Channel<W>& ch, const TopicInfo& info) {
    fdds::DataReaderQos rq;
    if (!Ok(subscriber_->get_datareader_qos_from_profile(info.reader_profile, rq))) {
      throw InputError("transport.qos_profiles_file = " + qos_file_ + ": no data_reader profile " +
                       info.reader_profile);
    }
    const fdds::StatusMask mask = fdds::StatusMask::data_available()
                                  << fdds::StatusMask::subscription_matched();
    ch.reader = subscriber_->create_datareader(ch.topic, rq, &reader_listener_, mask);
    if (ch.reader == nullptr && secured_) {
      throw InputError(std::string("transport.security: Fast DDS will not create the reader of ") +
                       info.topic_name +
                       ": the permissions do not grant this identity its role's topics "
                       "(deploy/security/make-certs.sh), or data_reader profile " +
                       info.reader_profile + " in " + qos_file_ + " is invalid");
    }
    if (ch.reader == nullptr) {
      throw InputError("transport.qos_profiles_file = " + qos_file_ +
                       ": Fast DDS rejects data_reader profile " + info.reader_profile);
    }
  }

  void Destroy() {
    if (participant_ == nullptr) return;
    // Deleting the entities first guarantees no listener runs afterwards.
    participant_->delete_contained_entities();
    Factory().delete_participant(participant_);
    participant_ = nullptr;
  }

  template <class W>
  Channel<W>& channel() {
    return std::get<Channel<W>>(channels_);
  }

  // Fast DDS 2.9 sometimes returns false from write() on a full KEEP_ALL history
  // after a few milliseconds instead of waiting max_blocking_time for an
  // acknowledgement (seen at ~20k samples/s over UDP). For KEEP_ALL writers we
  // therefore retry until the profile's max_blocking_time is used up, which is
  // the blocking the profile asks for. KEEP_LAST writers never retry.
  template <class W>
  void send(const W& m) {
    Channel<W>& ch = channel<W>();
    bool ok = false;
    {
      std::lock_guard lock(ch.write_mutex);
      if (ch.writer == nullptr && !ch.writer_refused) {
        // A topic outside the role's (Publishes): its writer is made now, once.
        OpenTopic(ch);
        if (!OpenWriter(ch)) {
          ch.writer_refused = true;
          stats_.writer_refused();
        }
      }
      if (ch.writer == nullptr) {
        stats_.publish_failure();
        return;
      }
      ToIdl(m, ch.out);
      const auto deadline = std::chrono::steady_clock::now() + ch.retry_budget;
      ok = ch.writer->write(&ch.out);
      while (!ok && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        ok = ch.writer->write(&ch.out);
      }
    }
    ok ? stats_.published() : stats_.publish_failure();
  }

  template <class W>
  void drain(std::vector<W>& out) {
    Channel<W>& ch = channel<W>();
    if (ch.reader == nullptr) return;
    std::lock_guard lock(ch.take_mutex);
    fdds::SampleInfo info;
    while (Ok(ch.reader->take_next_sample(&ch.in, &info))) {
      if (!info.valid_data) continue;  // dispose / unregister notifications
      W m;
      FromIdl(ch.in, m);
      m.sender = SenderOf(info);
      if (Admit(m, options_.run_id, stats_)) out.push_back(std::move(m));
    }
  }

  // The writer's participant: its GUID prefix and the participant entity id, the GUID a
  // Cyclone reader reports for the same participant.
  static std::string SenderOf(const fdds::SampleInfo& info) {
    std::array<unsigned char, 16> guid{};
    const auto* bytes =
        static_cast<const eprosima::fastrtps::rtps::octet*>(info.publication_handle.value);
    std::copy(bytes, bytes + 12, guid.begin());
    const auto& participant = eprosima::fastrtps::rtps::c_EntityId_RTPSParticipant.value;
    std::copy(participant, participant + 4, guid.begin() + 12);
    return GuidHex(guid.data(), guid.size());
  }

  TransportOptions options_;
  std::string qos_file_;
  bool secured_ = false;  // the participant was created with the dds.sec.* plugins
  std::string own_id_;    // participant_id()
  StatsCounter stats_;
  Doorbell bell_;
  MatchTracker matches_;
  ReaderListener reader_listener_;
  WriterListener writer_listener_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::tuple<Channel<wire::RunAnnouncement>, Channel<wire::WorkRequest>, Channel<wire::Lease>,
             Channel<wire::ObservationBatch>, Channel<wire::TableChunk>, Channel<wire::Heartbeat>,
             Channel<wire::Control>>
      channels_;
};

}  // namespace

std::unique_ptr<Transport> MakeFastDdsTransport(const TransportOptions& options) {
  return std::make_unique<FastDdsTransport>(options);
}

}  // namespace hhadp::transport_internal
