#pragma once
// The distributed trainer's coordinator (issue: distributed trainer). It owns the
// value table and the visit counts, hands out Monte Carlo sample paths to workers
// as leases, applies their post-decision observations with the learner's stepsize
// rule, and keeps the workers' replicas in sync with versioned deltas.
//
// sync mode: rounds of `round_paths` paths; every path of round r is simulated on
// the table as it was after round r−1 and the results are applied in path-id order,
// so the final table is bit-identical whatever the number of workers.
// async mode: results are applied as they arrive if computed on a table at most
// `max_staleness` versions old; older results are refused and their paths re-queued.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "trainer/learner.h"
#include "trainer/lease_book.h"
#include "trainer/train_config.h"
#include "transport/transport.h"

namespace hhadp {

struct CoordinatorOptions {
  std::string run_id = "hhadp";
  std::string mode = "sync";         // "sync" or "async"
  std::uint32_t round_paths = 32;    // sync: paths per round
  std::uint64_t max_staleness = 64;  // async: versions (= applied paths) behind
  std::int64_t lease_timeout_ms = 15000;
  std::uint32_t max_lease_paths = 4;  // per grant, whatever credit is asked
  double worker_timeout_s = 6.0;      // no heartbeat for this long: worker lost
  double delta_interval_s = 0.02;     // async: how often changed cells are broadcast
  // async: least time between two passes of the main loop. 0: a pass per arriving sample
  // (every sample wakes the loop). > 0: the loop sleeps the rest of the period, so the
  // samples that arrived meanwhile are handled in one pass and the transport's receive
  // threads do not wake it one by one (docs/PERFORMANCE.md, "Coordinator wake-ups").
  double loop_period_s = 0.0;
  double announce_interval_s = 1.0;
  std::string checkpoint_dir;  // empty: no checkpoints
  double checkpoint_every_s = 30.0;
  std::uint64_t checkpoint_every_paths = 0;  // 0: by time only
  double progress_every_s = 2.0;    // plain and JSON progress lines (a live line: 4 per second)
  std::string log_format = "text";  // "text" (live line on a terminal, else plain) or "json"
  std::string log_level = "info";   // trace|debug|info|warn|error; progress is info
  double stop_linger_s = 1.0;       // after completion: keep re-sending "stop" this long
  bool quiet = false;
  // Called in the main loop with the table whenever paths were applied since the last
  // call (async: after each pass; sync: after each round), e.g. LegalTableKeeper::Offer.
  std::function<void(const ValueTable&, std::uint64_t paths_applied)> on_applied;
  // Test hook: stop (as if killed) after this many applied paths; 0 = never.
  std::uint64_t crash_after_paths = 0;
  void Validate() const;  // throws InputError naming the field
};

// Counters of what was refused, per reason (never applied, never fatal).
struct RefusalCounts {
  std::uint64_t unknown_lease = 0;   // path not leased to that worker (late, foreign, forged)
  std::uint64_t duplicate = 0;       // path already applied
  std::uint64_t stale = 0;           // computed on a table too old (re-queued)
  std::uint64_t bad_cell = 0;        // cell index out of range
  std::uint64_t bad_value = 0;       // NaN, infinite or negative value
  std::uint64_t bad_length = 0;      // cells/values lengths differ or absurd size
  std::uint64_t future_version = 0;  // claims a table version the coordinator never had
  std::uint64_t total() const;
};

struct CoordinatorSummary {
  std::uint64_t paths_applied = 0;
  std::uint64_t observations_applied = 0;
  std::uint64_t leases_granted = 0;
  std::uint64_t paths_reissued = 0;
  RefusalCounts refused;
  std::uint64_t workers_seen = 0;
  std::uint64_t workers_lost = 0;
  std::uint64_t snapshots_sent = 0;
  std::uint64_t snapshot_windows_timed_out = 0;  // windows sent without a full acknowledgement
  std::uint64_t deltas_sent = 0;
  std::uint64_t checkpoints_written = 0;
  std::uint64_t final_version = 0;
  double wall_time_s = 0.0;
  double paths_per_s = 0.0;
  double observations_per_s = 0.0;
  // Between the first and the last applied path: without discovery and start-up,
  // the figure the benchmarks report.
  double active_paths_per_s = 0.0;
  double active_observations_per_s = 0.0;
  double mean_staleness = 0.0;
  std::uint64_t max_staleness_seen = 0;
  bool completed = false;  // all iterations applied
  bool resumed = false;
  std::vector<double> objective_N2;  // per applied path, in apply order (Σ C_t + penalties)
  TransportStats transport;          // what the transport itself dropped (foreign run, schema)
  std::map<std::string, std::uint64_t> paths_by_worker;  // applied paths per worker id
  std::string Format() const;
  // The machine-readable form written to OUT/coordinator_summary.json (tests read it).
  nlohmann::json ToJson() const;
};

// Entries per TableChunk sample: 2000 × (8 + 8 + 4) B ≈ 40 KB, well under 64 KB.
inline constexpr std::size_t kTableChunkEntries = 2000;

// Publishes `entries` as the TableChunk samples of one delta (from_version → to_version)
// or one snapshot (snapshot = true, from_version = 0). The coordinator's only chunk
// publisher; the table-sync benchmark uses it too.
void PublishTableChunks(Transport& transport, const std::string& run_id,
                        const std::vector<CellEntry>& entries, bool snapshot,
                        std::uint64_t from_version, std::uint64_t to_version);

// One log line on stderr from the distributed trainer. format "text": "[source] message";
// "json": one object {"time","level","source","event","msg", ...fields}. Lines below
// `min_level` (trace < debug < info < warn < error) are dropped.
void DistributedLog(const std::string& format, const std::string& min_level,
                    const std::string& level, const std::string& source, const std::string& event,
                    const std::string& message, const nlohmann::json* fields = nullptr);
bool LogLevelEnabled(const std::string& min_level, const std::string& level);

// One snapshot published in windows of `window_chunks` TableChunk samples. The next
// window goes out when the transport reports every chunk published so far acknowledged
// (Transport::table_chunks_acknowledged), or after `window_timeout_s` without that (a
// stopped or vanished reader must not hold the snapshot forever). The chunk topic is
// KEEP_LAST 512, so a window of at most half of it never overwrites a chunk a reader
// still lacks, whatever the table size. Poll() never blocks: the coordinator keeps
// applying results and publishing deltas between windows.
class PacedSnapshot {
 public:
  static constexpr std::uint32_t kDefaultWindowChunks = 256;
  PacedSnapshot(std::vector<CellEntry> entries, std::uint64_t version,
                std::uint32_t window_chunks = kDefaultWindowChunks, double window_timeout_s = 0.5);
  // Publishes the next window if the previous one is acknowledged (or timed out).
  // Returns true once every chunk is published.
  bool Poll(Transport& transport, const std::string& run_id, double now_s);
  bool done() const { return next_chunk_ >= chunk_count_; }
  std::uint32_t chunk_count() const { return chunk_count_; }
  std::uint64_t windows() const { return windows_; }
  std::uint64_t windows_timed_out() const { return windows_timed_out_; }

