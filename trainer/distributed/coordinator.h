#pragma once
// The distributed trainer's coordinator: it owns the value table and the visit
// counts, hands out Monte Carlo sample paths to workers as leases, applies their
// post-decision observations with the learner's stepsize rule, and keeps the workers'
// replicas in sync with versioned deltas (docs/DISTRIBUTED.md). How paths are
// scheduled and applied is the mode's (trainer/distributed/path_schedule.h); table sync, the
// checkpoint format and the progress line are their own units.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/fault_injection.h"
#include "common/name_value.h"
#include "common/progress.h"
#include "trainer/distributed/checkpoint.h"
#include "trainer/distributed/lease_book.h"
#include "trainer/distributed/path_schedule.h"
#include "trainer/distributed/table_sync.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/train_config.h"
#include "transport/transport.h"

namespace hhadp {

// sync: bit-reproducible rounds; async: apply results as they come (path_schedule.h).
enum class CoordinatorMode { kSync, kAsync };
inline constexpr EnumNameTable<CoordinatorMode, 2> kCoordinatorModeNames{
    {{CoordinatorMode::kSync, "sync"}, {CoordinatorMode::kAsync, "async"}}};
constexpr const auto& EnumNames(CoordinatorMode) {
  return kCoordinatorModeNames;
}

struct CoordinatorOptions {
  CoordinatorMode mode = CoordinatorMode::kSync;
  std::uint32_t round_paths = 32;    // sync: paths per round
  std::uint64_t max_staleness = 64;  // async: versions (= applied paths) behind
  std::int64_t lease_timeout_ms = 15000;
  std::uint32_t max_lease_paths = 4;  // per grant, whatever credit is asked
  double worker_timeout_s = 6.0;      // no heartbeat for this long: worker lost
  double announce_interval_s = 1.0;
  double checkpoint_every_s = 30.0;
  std::uint64_t checkpoint_every_paths = 0;  // 0: by time only
  double progress_every_s = 2.0;  // plain and JSON progress lines (a live line: 4 per second)
  // > 0: give up (Run() returns, not completed) after this long without a live worker,
  // counted from the start or from the last worker lost. 0: wait for workers forever.
  double no_worker_timeout_s = 0.0;
  // Grant the first lease only once this many workers have joined (all hosts of a
  // multi-host run up, so that each gets work); later losses do not stop the run.
  int min_workers = 0;

  // Tuning, not user options (no flag): the local preset (app/training.cpp) and the
  // benchmarks set them (docs/PERFORMANCE.md).
  double delta_interval_s = 0.02;  // async: how often changed cells are broadcast
                                   // (sooner once max_staleness / 2 versions behind)
  // async: least time between two passes of the main loop. 0: a pass per arriving sample.
  // > 0: the loop sleeps the rest of the period, so the samples that arrived meanwhile
  // are handled in one pass (docs/PERFORMANCE.md, "Coordinator wake-ups").
  double loop_period_s = 0.0;
  double stop_linger_s = 1.0;  // after completion: keep re-sending "stop" this long

  // Wiring, not options (set by the command that runs the coordinator).
  std::string run_id = "hhadp";
  std::string checkpoint_dir;  // empty: no checkpoints
  bool quiet = false;          // no progress line
  // Called in the main loop with the table whenever paths were applied since the last
  // call (async: after each pass; sync: after each round). Returning false ends the run
  // there, completed (the convergence test's --until-converged).
  std::function<bool(const ValueTable&, std::uint64_t paths_applied)> on_applied;
  // Appended to the progress line (the convergence test's status); may be empty.
  std::function<std::string()> status;
  FaultInjection faults;  // tests only (crash_after_paths)

  void Validate() const;  // throws InputError naming the field

