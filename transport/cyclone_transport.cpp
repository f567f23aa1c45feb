// Cyclone DDS 0.10 transport: the C API (there is no C++ binding in Debian 12)
// with the types idlc generates from idl/hhadp.idl, compiled as C++.
//
// * QoS: Cyclone 0.10 has no XML QoS profiles, so each endpoint's QoS is built
//   from the same Fast DDS-syntax profile in qos_profiles_file
//   (transport_internal::LoadEndpointQos). For TRANSIENT_LOCAL the durability
//   service history is set equal to the writer history: Cyclone keeps
//   durability_service.history (default KEEP_LAST 1!) for late joiners.
// * Participant config: cyclone_config_uri (same syntax as CYCLONEDDS_URI) creates
//   the domain explicitly; empty means Cyclone reads CYCLONEDDS_URI itself.
// * publish(): the C sample borrows the wire struct's strings and vector buffers
//   (no copy before serialization); dds_write() only blocks for a KEEP_ALL
//   history that is full, bounded by max_blocking_time.
// * take(): loaned dds_take() in batches of 64, copied into wire structs. `sender` is
//   the participant_key of the matched writer (dds_get_matched_publication_data of
//   the sample's publication_handle), cached per writer.
// * Endpoints: topics, writers and readers of the role (Uses / Publishes /
//   Subscribes in internal.h) at construction; any other writer on its first publish.
#include <dds/dds.h>
#include <dds/features.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <tuple>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "common/error.h"
#include "cyclone_gen/hhadp.h"
#include "transport/internal.h"