 private:
  std::vector<CellEntry> entries_;
  std::uint64_t version_ = 0;
  std::uint32_t window_ = kDefaultWindowChunks;
  double timeout_s_ = 0.5;
  std::uint32_t chunk_count_ = 0, next_chunk_ = 0;
  double window_sent_s_ = 0.0;
  std::uint64_t windows_ = 0, windows_timed_out_ = 0;
  wire::TableChunk chunk_;  // reused
};

class Coordinator {
 public:
  // `table` must outlive the coordinator; it is the authoritative table.
  Coordinator(const Scenario& scenario, TrainConfig config, ValueTable& table, Transport& transport,
              CoordinatorOptions options);
  ~Coordinator();

  // Loads a checkpoint from options.checkpoint_dir (table, next path, pending paths).
  // Returns false if there is none. Throws InputError if it belongs to another run.
  bool Resume();
  // Runs until every iteration is applied, Stop() is called, or the crash hook fires.
  CoordinatorSummary Run();
  void Stop() { stop_.store(true); }  // async-signal-safe

  const LearningProblem& problem() const { return problem_; }

 private:
  struct WorkerInfo {
    double last_seen_s = 0.0;
    std::uint64_t table_version = 0;
    bool lost = false;
    bool joined = false;  // asked for a snapshot of this incarnation's table
  };
  double Now_s() const;
  std::int64_t NowUnix_ms() const;
  void Announce();
  void HandleRequests();
  void HandleHeartbeats();
  void HandleObservations();
  void HandleControl();
  bool Validate(const wire::PathObservations& b);
  void ApplyResult(const std::string& worker_id, const wire::PathObservations& b);
  void FinishRoundIfComplete();
  void StartRound();
  // Splits entries into TableChunk samples (delta from from_version, or snapshot).
  void PublishChunks(const std::vector<CellEntry>& entries, bool snapshot,
                     std::uint64_t from_version);
  void BroadcastDelta(bool force);
  void SendSnapshot();
  void CheckLiveness();
  void MaybeCheckpoint(bool force);
  void WriteCheckpoint();
  void Progress(bool final);

