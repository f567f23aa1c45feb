#pragma once
// Vendor-neutral pieces shared by the transport implementations (not part of the
// public interface; only transport/*.cpp and tests/transport include this).
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "transport/transport.h"

namespace hhadp::transport_internal {

// Implements every typed publish/take of Transport by forwarding to the derived
// class's `template <class M> void send(const M&)` and `void drain(std::vector<M>&)`,
// so each vendor writes the message plumbing once.
template <class Derived>
class Dispatching : public Transport {
 public:
  void publish(const wire::RunAnnouncement& m) final { self().send(m); }
  void publish(const wire::WorkRequest& m) final { self().send(m); }
  void publish(const wire::Lease& m) final { self().send(m); }
  void publish(const wire::ObservationBatch& m) final { self().send(m); }
  void publish(const wire::TableChunk& m) final { self().send(m); }
  void publish(const wire::Heartbeat& m) final { self().send(m); }
  void publish(const wire::Control& m) final { self().send(m); }

  void take(std::vector<wire::RunAnnouncement>& out) final { self().drain(out); }
  void take(std::vector<wire::WorkRequest>& out) final { self().drain(out); }
  void take(std::vector<wire::Lease>& out) final { self().drain(out); }
  void take(std::vector<wire::ObservationBatch>& out) final { self().drain(out); }
  void take(std::vector<wire::TableChunk>& out) final { self().drain(out); }
  void take(std::vector<wire::Heartbeat>& out) final { self().drain(out); }
  void take(std::vector<wire::Control>& out) final { self().drain(out); }

 private:
  Derived& self() { return static_cast<Derived&>(*this); }
};

enum class Topic : int {
  kRunAnnouncement,
  kWorkRequest,
  kLease,
  kObservationBatch,
  kTableChunk,
  kHeartbeat,
  kControl,
};
inline constexpr int kTopicCount = 7;

// The DDS topic name and the names of the data_writer / data_reader profiles in
// deploy/dds/qos.xml. Topic names and type names are the interop contract with
// any other DDS application (e.g. a Cyclone-based monitor).
struct TopicInfo {
  const char* topic_name;
  const char* writer_profile;
  const char* reader_profile;
};
const TopicInfo& Info(Topic topic);

template <class M>
constexpr Topic TopicOf();
template <>
constexpr Topic TopicOf<wire::RunAnnouncement>() {
  return Topic::kRunAnnouncement;
}
template <>
constexpr Topic TopicOf<wire::WorkRequest>() {
  return Topic::kWorkRequest;
}
template <>
constexpr Topic TopicOf<wire::Lease>() {
  return Topic::kLease;
}
template <>
constexpr Topic TopicOf<wire::ObservationBatch>() {
  return Topic::kObservationBatch;
}
template <>
constexpr Topic TopicOf<wire::TableChunk>() {
  return Topic::kTableChunk;
}
template <>
constexpr Topic TopicOf<wire::Heartbeat>() {
  return Topic::kHeartbeat;
}
template <>
constexpr Topic TopicOf<wire::Control>() {
  return Topic::kControl;
}

// Which topics a role reads. Readers are created only where the role consumes the
// data, so the coordinator does not receive (and deserialize) its own table chunks,
// and workers do not receive every other worker's observations. take() for a topic
// the role does not read returns nothing.
bool Subscribes(TransportRole role, Topic topic);
// Which topics a role publishes: their writers are created with the transport. A
// publish on another topic creates its writer then (readers that have not matched it
// yet miss the first samples); under DDS-Security the role's permissions refuse that
// writer (deploy/security/make-certs.sh grants exactly Publishes and Subscribes), and
// the publish fails and counts in TransportStats::writers_refused.
bool Publishes(TransportRole role, Topic topic);
// A topic the role neither publishes nor reads gets no DDS topic until it is
// published on (Cyclone's access control refuses a topic the permissions never name).
inline bool Uses(TransportRole role, Topic topic) {
  return Publishes(role, topic) || Subscribes(role, topic);
}

// A participant GUID (16 bytes: prefix and entity id) as the 32 lower-case hex digits of
// wire::*::sender.
std::string GuidHex(const unsigned char* bytes, std::size_t size);

// Throws InputError when `options` ask for DDS-Security but the vendor library was
// built without it: such a library ignores the dds.sec.* properties and would run
// unsecured. Each DDS transport calls it with its library's build flag.
void RequireSecuritySupport(const TransportOptions& options, bool library_has_security);

// Thread-safe counters behind TransportStats.
class StatsCounter {
 public:
  void published() { published_.fetch_add(1, std::memory_order_relaxed); }
  void received() { received_.fetch_add(1, std::memory_order_relaxed); }
  void foreign_run() { foreign_run_.fetch_add(1, std::memory_order_relaxed); }
  void bad_schema() { bad_schema_.fetch_add(1, std::memory_order_relaxed); }
  void publish_failure() { publish_failures_.fetch_add(1, std::memory_order_relaxed); }
  void writer_refused() { writers_refused_.fetch_add(1, std::memory_order_relaxed); }
  TransportStats snapshot() const;

