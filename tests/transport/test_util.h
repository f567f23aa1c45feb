#pragma once
// Helpers shared by the transport tests: one sample of every message type with
// distinctive content, field-by-field comparison, unique run ids / domain ids,
// polling helpers (child processes: tests/support/process.h).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "tests/support/process.h"
#include "tests/support/unique_ids.h"
#include "transport/transport.h"

namespace hhadp::test {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

inline const std::string kDdsDir = std::string(HHADP_SOURCE_DIR) + "/deploy/dds";

// Unique per process and call, so parallel ctest runs never share a partition.
inline std::string UniqueRun(const std::string& tag) {
  return test::UniqueRunId("t", tag);
}

// A domain id in [20, 219]; tests in separate domains do not even see each other's
// discovery traffic.
inline int UniqueDomain() {
  return test::UniqueDomainId(20, 200);
}

// Options for a loopback test: UDP only for Fast DDS (no /dev/shm files), the
// loopback config for Cyclone. These are the shipped deploy/dds profiles.
inline TransportOptions LoopbackOptions(const std::string& vendor, const std::string& run,
                                        int domain, TransportRole role,
                                        const std::string& name = "test") {
  TransportOptions o;
  SelectTransport(o, vendor);
  o.domain_id = domain;
  o.run_id = run;
  o.role = role;
  o.participant_name = name;
  if (vendor == "fastdds") {
    o.participant_profiles_file = kDdsDir + "/fastdds-loopback.xml";
    o.participant_profile = "hhadp_loopback";
  } else if (vendor == "cyclone") {
    o.cyclone_config_uri = "file://" + kDdsDir + "/cyclone-loopback.xml";
  }
  return o;
}

// ---- one distinctive sample per type ------------------------------------------------

inline wire::RunAnnouncement MakeAnnouncement(const std::string& run, std::uint64_t tag) {
  wire::RunAnnouncement m;
  m.run_id = run;
  m.scenario_hash = "sha256:abcdef0123";
  m.scenario_toml = "[train]\nwagons = 120\nname = \"ore \xc3\xa9t\xc3\xa9\"\n";
  m.aggregation_json = R"({"speed_bins":[0,5,10]})";
  m.training_toml = "[learner]\nstepsize = \"harmonic\"\nharmonic_a = 5.0\n";
  m.table_cells = 1'000'003;
  m.coordinator_incarnation = tag;
  m.mode = "async";
  return m;
}

inline wire::WorkRequest MakeWorkRequest(const std::string& run, std::uint64_t tag) {
  wire::WorkRequest m;
  m.run_id = run;
  m.worker_id = "worker-" + std::to_string(tag % 3);
  m.credit = 17;
  m.table_version = tag;
  m.needs_snapshot = tag % 2 == 1;
  return m;
}

inline wire::Lease MakeLease(const std::string& run, std::uint64_t tag) {
  wire::Lease m;
  m.run_id = run;
  m.worker_id = "worker-1";
  m.lease_id = tag;
  m.path_ids = {1, 2, 3, 0xFFFFFFFFFFFFFFFFull, tag};
  m.table_version = 99;
  m.timeout_ms = 1234567890123;
  return m;
}

// Three paths of n, n/4 and 1 observations (the nested sequence of the wire type).
inline wire::ObservationBatch MakeObservations(const std::string& run, std::uint64_t tag,
                                               std::size_t n = 300) {
  wire::ObservationBatch m;
  m.run_id = run;
  m.worker_id = "worker-2";
  m.lease_id = tag;
  m.credit = 3;
  m.table_version = 77;
  for (const std::size_t len : {n, n / 4, std::size_t{1}}) {
    auto& p = m.paths.emplace_back();
    p.path_id = tag * 10 + m.paths.size();
    p.table_version = 41 + m.paths.size();
    p.cells.resize(len);
    p.values.resize(len);
    for (std::size_t i = 0; i < len; ++i) {
      p.cells[i] = i * 2654435761u + tag;
      p.values[i] = -1.5e3 + static_cast<double>(i) * 0.125 + static_cast<double>(tag);
    }
    p.path_objective_N2 = 3.25e7 + static_cast<double>(len);
    p.explored_steps = 12 + static_cast<std::uint32_t>(len);
    p.observation_count = 5 + static_cast<std::uint32_t>(len);
  }
  // The merged fields too (a transport carries them whatever the paths hold).
  for (std::size_t i = 0; i < n / 3 + 1; ++i) {
    m.merged_cells.push_back(i * 40503u + tag);
    m.merged_values.push_back(2.5e9 + static_cast<double>(i) * 0.375);
    m.merged_counts.push_back(1 + static_cast<std::uint32_t>(i % 17));
  }
  return m;
}

// n entries: cells, values and visits of the same length (snapshot or delta).
inline wire::TableChunk MakeChunk(const std::string& run, std::uint64_t tag, std::size_t n = 64,
                                  bool snapshot = true) {
  wire::TableChunk m;
  m.run_id = run;
  m.from_version = snapshot ? 0 : tag - 1;
  m.to_version = tag;
  m.chunk_index = 2;
  m.chunk_count = 7;
  m.snapshot = snapshot;
  m.first_cell = snapshot ? 8192 : 0;
  m.cells.resize(n);
  m.values.resize(n);
  m.visits.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.cells[i] = 3 * i + 1;
    m.values[i] = 1.0 / static_cast<double>(i + 1) + static_cast<double>(tag);
    m.visits[i] = static_cast<std::uint32_t>(i * 5 + tag);
  }
  return m;
}