namespace hhadp::transport_internal {
namespace {

// ---- wire -> C sample (borrowing) and C sample -> wire (copying) -------------------

char* Borrow(const std::string& s) {
  return const_cast<char*>(s.c_str());
}

template <class T>
std::uint32_t Length(const std::vector<T>& v) {
  if (v.size() > UINT32_MAX) throw std::length_error("cyclone: sequence longer than 2^32");
  return static_cast<std::uint32_t>(v.size());
}
dds_sequence_uint64 Borrow(const std::vector<std::uint64_t>& v) {
  return {Length(v), Length(v), const_cast<std::uint64_t*>(v.data()), false};
}
dds_sequence_uint32 Borrow(const std::vector<std::uint32_t>& v) {
  return {Length(v), Length(v), const_cast<std::uint32_t*>(v.data()), false};
}
dds_sequence_double Borrow(const std::vector<double>& v) {
  return {Length(v), Length(v), const_cast<double*>(v.data()), false};
}
std::string Copy(const char* s) {
  return s == nullptr ? std::string() : std::string(s);
}
template <class Seq, class T>
void Copy(const Seq& s, std::vector<T>& out) {
  out.assign(s._buffer, s._buffer + s._length);
}

hhadp_idl_RunAnnouncement ToC(const wire::RunAnnouncement& m) {
  return {m.schema_version,        Borrow(m.run_id),           Borrow(m.scenario_hash),
          Borrow(m.scenario_toml), Borrow(m.aggregation_json), Borrow(m.training_toml),
          m.table_cells,           m.coordinator_incarnation,  Borrow(m.mode)};
}
void FromC(const hhadp_idl_RunAnnouncement& c, wire::RunAnnouncement& m) {
  m.schema_version = c.schema_version;
  m.run_id = Copy(c.run_id);
  m.scenario_hash = Copy(c.scenario_hash);
  m.scenario_toml = Copy(c.scenario_toml);
  m.aggregation_json = Copy(c.aggregation_json);
  m.training_toml = Copy(c.training_toml);
  m.table_cells = c.table_cells;
  m.coordinator_incarnation = c.coordinator_incarnation;
  m.mode = Copy(c.mode);
}

hhadp_idl_WorkRequest ToC(const wire::WorkRequest& m) {
  return {m.schema_version, Borrow(m.run_id), Borrow(m.worker_id),
          m.credit,         m.table_version,  m.needs_snapshot};
}
void FromC(const hhadp_idl_WorkRequest& c, wire::WorkRequest& m) {
  m.schema_version = c.schema_version;
  m.run_id = Copy(c.run_id);
  m.worker_id = Copy(c.worker_id);
  m.credit = c.credit;
  m.table_version = c.table_version;
  m.needs_snapshot = c.needs_snapshot;
}

hhadp_idl_Lease ToC(const wire::Lease& m) {
  return {m.schema_version,   Borrow(m.run_id), Borrow(m.worker_id), m.lease_id,
          Borrow(m.path_ids), m.table_version,  m.timeout_ms};
}
void FromC(const hhadp_idl_Lease& c, wire::Lease& m) {
  m.schema_version = c.schema_version;
  m.run_id = Copy(c.run_id);
  m.worker_id = Copy(c.worker_id);
  m.lease_id = c.lease_id;
  Copy(c.path_ids, m.path_ids);
  m.table_version = c.table_version;
  m.timeout_ms = c.timeout_ms;
}

// The batch's paths need C structs of their own: they live in `scratch` until the write.
hhadp_idl_ObservationBatch ToC(const wire::ObservationBatch& m,
                               std::vector<hhadp_idl_PathObservations>& scratch) {
  scratch.clear();
  for (const auto& p : m.paths)
    scratch.push_back({p.path_id, p.table_version, Borrow(p.cells), Borrow(p.values),
                       p.path_objective_N2, p.explored_steps, p.observation_count});
  return {m.schema_version,
          Borrow(m.run_id),
          Borrow(m.worker_id),
          m.lease_id,
          {Length(scratch), Length(scratch), scratch.data(), false},
          m.credit,
          m.table_version,
          Borrow(m.merged_cells),
          Borrow(m.merged_values),
          Borrow(m.merged_counts)};
}
void FromC(const hhadp_idl_ObservationBatch& c, wire::ObservationBatch& m) {
  m.schema_version = c.schema_version;
  m.run_id = Copy(c.run_id);
  m.worker_id = Copy(c.worker_id);
  m.lease_id = c.lease_id;
  m.paths.resize(c.paths._length);
  for (std::uint32_t i = 0; i < c.paths._length; ++i) {
    const hhadp_idl_PathObservations& cp = c.paths._buffer[i];
    wire::PathObservations& p = m.paths[i];
    p.path_id = cp.path_id;
    p.table_version = cp.table_version;
    Copy(cp.cells, p.cells);
    Copy(cp.values, p.values);
    p.path_objective_N2 = cp.path_objective_N2;
    p.explored_steps = cp.explored_steps;
    p.observation_count = cp.observation_count;
  }
  m.credit = c.credit;
  m.table_version = c.table_version;
  Copy(c.merged_cells, m.merged_cells);
  Copy(c.merged_values, m.merged_values);
  Copy(c.merged_counts, m.merged_counts);
}

hhadp_idl_TableChunk ToC(const wire::TableChunk& m) {
  return {m.schema_version, Borrow(m.run_id), m.from_version,  m.to_version,
          m.chunk_index,    m.chunk_count,    m.snapshot,      m.first_cell,
          Borrow(m.cells),  Borrow(m.values), Borrow(m.visits)};
}
void FromC(const hhadp_idl_TableChunk& c, wire::TableChunk& m) {
  m.schema_version = c.schema_version;
  m.run_id = Copy(c.run_id);
  m.from_version = c.from_version;
  m.to_version = c.to_version;
  m.chunk_index = c.chunk_index;
  m.chunk_count = c.chunk_count;
  m.snapshot = c.snapshot;
  m.first_cell = c.first_cell;
  Copy(c.cells, m.cells);
  Copy(c.values, m.values);
  Copy(c.visits, m.visits);
}

hhadp_idl_Heartbeat ToC(const wire::Heartbeat& m) {
  return {m.schema_version, Borrow(m.run_id), Borrow(m.sender_id), Borrow(m.role), Borrow(m.state),
          m.table_version,  m.paths_done,     m.paths_per_s,       m.time_unix_ms};
}
void FromC(const hhadp_idl_Heartbeat& c, wire::Heartbeat& m) {
  m.schema_version = c.schema_version;
  m.run_id = Copy(c.run_id);
  m.sender_id = Copy(c.sender_id);
  m.role = Copy(c.role);
  m.state = Copy(c.state);
  m.table_version = c.table_version;
  m.paths_done = c.paths_done;
  m.paths_per_s = c.paths_per_s;
  m.time_unix_ms = c.time_unix_ms;
}

hhadp_idl_Control ToC(const wire::Control& m) {
  return {m.schema_version, Borrow(m.run_id), m.sequence, Borrow(m.command)};
}
void FromC(const hhadp_idl_Control& c, wire::Control& m) {
  m.schema_version = c.schema_version;
  m.run_id = Copy(c.run_id);
  m.sequence = c.sequence_number;
  m.command = Copy(c.command);
}

template <class W>
struct Gen;
template <>
struct Gen<wire::RunAnnouncement> {
  using Type = hhadp_idl_RunAnnouncement;
  static const dds_topic_descriptor_t* desc() { return &hhadp_idl_RunAnnouncement_desc; }
};
template <>
struct Gen<wire::WorkRequest> {
  using Type = hhadp_idl_WorkRequest;
  static const dds_topic_descriptor_t* desc() { return &hhadp_idl_WorkRequest_desc; }
};
template <>
struct Gen<wire::Lease> {
  using Type = hhadp_idl_Lease;
  static const dds_topic_descriptor_t* desc() { return &hhadp_idl_Lease_desc; }
};
template <>
struct Gen<wire::ObservationBatch> {
  using Type = hhadp_idl_ObservationBatch;
  static const dds_topic_descriptor_t* desc() { return &hhadp_idl_ObservationBatch_desc; }
};
template <>
struct Gen<wire::TableChunk> {
  using Type = hhadp_idl_TableChunk;
  static const dds_topic_descriptor_t* desc() { return &hhadp_idl_TableChunk_desc; }
};
template <>
struct Gen<wire::Heartbeat> {
  using Type = hhadp_idl_Heartbeat;
  static const dds_topic_descriptor_t* desc() { return &hhadp_idl_Heartbeat_desc; }
};
template <>
struct Gen<wire::Control> {
  using Type = hhadp_idl_Control;
  static const dds_topic_descriptor_t* desc() { return &hhadp_idl_Control_desc; }
};

std::string RcText(dds_return_t rc) {
  return dds_strretcode(rc);
}

[[noreturn]] void Fail(const std::string& what, dds_return_t rc) {
  throw std::runtime_error("cyclone: " + what + ": " + RcText(rc));
}

// Whether this Cyclone library was built with DDS-Security (dds/features.h).
#if defined(DDS_HAS_SECURITY)
constexpr bool kLibraryHasSecurity = true;
#else
constexpr bool kLibraryHasSecurity = false;
#endif

// ---- QoS from the profile file ----------------------------------------------------

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

std::int32_t Limit(std::int32_t v) {
  return v < 0 ? DDS_LENGTH_UNLIMITED : v;
}

QosPtr EndpointQosFor(const EndpointQos& e) {
  QosPtr q(dds_create_qos());
  dds_qset_reliability(q.get(), e.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       e.max_blocking_time_ns);
  dds_qset_durability(q.get(),
                      e.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  const dds_history_kind_t kind = e.keep_all ? DDS_HISTORY_KEEP_ALL : DDS_HISTORY_KEEP_LAST;
  dds_qset_history(q.get(), kind, e.depth);
  dds_qset_resource_limits(q.get(), Limit(e.max_samples), Limit(e.max_instances),
                           Limit(e.max_samples_per_instance));
  if (e.transient_local) {
    dds_qset_durability_service(q.get(), 0, kind, e.depth, Limit(e.max_samples),
                                Limit(e.max_instances), Limit(e.max_samples_per_instance));
  }
  return q;
}

// ---- security ---------------------------------------------------------------------

std::string FileUri(const std::string& path) {
  return "file://" + std::filesystem::absolute(path).string();
}

void AddPlugin(dds_qos_t* q, const std::string& kind, const char* library, const char* init,
               const char* finalize) {
  const std::string prefix = "dds.sec." + kind + ".library.";
  const std::string path = std::string(HHADP_CYCLONE_SECURITY_DIR) + "/" + library;
  dds_qset_prop(q, (prefix + "path").c_str(), path.c_str());
  dds_qset_prop(q, (prefix + "init").c_str(), init);
  dds_qset_prop(q, (prefix + "finalize").c_str(), finalize);
}

void AddSecurity(const SecurityOptions& s, dds_qos_t* q) {
  if (!s.enabled) return;
  // Full library paths: Debian installs the plugins outside the loader path
  // (docs/DDS.md, vendor note 8).
  AddPlugin(q, "auth", "libdds_security_auth.so", "init_authentication", "finalize_authentication");
  AddPlugin(q, "crypto", "libdds_security_crypto.so", "init_crypto", "finalize_crypto");
  AddPlugin(q, "access", "libdds_security_ac.so", "init_access_control", "finalize_access_control");
  dds_qset_prop(q, "dds.sec.auth.identity_ca", FileUri(s.identity_ca_pem).c_str());
  dds_qset_prop(q, "dds.sec.auth.identity_certificate", FileUri(s.identity_cert_pem).c_str());
  dds_qset_prop(q, "dds.sec.auth.private_key", FileUri(s.identity_key_pem).c_str());
  dds_qset_prop(q, "dds.sec.access.permissions_ca", FileUri(s.permissions_ca_pem).c_str());
  dds_qset_prop(q, "dds.sec.access.governance", FileUri(s.governance_p7s).c_str());
  dds_qset_prop(q, "dds.sec.access.permissions", FileUri(s.permissions_p7s).c_str());
}

// ---- explicitly configured domains --------------------------------------------------
// dds_create_domain() applies a config to a domain id for the whole process, and
// deleting the domain deletes every participant in it. So domains created from
// cyclone_config_uri are shared and reference-counted per process.

class DomainRegistry {
 public:
  static DomainRegistry& instance() {
    static DomainRegistry r;
    return r;
  }

  void acquire(int domain_id, const std::string& config) {
    std::lock_guard lock(mutex_);
    auto it = domains_.find(domain_id);
    if (it != domains_.end()) {
      if (!config.empty() && config != it->second.config) {
        throw std::runtime_error("cyclone: domain " + std::to_string(domain_id) +
                                 " already runs with config " + it->second.config +
                                 " in this process; cannot also use " + config);
      }
      ++it->second.users;
      return;
    }
    if (config.empty()) return;  // implicit domain: CYCLONEDDS_URI or defaults
    const dds_entity_t d =
        dds_create_domain(static_cast<dds_domainid_t>(domain_id), config.c_str());
    if (d < 0) {
      Fail("cannot create domain " + std::to_string(domain_id) + " from " + config +
               " (a participant without cyclone_config_uri may already use this domain id)",
           d);
    }
    domains_[domain_id] = {d, config, 1};
  }

  void release(int domain_id) {
    std::lock_guard lock(mutex_);
    auto it = domains_.find(domain_id);
    if (it == domains_.end() || --it->second.users > 0) return;
    dds_delete(it->second.handle);
    domains_.erase(it);
  }

 private:
  struct Domain {
    dds_entity_t handle;
    std::string config;
    int users;
  };
  std::mutex mutex_;
  std::map<int, Domain> domains_;
};

// ---- the transport ------------------------------------------------------------------

template <class W>
struct Channel {
  dds_entity_t topic = 0;                // 0 until the role uses the topic
  std::atomic<dds_entity_t> writer = 0;  // 0 until the first publish (other roles)
  bool writer_refused = false;           // the middleware would not create the writer
  std::mutex writer_mutex;               // topic and writer made on a publish
  dds_entity_t reader = 0;               // 0 when the role does not read the topic
  std::mutex sender_mutex;
  std::unordered_map<dds_instance_handle_t, std::string> sender_of;  // writer -> participant
};

void OnDataAvailable(dds_entity_t, void* arg) {
  static_cast<Doorbell*>(arg)->ring();
}

using Guid = std::array<unsigned char, 16>;
Guid ToArray(const dds_guid_t& g) {
  Guid a{};
  std::memcpy(a.data(), g.v, a.size());
  return a;
}

class CycloneTransport final : public Dispatching<CycloneTransport> {
  friend Dispatching<CycloneTransport>;  // calls send() and drain()

 public:
  explicit CycloneTransport(const TransportOptions& options)
      : options_(options), qos_file_(ResolvedQosFile(options)) {
    RequireSecuritySupport(options_, kLibraryHasSecurity);
    DomainRegistry::instance().acquire(options_.domain_id, options_.cyclone_config_uri);
    try {
      CreateParticipant();
      std::apply([&](auto&... ch) { (Open(ch), ...); }, channels_);
    } catch (...) {
      Destroy();
      throw;
    }
  }
  ~CycloneTransport() override { Destroy(); }

  void wait(std::chrono::milliseconds timeout) override { bell_->wait(timeout); }
  bool table_chunks_acknowledged() override {
    const dds_entity_t w = std::get<Channel<wire::TableChunk>>(channels_).writer;
    return w <= 0 || dds_wait_for_acks(w, 0) == DDS_RETCODE_OK;
  }
  int matched_peers() const override;
  bool secured() const override { return secured_; }
  std::string participant_id() const override { return GuidHex(own_.data(), own_.size()); }
  TransportStats stats() const override { return stats_.snapshot(); }
  std::string vendor() const override { return std::string(ToString(DdsVendor::kCyclone)); }

 private:
  void CreateParticipant() {
    QosPtr pq(dds_create_qos());
    dds_qset_entity_name(
        pq.get(), options_.participant_name.empty() ? "hhadp" : options_.participant_name.c_str());
    AddSecurity(options_.security, pq.get());
    participant_ =
        dds_create_participant(static_cast<dds_domainid_t>(options_.domain_id), pq.get(), nullptr);
    if (participant_ < 0) {
      const dds_return_t rc = participant_;
      participant_ = 0;
      if (options_.security.enabled) {
        // The files were readable (TransportOptions::Validate): the plugins did not load
        // or the files' content is wrong.
        throw InputError(
            "transport.security: Cyclone cannot create the secured participant (" + RcText(rc) +
            "): the security plugins in " + HHADP_CYCLONE_SECURITY_DIR +
            " did not load, or a certificate is not signed by the identity CA or not in RFC "
            "2253 subject order, or the governance or permissions are not signed by the "
            "permissions CA, or no grant matches the certificate's subject");
      }
      Fail("cannot create the participant", rc);
    }
    secured_ = options_.security.enabled;
    dds_guid_t guid;
    if (dds_get_guid(participant_, &guid) == DDS_RETCODE_OK) own_ = ToArray(guid);

    QosPtr part(dds_create_qos());
    dds_qset_partition1(part.get(), options_.run_id.c_str());
    publisher_ = dds_create_publisher(participant_, part.get(), nullptr);
    subscriber_ = dds_create_subscriber(participant_, part.get(), nullptr);
    if (publisher_ < 0) Fail("cannot create the publisher", publisher_);
    if (subscriber_ < 0) Fail("cannot create the subscriber", subscriber_);
  }

  template <class W>
  void Open(Channel<W>& ch) {
    constexpr Topic topic = TopicOf<W>();
    if (!Uses(options_.role, topic)) return;  // made on the first publish, if any
    const TopicInfo& info = Info(topic);
    if (const dds_return_t rc = OpenTopic(ch); rc < 0) Refused("topic", info.topic_name, rc);
    if (Publishes(options_.role, topic)) {
      if (const dds_return_t rc = OpenWriter(ch); rc < 0)
        Refused("writer", info.writer_profile, rc);
    }
    if (!Subscribes(options_.role, topic)) return;

    QosPtr rq = EndpointQosFor(LoadEndpointQos(qos_file_, info.reader_profile, false));
    dds_listener_t* listener = dds_create_listener(bell_.get());
    dds_lset_data_available(listener, OnDataAvailable);
    ch.reader = dds_create_reader(subscriber_, ch.topic, rq.get(), listener);
    dds_delete_listener(listener);  // the reader keeps a copy
    if (ch.reader < 0) {
      const dds_return_t rc = ch.reader;
      ch.reader = 0;
      Refused("reader", info.reader_profile, rc);
    }
  }

  // The role's own endpoints must exist: a secured participant whose permissions refuse
  // one has a certificate of another role (or permissions of another set-up).
  [[noreturn]] void Refused(const char* what, const char* name, dds_return_t rc) {
    if (rc == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) {
      throw InputError(std::string("transport.security: the permissions refuse the ") + what + " " +
                       name +
                       " this participant's role needs: its certificate is not one of the role's "
                       "(deploy/security/make-certs.sh)");
    }
    Fail(std::string("cannot create ") + what + " " + name, rc);
  }

  template <class W>
  dds_return_t OpenTopic(Channel<W>& ch) {
    if (ch.topic > 0) return ch.topic;
    const dds_entity_t t = dds_create_topic(participant_, Gen<W>::desc(),
                                            Info(TopicOf<W>()).topic_name, nullptr, nullptr);
    if (t > 0) ch.topic = t;
    return t;
  }

  template <class W>
  dds_return_t OpenWriter(Channel<W>& ch) {
    QosPtr wq = EndpointQosFor(LoadEndpointQos(qos_file_, Info(TopicOf<W>()).writer_profile, true));
    const dds_entity_t w = dds_create_writer(publisher_, ch.topic, wq.get(), nullptr);
    if (w > 0) ch.writer.store(w);
    return w;
  }

  // The writer of a topic outside the role's (Publishes), made on its first publish; 0
  // when the middleware refuses it (counted once).
  template <class W>
  dds_entity_t WriterFor(Channel<W>& ch) {
    if (const dds_entity_t w = ch.writer.load(); w > 0) return w;
    std::lock_guard lock(ch.writer_mutex);
    if (ch.writer.load() > 0 || ch.writer_refused) return ch.writer.load();
    if (OpenTopic(ch) < 0 || OpenWriter(ch) < 0) {
      ch.writer_refused = true;
      stats_.writer_refused();
    }
    return ch.writer.load();
  }

  // The participant of the writer of a sample, as wire::*::sender. Our own writers'
  // samples come back to our own readers (standard DDS), and they are ours.
  template <class W>
  std::string SenderOf(Channel<W>& ch, dds_instance_handle_t writer) {
    std::lock_guard lock(ch.sender_mutex);
    if (const auto it = ch.sender_of.find(writer); it != ch.sender_of.end()) return it->second;
    std::string sender;
    if (dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(ch.reader, writer)) {
      sender = GuidHex(ep->participant_key.v, sizeof ep->participant_key.v);
      dds_builtintopic_free_endpoint(ep);
    } else if (OwnWriter(writer)) {
      sender = GuidHex(own_.data(), own_.size());
    } else {
      return sender;  // a writer no longer matched: unknown, not remembered
    }
    // Remote writers come and go; the map holds the ones seen lately.
    constexpr std::size_t kMaxWriters = 4096;
    if (ch.sender_of.size() >= kMaxWriters) ch.sender_of.clear();
    ch.sender_of.emplace(writer, sender);
    return sender;
  }

  bool OwnWriter(dds_instance_handle_t handle) const {
    bool own = false;
    ForEachEndpoint([&](dds_entity_t w, dds_entity_t) {
      dds_instance_handle_t ih = 0;
      if (w > 0 && dds_get_instance_handle(w, &ih) == DDS_RETCODE_OK && ih == handle) own = true;
    });
    return own;
  }

  std::vector<hhadp_idl_PathObservations> path_scratch_;  // send(ObservationBatch) only

  // Takes and drops what `reader` holds (nothing once it is deleted).
  static void Discard(dds_entity_t reader) {
    constexpr std::size_t kBatch = 64;
    std::array<void*, kBatch> samples{};
    std::array<dds_sample_info_t, kBatch> infos{};
    const dds_return_t n = dds_take(reader, samples.data(), infos.data(), kBatch, kBatch);
    if (n > 0) dds_return_loan(reader, samples.data(), n);
  }

  void Destroy() {
    if (participant_ > 0 && !DeleteParticipant()) {
      std::fprintf(stderr,
                   "cyclone: deleting the participant of domain %d did not finish (docs/DDS.md, "
                   "vendor note 13); it is left to the end of the process\n",
                   options_.domain_id);
      (void)bell_.release();  // its remaining readers' listeners may still ring it
      participant_ = 0;
      return;  // the domain too: deleting it would wait for the same thread
    }
    participant_ = 0;
    DomainRegistry::instance().release(options_.domain_id);
  }

  // Deletes the participant and everything in it; false when Cyclone has not finished after
  // kDeleteTimeout. Cyclone's receive thread retries storing a reliable sample in a full
  // KEEP_ALL reader until there is room, and deleting any reader waits for that thread
  // (docs/DDS.md, vendor note 13). So the readers are deleted first, one by one, while the
  // ones still open are drained; a remote writer that fills a closed reader before Cyclone
  // has let go of it still blocks the deletion, which then goes on in the background.
  bool DeleteParticipant() {
    constexpr auto kDeleteTimeout = std::chrono::seconds(15);
    struct State {
      std::mutex m;
      std::condition_variable cv;
      std::vector<dds_entity_t> readers;
      std::size_t closed = 0;  // readers[0, closed) are being deleted: not taken from
      bool readers_gone = false;
      bool finished = false;
    };
    auto st = std::make_shared<State>();
    ForEachEndpoint([&](dds_entity_t, dds_entity_t r) {
      if (r > 0) st->readers.push_back(r);
    });
    std::thread drain([st] {
      std::unique_lock lock(st->m);
      while (!st->readers_gone) {
        for (std::size_t i = st->closed; i < st->readers.size(); ++i) Discard(st->readers[i]);
        st->cv.wait_for(lock, std::chrono::milliseconds(1));
      }
    });
    std::thread deleter([st, participant = participant_] {
      for (std::size_t i = 0; i < st->readers.size(); ++i) {
        {
          std::lock_guard lock(st->m);
          st->closed = i + 1;
        }
        dds_delete(st->readers[i]);
      }
      {
        std::lock_guard lock(st->m);
        st->readers_gone = true;
      }
      st->cv.notify_all();
      dds_delete(participant);  // every other contained entity
      {
        std::lock_guard lock(st->m);
        st->finished = true;
      }
      st->cv.notify_all();
    });
    std::unique_lock lock(st->m);
    const bool finished = st->cv.wait_for(lock, kDeleteTimeout, [&] { return st->finished; });
    st->readers_gone = true;  // stops the drain if a reader's deletion is what hangs
    lock.unlock();
    st->cv.notify_all();
    drain.join();
    if (finished) {
      deleter.join();
    } else {
      deleter.detach();
    }
    return finished;
  }

  template <class W>
  void send(const W& m) {
    typename Gen<W>::Type sample;
    if constexpr (std::is_same_v<W, wire::ObservationBatch>)
      sample = ToC(m, path_scratch_);
    else
      sample = ToC(m);
    const dds_entity_t writer = WriterFor(std::get<Channel<W>>(channels_));
    if (writer <= 0) {
      stats_.publish_failure();
      return;
    }
    const dds_return_t rc = dds_write(writer, &sample);
    rc == DDS_RETCODE_OK ? stats_.published() : stats_.publish_failure();
  }

  template <class W>
  void drain(std::vector<W>& out) {
    Channel<W>& ch = std::get<Channel<W>>(channels_);
    const dds_entity_t reader = ch.reader;
    if (reader == 0) return;
    constexpr std::size_t kBatch = 64;
    std::array<void*, kBatch> samples{};
    std::array<dds_sample_info_t, kBatch> infos{};
    for (;;) {
      samples[0] = nullptr;  // null first pointer: Cyclone lends its own buffers
      const dds_return_t n = dds_take(reader, samples.data(), infos.data(), kBatch, kBatch);
      if (n <= 0) return;
      for (dds_return_t i = 0; i < n; ++i) {
        const dds_sample_info_t& info = infos[static_cast<std::size_t>(i)];
        if (!info.valid_data) continue;
        W m;
        FromC(*static_cast<const typename Gen<W>::Type*>(samples[static_cast<std::size_t>(i)]), m);
        m.sender = SenderOf(ch, info.publication_handle);
        if (Admit(m, options_.run_id, stats_)) out.push_back(std::move(m));
      }
      dds_return_loan(reader, samples.data(), n);
      if (static_cast<std::size_t>(n) < kBatch) return;
    }
  }

  template <class F>
  void ForEachEndpoint(F&& f) const {
    std::apply([&](const auto&... ch) { (f(ch.writer, ch.reader), ...); }, channels_);
  }

  TransportOptions options_;
  std::string qos_file_;
  bool secured_ = false;  // the participant was created with the security plugins
  StatsCounter stats_;
  // The readers' listeners ring it; on the heap, because a participant whose deletion does
  // not finish (Destroy) keeps it.
  std::unique_ptr<Doorbell> bell_ = std::make_unique<Doorbell>();
  Guid own_{};
  dds_entity_t participant_ = 0;
  dds_entity_t publisher_ = 0;
  dds_entity_t subscriber_ = 0;
  std::tuple<Channel<wire::RunAnnouncement>, Channel<wire::WorkRequest>, Channel<wire::Lease>,
             Channel<wire::ObservationBatch>, Channel<wire::TableChunk>, Channel<wire::Heartbeat>,
             Channel<wire::Control>>
      channels_;
};

// Remote participants owning at least one endpoint matched with ours. Queried on
// demand (callers poll it while waiting for a coordinator; it is not hot).
void CollectMatched(dds_entity_t entity, bool writer, const Guid& own, std::set<Guid>& out) {
  constexpr std::size_t kMax = 256;
  std::array<dds_instance_handle_t, kMax> handles{};
  const dds_return_t n = writer ? dds_get_matched_subscriptions(entity, handles.data(), kMax)
                                : dds_get_matched_publications(entity, handles.data(), kMax);
  for (dds_return_t i = 0; i < std::min<dds_return_t>(n, static_cast<dds_return_t>(kMax)); ++i) {
    const auto h = handles[static_cast<std::size_t>(i)];
    dds_builtintopic_endpoint_t* ep = writer ? dds_get_matched_subscription_data(entity, h)
                                             : dds_get_matched_publication_data(entity, h);
    if (ep == nullptr) continue;
    const Guid p = ToArray(ep->participant_key);
    if (p != own) out.insert(p);
    dds_builtintopic_free_endpoint(ep);
  }
}

int CycloneTransport::matched_peers() const {
  std::set<Guid> peers;
  ForEachEndpoint([&](dds_entity_t w, dds_entity_t r) {
    if (w > 0) CollectMatched(w, true, own_, peers);
    if (r > 0) CollectMatched(r, false, own_, peers);
  });
  return static_cast<int>(peers.size());
}

}  // namespace

std::unique_ptr<Transport> MakeCycloneTransport(const TransportOptions& options) {
  return std::make_unique<CycloneTransport>(options);
}

}  // namespace hhadp::transport_internal