 private:
  std::atomic<std::uint64_t> published_{0};
  std::atomic<std::uint64_t> received_{0};
  std::atomic<std::uint64_t> foreign_run_{0};
  std::atomic<std::uint64_t> bad_schema_{0};
  std::atomic<std::uint64_t> publish_failures_{0};
  std::atomic<std::uint64_t> writers_refused_{0};
};

// Edge-triggered wake-up for wait(): rung by the vendor's data-available
// callback, consumed by the next wait(). A reader the application never takes
// from therefore does not turn wait() into a busy loop.
class Doorbell {
 public:
  void ring() {
    {
      std::lock_guard lock(mutex_);
      pending_ = true;
    }
    cv_.notify_all();
  }
  void wait(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, timeout, [&] { return pending_; });
    pending_ = false;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool pending_ = false;
};

// The receive-side filter every transport applies: a sample is admitted only if
// it belongs to this run and speaks this schema. Counts what it drops.
template <class M>
bool Admit(const M& m, const std::string& run_id, StatsCounter& stats) {
  if (m.schema_version != wire::kSchemaVersion) {
    stats.bad_schema();
    return false;
  }
  if (m.run_id != run_id) {
    stats.foreign_run();
    return false;
  }
  stats.received();
  return true;
}

// The key of a message ("" for unkeyed topics), as declared with @key in
// idl/hhadp.idl.
inline std::string KeyOf(const wire::WorkRequest& m) {
  return m.worker_id;
}
inline std::string KeyOf(const wire::Lease& m) {
  return m.worker_id;
}
inline std::string KeyOf(const wire::Heartbeat& m) {
  return m.sender_id;
}
template <class M>
std::string KeyOf(const M&) {
  return {};
}

// qos_profiles_file, or the deploy/dds/qos.xml of the source tree when empty.
std::string ResolvedQosFile(const TransportOptions& options);

// The subset of an endpoint profile in deploy/dds/qos.xml that this project
// uses (Fast DDS profile syntax). Cyclone and the in-process transport build
// their QoS from it; Fast DDS reads the file itself.
struct EndpointQos {
  bool reliable = true;
  bool transient_local = false;
  bool keep_all = false;
  std::int32_t depth = 1;                      // KEEP_LAST depth
  std::int32_t max_samples = -1;               // -1 = unlimited
  std::int32_t max_instances = -1;             // -1 = unlimited
  std::int32_t max_samples_per_instance = -1;  // -1 = unlimited
  std::int64_t max_blocking_time_ns = 100'000'000;
};
// Throws InputError when the file or the profile cannot be read.
EndpointQos LoadEndpointQos(const std::string& file, const std::string& profile_name, bool writer);

// The SecurityOptions for participant `name` in a directory made by
// deploy/security/make-certs.sh (DIR/identity_ca.pem, DIR/NAME/cert.pem, ...).
using hhadp::SecurityFromCertDir;  // transport/transport.h

#if defined(HHADP_WITH_DDS)
std::unique_ptr<Transport> MakeFastDdsTransport(const TransportOptions& options);
std::unique_ptr<Transport> MakeCycloneTransport(const TransportOptions& options);
#endif

}  // namespace hhadp::transport_internal