  Scenario scenario_;
  TrainConfig config_;
  LearningProblem problem_;
  ValueTable& table_;
  Transport& transport_;
  CoordinatorOptions opt_;
  std::string scenario_toml_;
  std::string config_toml_;  // sent to workers
  std::string config_json_;  // recorded in checkpoints
  std::uint64_t incarnation_ = 0;
  std::atomic<bool> stop_{false};

  LeaseBook book_;
  std::uint64_t end_path_ = 0;   // first_path_id + iterations
  std::uint64_t next_path_ = 0;  // next path id not yet enqueued
  // sync: the round being computed and its buffered results.
  std::uint64_t round_first_ = 0, round_end_ = 0;
  std::uint64_t round_version_ = 0;
  std::uint64_t sync_applied_through_ = 0;  // sync: first path id not in the table
  struct RoundResult {
    std::string worker_id;
    wire::PathObservations path;
  };
  std::map<std::uint64_t, RoundResult> round_results_;
  std::uint64_t broadcast_version_ = 0;  // replicas can be at this version by deltas
  double last_delta_s_ = 0.0, last_announce_s_ = -1e9, last_checkpoint_s_ = 0.0,
         last_progress_s_ = 0.0, last_snapshot_s_ = -1e9;
  std::uint64_t paths_at_checkpoint_ = 0;
  bool snapshot_requested_ = false;
  std::unique_ptr<PacedSnapshot> snapshot_;  // the snapshot being published, window by window
  std::map<std::string, WorkerInfo> workers_;
  CoordinatorSummary sum_;
  double staleness_sum_ = 0.0;
  double start_s_ = 0.0;
  double first_apply_s_ = -1.0, last_apply_s_ = 0.0;
  std::uint64_t paths_at_first_apply_ = 0, obs_at_first_apply_ = 0;
  double moving_sum_ = 0.0;
  std::uint64_t paths_at_progress_ = 0, obs_at_progress_ = 0;
  double rate_paths_ = 0.0, rate_obs_ = 0.0;  // over the last progress interval
  std::size_t live_width_ = 0;                // characters of the last live line
  int live_ = -1;                             // -1: not decided, 0: plain lines, 1: live line
  std::vector<wire::ObservationBatch> obs_buf_;
  std::vector<wire::WorkRequest> request_buf_;
  std::uint64_t paths_offered_ =
      0;  // paths_applied at the last on_applied call  // from batches, then from the topic
  PathResult apply_buf_;
  std::vector<std::uint64_t> dirty_;       // cells applied since the last delta
  std::vector<std::uint64_t> dirty_mark_;  // bit per cell in dirty_ (empty: dirty_ repeats)
  std::vector<CellEntry> delta_buf_;
};

}  // namespace hhadp