  template <class A>
  void Serialize(A* a) {
    a->Visit(Doc(HHADP_NVP(mode), "sync (bit-reproducible) or async"));
    a->Visit(Doc(HHADP_NVP(round_paths), "Sync: paths per round"));
    a->Visit(Doc(HHADP_NVP(max_staleness), "Async: table versions a result may lag"));
    a->Visit(Doc(HHADP_NVP(lease_timeout_ms), "Lease deadline, after which paths are re-issued"));
    a->Visit(Doc(HHADP_NVP(max_lease_paths), "Paths per lease at most, whatever credit is asked"));
    a->Visit(Doc(HHADP_NVP(worker_timeout_s),
                 "A worker unheard for this long is lost; its paths are re-issued"));
    a->Visit(Doc(HHADP_NVP(announce_interval_s), "Period of the run announcement"));
    a->Visit(Doc(HHADP_NVP(checkpoint_every_s), "Checkpoint period"));
    a->Visit(Doc(HHADP_NVP(checkpoint_every_paths), "Checkpoint period in paths (0: by time)"));
    a->Visit(Doc(HHADP_NVP(progress_every_s), "Period of the progress line"));
    a->Visit(Doc(HHADP_NVP(no_worker_timeout_s),
                 "Give up after this long without a live worker (0: wait forever)"));
    a->Visit(Doc(HHADP_NVP(min_workers),
                 "Grant the first lease once this many workers have joined (0: at once)"));
  }
};

// Why a result or a sender was refused (logged by name, counted per reason).
enum class Refusal {
  kNone,
  kUnknownLease,   // path not leased to that worker (late, foreign, forged)
  kDuplicate,      // path already applied
  kStale,          // computed on a table too old (re-queued)
  kBadCell,        // cell index out of range
  kBadValue,       // NaN, infinite or negative value
  kBadLength,      // cells/values lengths differ or absurd size
  kFutureVersion,  // claims a table version the coordinator never had
  kUnknownWorker,  // a new worker id past the number the coordinator tracks
  // Requests, heartbeats and results for a worker id from another participant than the
  // one the id is bound to (Coordinator::WorkerInfo::sender).
  kWrongSender,
};
inline constexpr EnumNameTable<Refusal, 10> kRefusalNames{
    {{Refusal::kNone, "none"},
     {Refusal::kUnknownLease, "unknown_lease"},
     {Refusal::kDuplicate, "duplicate"},
     {Refusal::kStale, "stale"},
     {Refusal::kBadCell, "bad_cell"},
     {Refusal::kBadValue, "bad_value"},
     {Refusal::kBadLength, "bad_length"},
     {Refusal::kFutureVersion, "future_version"},
     {Refusal::kUnknownWorker, "unknown_worker"},
     {Refusal::kWrongSender, "wrong_sender"}}};
constexpr const auto& EnumNames(Refusal) {
  return kRefusalNames;
}

// Counters of what was refused, per reason (never applied); JSON keys: the reasons' names.
class RefusalCounts {
 public:
  std::uint64_t total() const;
  std::uint64_t& count(Refusal why) { return n_[static_cast<std::size_t>(why)]; }
  std::uint64_t operator[](Refusal why) const { return n_[static_cast<std::size_t>(why)]; }

  template <class A>
  void Serialize(A* a) {
    std::uint64_t sum = total();
    a->Visit(MakeNameValue("total", &sum));
    for (const auto& [why, name] : kRefusalNames)
      if (why != Refusal::kNone) a->Visit(MakeNameValue(name.data(), &count(why)));
  }

 private:
  static_assert(InValueOrder(kRefusalNames), "indexed by value");
  std::array<std::uint64_t, kRefusalNames.size()> n_{};
};

struct CoordinatorSummary {
  std::uint64_t paths_applied = 0;
  std::uint64_t observations_applied = 0;
  std::uint64_t leases_granted = 0;
  std::uint64_t paths_reissued = 0;
  RefusalCounts refused;
  TransportStats transport;  // what the transport itself dropped (foreign run, schema)
  std::uint64_t workers_seen = 0;
  std::uint64_t workers_lost = 0;
  std::uint64_t snapshots_sent = 0;
  std::uint64_t snapshot_windows_timed_out = 0;  // windows sent without a full acknowledgement
  std::uint64_t deltas_sent = 0;
  std::uint64_t stops_sent = 0;  // copies of the final "stop" (one per 200 ms of stop_linger_s)
  std::uint64_t checkpoints_written = 0;
  std::uint64_t checkpoint_failures = 0;  // writes that failed (the run went on)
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
  std::map<std::string, std::uint64_t> paths_by_worker;  // applied paths per worker id
  bool completed = false;                                // all iterations applied, or ended_early
  bool ended_early = false;  // on_applied ended the run (converged) before its budget
  bool resumed = false;
  std::string stop_reason;           // why Run() returned before completion (empty: completed)
  bool rival_coordinator = false;    // refused: another coordinator already runs this run id
  std::vector<double> objective_N2;  // per applied path, in apply order (Σ C_t + penalties)