inline wire::Heartbeat MakeHeartbeat(const std::string& run, std::uint64_t tag) {
  wire::Heartbeat m;
  m.run_id = run;
  m.sender_id = "coordinator";
  m.role = "coordinator";
  m.state = "working";
  m.table_version = 12;
  m.paths_done = tag;
  m.paths_per_s = 812.5;
  m.time_unix_ms = 1'700'000'000'000;
  return m;
}

inline wire::Control MakeControl(const std::string& run, std::uint64_t tag) {
  wire::Control m;
  m.run_id = run;
  m.sequence = tag;
  m.command = "checkpoint";
  return m;
}

// ---- field-by-field comparison ---------------------------------------------------------

inline auto Fields(const wire::RunAnnouncement& m) {
  return std::tie(m.schema_version, m.run_id, m.scenario_hash, m.scenario_toml, m.aggregation_json,
                  m.training_toml, m.table_cells, m.coordinator_incarnation, m.mode);
}
inline auto Fields(const wire::WorkRequest& m) {
  return std::tie(m.schema_version, m.run_id, m.worker_id, m.credit, m.table_version,
                  m.needs_snapshot);
}
inline auto Fields(const wire::Lease& m) {
  return std::tie(m.schema_version, m.run_id, m.worker_id, m.lease_id, m.path_ids, m.table_version,
                  m.timeout_ms);
}
inline auto Fields(const wire::ObservationBatch& m) {
  return std::tie(m.schema_version, m.run_id, m.worker_id, m.lease_id, m.paths, m.credit,
                  m.table_version, m.merged_cells, m.merged_values, m.merged_counts);
}
inline auto Fields(const wire::TableChunk& m) {
  return std::tie(m.schema_version, m.run_id, m.from_version, m.to_version, m.chunk_index,
                  m.chunk_count, m.snapshot, m.first_cell, m.cells, m.values, m.visits);
}
inline auto Fields(const wire::Heartbeat& m) {
  return std::tie(m.schema_version, m.run_id, m.sender_id, m.role, m.state, m.table_version,
                  m.paths_done, m.paths_per_s, m.time_unix_ms);
}
inline auto Fields(const wire::Control& m) {
  return std::tie(m.schema_version, m.run_id, m.sequence, m.command);
}
template <class M>
bool Same(const M& a, const M& b) {
  return Fields(a) == Fields(b);
}

// The field that tells two samples of the same type apart in these tests.
inline std::uint64_t Tag(const wire::RunAnnouncement& m) {
  return m.coordinator_incarnation;
}
inline std::uint64_t Tag(const wire::WorkRequest& m) {
  return m.table_version;
}
inline std::uint64_t Tag(const wire::Lease& m) {
  return m.lease_id;
}
inline std::uint64_t Tag(const wire::ObservationBatch& m) {
  return m.lease_id;
}
inline std::uint64_t Tag(const wire::TableChunk& m) {
  return m.to_version;
}
inline std::uint64_t Tag(const wire::Heartbeat& m) {
  return m.paths_done;
}
inline std::uint64_t Tag(const wire::Control& m) {
  return m.sequence;
}

// ---- polling -------------------------------------------------------------------------

// Takes samples of type M from t until one has tag `tag` (returned) or timeout.
// Samples taken on the way are appended to *seen when given.
template <class M>
std::optional<M> TakeTagged(Transport& t, std::uint64_t tag, std::chrono::milliseconds timeout,
                            std::vector<M>* seen = nullptr) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    t.wait(50ms);
    std::vector<M> got;
    t.take(got);
    std::optional<M> hit;
    for (M& m : got) {
      if (!hit && Tag(m) == tag) hit = m;
      if (seen) seen->push_back(std::move(m));
    }
    if (hit) return hit;
  }
  return std::nullopt;
}

// Publishes `m` on `pub` every 250 ms until a sample with its tag arrives on
// `sub`. Retrying absorbs discovery time (a volatile sample written before the
// reader matched is simply not delivered to it).
template <class M>
std::optional<M> PublishUntilReceived(Transport& pub, Transport& sub, const M& m,
                                      std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    pub.publish(m);
    if (auto got = TakeTagged<M>(sub, Tag(m), 250ms)) return got;
  }
  return std::nullopt;
}

using hhadp::ChildProcess;

}  // namespace hhadp::test
