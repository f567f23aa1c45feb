#pragma once
// Vendor-neutral messages of the distributed trainer. The wire format itself is
// defined once in idl/hhadp.idl; each transport converts these plain structs to
// and from its generated types. Units are in the field names.
//
// `sender` (every message) is not part of the wire format: the receiving transport
// sets it to the publishing participant's GUID (32 hex digits; "" when the vendor no
// longer knows the writer). Under DDS-Security the authentication handshake binds that
// GUID to the participant's certificate, so the coordinator and the workers bind who
// they talk to by it (docs/DISTRIBUTED.md, "Threat model"). Ignored on publish.
#include <cstdint>
#include <string>
#include <vector>

namespace hhadp::wire {

// 2: ObservationBatch carries several paths (PathObservations) instead of one.
// 3: Lease carries a timeout relative to its receipt instead of a wall-clock deadline.
// 4: ObservationBatch may carry its paths' observations merged per cell.
inline constexpr std::uint32_t kSchemaVersion = 4;

// Coordinator -> all (transient-local): what this run is.
struct RunAnnouncement {
  std::uint32_t schema_version = kSchemaVersion;
  std::string run_id;
  std::string scenario_hash;
  std::string scenario_toml;     // the resolved scenario, so a worker needs no file
  std::string aggregation_json;  // how post-decision states map to table cells
  std::string training_toml;     // resolved training file: aggregation, learner, table, problem
  std::uint64_t table_cells = 0;
  std::uint64_t coordinator_incarnation = 0;  // bumps on every (re)start of the coordinator
  std::string mode;                           // "sync" or "async"
  std::string sender;  // set on receipt by the transport: the publishing participant; not sent
};

// Worker -> coordinator: "I can take `credit` more sample paths".
struct WorkRequest {
  std::uint32_t schema_version = kSchemaVersion;
  std::string run_id;
  std::string worker_id;  // key
  std::uint32_t credit = 0;
  std::uint64_t table_version = 0;  // version of the worker's replica
  bool needs_snapshot = false;      // replica is empty or missed a delta: send a snapshot
  std::string sender;  // set on receipt by the transport: the publishing participant; not sent
};

// Coordinator -> one worker (addressed by worker_id): sample paths to simulate.
struct Lease {
  std::uint32_t schema_version = kSchemaVersion;
  std::string run_id;
  std::string worker_id;  // key: only this worker acts on it
  std::uint64_t lease_id = 0;
  std::vector<std::uint64_t> path_ids;  // Monte Carlo sample-path ids (seed streams)
  std::uint64_t table_version = 0;      // table version the paths must be simulated on
  // The coordinator re-issues the paths this long after granting them; the worker drops
  // the lease this long after receiving it. A duration, not a time of day: hosts' clocks
  // need not agree.
  std::int64_t timeout_ms = 0;
  std::string sender;  // set on receipt by the transport: the publishing participant; not sent
};

// The post-decision observations of one sample path, in path order.
struct PathObservations {
  std::uint64_t path_id = 0;
  std::uint64_t table_version = 0;   // table version the path was computed on
  std::vector<std::uint64_t> cells;  // table cell of each observation (in path order)
  std::vector<double> values;        // observed value v̂ for that cell (N²)
  double path_objective_N2 = 0.0;    // Σ C_t (plus penalties) along the path
  std::uint32_t explored_steps = 0;
  // In a merged batch (ObservationBatch::merged_* not empty) cells and values are
  // empty and this is how many observations the path had; otherwise 0 or cells.size().
  std::uint32_t observation_count = 0;
  friend bool operator==(const PathObservations&, const PathObservations&) = default;
};

// Worker -> coordinator: the results of one or more sample paths of one lease, in the
// order they were simulated. One sample per lease rather than one per path: every
// datagram costs the receiver a thread wake-up (docs/PERFORMANCE.md "Packets per path").
struct ObservationBatch {
  std::uint32_t schema_version = kSchemaVersion;
  std::string run_id;
  std::string worker_id;
  std::uint64_t lease_id = 0;
  std::vector<PathObservations> paths;
  // > 0: the worker also asks for this many more paths, as WorkRequest does (the request
  // rides on the result: one packet fewer per lease). table_version is then its replica's.
  std::uint32_t credit = 0;
  std::uint64_t table_version = 0;
  // Async runs: the observations of all `paths` merged per cell, in order of first
  // visit: each cell once, how many observations it had and their mean value (N²). The
  // coordinator applies a cell as that many observations of the mean, one after the
  // other, and accepts or refuses the batch as a whole. Empty: per-path observations.
  std::vector<std::uint64_t> merged_cells;
  std::vector<double> merged_values;
  std::vector<std::uint32_t> merged_counts;
  std::string sender;  // set on receipt by the transport: the publishing participant; not sent
};

// Coordinator -> workers: part of a table. A delta holds the cells changed
// between from_version and to_version; a snapshot (snapshot = true, from_version = 0)
// holds every visited cell at to_version. Both are split into chunk_count samples.
struct TableChunk {
  std::uint32_t schema_version = kSchemaVersion;
  std::string run_id;
  std::uint64_t from_version = 0;
  std::uint64_t to_version = 0;
  std::uint32_t chunk_index = 0;
  std::uint32_t chunk_count = 0;
  bool snapshot = false;
  std::uint64_t first_cell = 0;       // snapshot only
  std::vector<std::uint64_t> cells;   // cell of each entry (same length as values)
  std::vector<double> values;         // V̄(cell), N²
  std::vector<std::uint32_t> visits;  // n'(cell): workers need it for exploration κ/n'
  std::string sender;  // set on receipt by the transport: the publishing participant; not sent
};

// Everyone -> everyone (keep-last): liveness and progress.
struct Heartbeat {
  std::uint32_t schema_version = kSchemaVersion;
  std::string run_id;
  std::string sender_id;  // key
  std::string role;       // "coordinator" or "worker"
  std::string state;      // "idle", "working", "stopping", ...
  std::uint64_t table_version = 0;
  std::uint64_t paths_done = 0;
  double paths_per_s = 0.0;
  std::int64_t time_unix_ms = 0;
  std::string sender;  // set on receipt by the transport: the publishing participant; not sent
};

// Coordinator (or an operator tool) -> all.
struct Control {
  std::uint32_t schema_version = kSchemaVersion;
  std::string run_id;
  std::uint64_t sequence = 0;
  std::string command;  // "stop", "checkpoint"
  std::string sender;   // set on receipt by the transport: the publishing participant; not sent
};

}  // namespace hhadp::wire