  // Text lines "name  value" of every field but the objective curve.
  std::string Format() const;
  // The fields but the objective curve (coordinator_summary.json; tests read it).
  nlohmann::ordered_json ToJson() const;

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(paths_applied));
    a->Visit(HHADP_NVP(observations_applied));
    a->Visit(HHADP_NVP(leases_granted));
    a->Visit(HHADP_NVP(paths_reissued));
    a->Visit(HHADP_NVP(refused));
    a->Visit(HHADP_NVP(transport));
    a->Visit(HHADP_NVP(workers_seen));
    a->Visit(HHADP_NVP(workers_lost));
    a->Visit(HHADP_NVP(snapshots_sent));
    a->Visit(HHADP_NVP(snapshot_windows_timed_out));
    a->Visit(HHADP_NVP(deltas_sent));
    a->Visit(HHADP_NVP(stops_sent));
    a->Visit(HHADP_NVP(checkpoints_written));
    a->Visit(HHADP_NVP(checkpoint_failures));
    a->Visit(MakeNameValue("table_version", &final_version));
    a->Visit(HHADP_NVP(wall_time_s));
    a->Visit(HHADP_NVP(paths_per_s));
    a->Visit(HHADP_NVP(observations_per_s));
    a->Visit(HHADP_NVP(active_paths_per_s));
    a->Visit(HHADP_NVP(active_observations_per_s));
    a->Visit(HHADP_NVP(mean_staleness));
    a->Visit(HHADP_NVP(max_staleness_seen));
    a->Visit(HHADP_NVP(paths_by_worker));
    a->Visit(HHADP_NVP(completed));
    a->Visit(HHADP_NVP(ended_early));
    a->Visit(HHADP_NVP(resumed));
    a->Visit(HHADP_NVP(stop_reason));
    a->Visit(HHADP_NVP(rival_coordinator));
  }
};

class Coordinator {
 public:
  // `table` must outlive the coordinator; it is the authoritative table.
  Coordinator(const Scenario& scenario, TrainConfig config, ValueTable& table, Transport& transport,
              CoordinatorOptions options);
  ~Coordinator();

  // Loads the checkpoint of options.checkpoint_dir (table, next path, pending paths, the
  // objective so far). Returns false if there is none. Throws InputError for a torn,
  // corrupt or foreign checkpoint (trainer/distributed/checkpoint.h).
  bool Resume();
  // Runs until every iteration is applied, Stop() is called, no worker is left for
  // no_worker_timeout_s, or the crash fault (FaultInjection::crash_after_paths) fires.
  CoordinatorSummary Run();
  void Stop() { stop_.store(true); }  // async-signal-safe

  const LearningProblem& problem() const { return problem_; }

 private:
  struct WorkerInfo {
    // The participant (wire::*::sender) whose sample first named this worker id. Only
    // its requests, heartbeats and results count for the id; under DDS-Security that is
    // the certificate it authenticated with. Rebound when the record is lost (its
    // leases were released) or forgotten.
    std::string sender;
    double last_seen_s = 0.0;
    std::uint64_t table_version = 0;
    bool lost = false;
    bool joined = false;       // asked for a snapshot of this incarnation's table
    std::uint32_t wanted = 0;  // paths asked for and not yet granted
  };
  double Now_s() const;
  std::int64_t NowUnix_ms() const;    // wall clock: only for what people read
  std::int64_t NowSteady_ms() const;  // leases and liveness: monotonic
  bool CrashHookFired() const;
  void Announce();
  // The worker's record, made on first sight and bound to `sender`; null (refused) past
  // kMaxWorkers, or when the id is bound to another live participant.
  WorkerInfo* Seen(const std::string& worker_id, std::uint64_t table_version,
                   const std::string& sender);
  // False when `worker_id` is bound to another participant than `sender`.
  bool FromBoundSender(const std::string& worker_id, const std::string& sender) const;
  void HandleRequests();
  void GrantWanted();
  void HandleHeartbeats();
  void HandleObservations();
  void HandleControl();
  // Another coordinator announcing this run: during our start-up window we refuse to
  // run beside one that was there first; later, a newcomer is only logged (it refuses).
  void HandleAnnouncements();
  Refusal Check(const wire::PathObservations& b) const;
  // What Check and CheckMerged ask of every path: its objective, version and not done.
  Refusal CheckPath(const wire::PathObservations& b) const;
  // A batch of merged observations (wire::ObservationBatch::merged_*), judged and
  // applied as a whole; `culprit`: the path a refusal is for.
  Refusal CheckMerged(const wire::ObservationBatch& batch, std::uint64_t* culprit);
  void AcceptMerged(wire::ObservationBatch& batch);
  // Counts a refusal and logs it, one line per reason per second at most. `worker_id`:
  // the id the sample claims; `participant`: who sent it, when that is the reason.
  void Refuse(Refusal why, const std::string& worker_id, std::uint64_t path,
              const std::string& participant = "");
  void ApplyResult(const std::string& worker_id, const wire::PathObservations& b);
  // A result the path's own lease holder sends that can never pass (e.g. more
  // observations than any path has) would be re-issued forever: after a few such
  // refusals of one path the run stops and says why.
  void CountBadResult(const std::string& worker_id, std::uint64_t path, Refusal why);
  void BroadcastDelta(bool force);
  void SendSnapshot();
  void CheckLiveness();
  void MaybeCheckpoint(bool force);
  CheckpointState CheckpointHeader() const;
  void UpdateProgress(bool final);
  int LiveWorkers() const;
  // Run()'s parts: the progress line, the announcement with the coordinator's heartbeat,
  // one pass of the main loop (false: the run is over), the on_applied callback (false:
  // it ended the run), whether the run is over after a pass that began at
  // `pass_start_s`, the repeated final stop, and the summary's closing figures.
  void StartProgress();
  void AnnounceAndBeat();
  bool Pass();
  bool OfferApplied();
  bool Over(double pass_start_s);
  void LingerStop();
  void FinishSummary();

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
  double last_rival_log_s_ = -1e9;
  bool enough_workers_ = false;  // min_workers have joined (once true, stays true)
  std::atomic<bool> stop_{false};

  LeaseBook book_;
  std::unique_ptr<PathSchedule> schedule_;
  std::uint64_t broadcast_version_ = 0;  // replicas can be at this version by deltas
  double last_delta_s_ = 0.0, last_announce_s_ = -1e9, last_checkpoint_s_ = 0.0,
         last_snapshot_s_ = -1e9, last_worker_s_ = 0.0, last_detail_s_ = -1e9;
  std::uint64_t paths_at_checkpoint_ = 0;
  bool snapshot_requested_ = false;
  std::unique_ptr<PacedSnapshot> snapshot_;  // the snapshot being published, window by window
  std::map<std::string, WorkerInfo> workers_;
  CoordinatorSummary sum_;
  double staleness_sum_ = 0.0;
  double start_s_ = 0.0;
  double first_apply_s_ = -1.0, last_apply_s_ = 0.0;
  std::uint64_t paths_at_first_apply_ = 0, obs_at_first_apply_ = 0;
  std::optional<Progress> progress_;
  std::vector<wire::ObservationBatch> obs_buf_;
  std::vector<wire::WorkRequest> request_buf_;  // from batches, then from the topic
  std::uint64_t paths_offered_ = 0;             // paths_applied at the last on_applied call
  PathResult apply_buf_;
  std::vector<std::uint64_t> path_buf_;  // CheckMerged's scratch
  DirtyCells dirty_;
  std::vector<std::uint64_t> dirty_buf_;
  std::vector<CellEntry> delta_buf_;
  std::size_t max_observations_per_path_ = 0;         // the horizon's, with the terminal ones
  std::map<std::uint64_t, int> bad_results_of_path_;  // from the path's own lease holder
  struct RefusalLogState {
    double last_s = -1e9;
    std::uint64_t unlogged = 0;
  };
  std::array<RefusalLogState, kRefusalNames.size()> refusal_log_{};
  double last_control_checkpoint_s_ = -1e9;
};

}  // namespace hhadp
