#pragma once
// A sample-path worker: finds a coordinator by discovery (optionally by run id),
// rebuilds the learning problem from the run announcement, keeps a replica of the
// value table by versioned deltas or snapshots, asks for work with a credit, and
// returns the post-decision observations of every leased path.
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/fault_injection.h"
#include "common/name_value.h"
#include "trainer/distributed/table_sync.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/train_config.h"
#include "transport/transport.h"

namespace hhadp {

struct WorkerOptions {
  std::string worker_id;     // unique per process (default: host-pid)
  std::uint32_t credit = 2;  // paths asked for at a time (at least, with credit_s)
  // > 0: hold as many paths as take this long to simulate (by this worker's mean so
  // far), at least `credit`, asking for what is lacking: cheap paths come in leases
  // large enough to cover the round trip to the coordinator. 0: ask for `credit`.
  double credit_s = 0.0;
  double heartbeat_s = 1.0;
  double request_interval_s = 0.25;  // re-ask for work this often when idle
  double coordinator_timeout_s = 0;  // > 0: exit if no coordinator for this long

  // Tuning, not user options (no flag): the benchmarks and tests set them
  // (docs/PERFORMANCE.md).
  // Async runs: apply each path's own observations to the replica right after the path
  // (the learner's ApplyObservations), so this worker's consecutive paths see each other
  // as in serial training. Coordinator deltas still overwrite the cells they carry, and
  // results stay tagged with the coordinator version the replica was last synced to.
  // Ignored in sync mode (every path of a round must see the round's table).
  bool local_apply = true;
  // Async runs: send a lease's observations merged per cell (each cell once, with how
  // many observations it had and their mean) instead of path by path. Paths that repeat
  // their predecessors' cells send a fraction of the bytes, and the coordinator applies
  // a fraction of the updates. Ignored in sync mode.
  bool merge_observations = true;
  // Results of one lease go out together, at most this many paths per sample (1: each
  // path at once). Fewer samples mean fewer wake-ups of the coordinator's core.
  std::uint32_t batch_paths = 64;

  // Wiring, not options.
  std::string run_id;  // empty: join the first run announced
  bool quiet = false;
  FaultInjection faults;  // tests only (hang_after_leases, late_results_of_lease)

  void Validate() const;

  template <class A>
  void Serialize(A* a) {
    a->Visit(Doc(HHADP_NVP(worker_id), "Unique id (default host-pid)"));
    a->Visit(Doc(HHADP_NVP(credit), "Paths asked for at a time (the least, with credit_s)"));
    a->Visit(Doc(HHADP_NVP(credit_s),
                 "> 0: hold as many paths as take this long to simulate, at least credit"));
    a->Visit(Doc(HHADP_NVP(heartbeat_s), "Heartbeat period"));
    a->Visit(Doc(HHADP_NVP(request_interval_s), "Re-ask for work this often when idle"));
    a->Visit(Doc(HHADP_NVP(coordinator_timeout_s),
                 "Exit if no coordinator is heard for this long (0: wait forever)"));
  }
};

struct WorkerSummary {
  std::uint64_t paths_done = 0;
  std::uint64_t observations_sent = 0;
  std::uint64_t merged_cells_sent = 0;  // (cell, count, mean) entries of merged batches
  std::uint64_t batches_sent = 0;       // ObservationBatch samples (one or more paths each)
  std::uint64_t leases_received = 0;
  std::uint64_t deltas_applied = 0;
  std::uint64_t paths_applied_locally = 0;  // own paths applied to the replica (local_apply)
  std::uint64_t snapshots_applied = 0;
  std::uint64_t reconnects = 0;  // coordinator incarnations seen after the first
  // Announcements, leases, table chunks and control messages from another participant
  // than the coordinator joined (wire::*::sender), ignored.
  std::uint64_t foreign_samples = 0;
  double wall_time_s = 0.0;
  // Where this process's time goes (CPU time of the worker's own thread, not of the DDS
  // threads): simulating sample paths, applying own paths to the replica, and the rest.
  // The first two are estimated from one path in 16: reading a thread's
  // CPU clock is a system call (docs/PERFORMANCE.md "2 workers against serial").
  double simulate_cpu_s = 0.0;
  double local_apply_cpu_s = 0.0;
  double thread_cpu_s = 0.0;
  // The decision memo of the run joined last (trainer/learning/decision_memo.h).
  std::uint64_t decision_memo_lookups = 0;
  std::uint64_t decision_memo_hits = 0;
  std::uint64_t decision_memo_bytes = 0;
  bool stopped_by_coordinator = false;

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(paths_done));
    a->Visit(HHADP_NVP(observations_sent));
    a->Visit(HHADP_NVP(merged_cells_sent));
    a->Visit(HHADP_NVP(batches_sent));
    a->Visit(HHADP_NVP(leases_received));
    a->Visit(HHADP_NVP(deltas_applied));
    a->Visit(HHADP_NVP(paths_applied_locally));
    a->Visit(HHADP_NVP(snapshots_applied));
    a->Visit(HHADP_NVP(reconnects));
    a->Visit(HHADP_NVP(foreign_samples));
    a->Visit(HHADP_NVP(wall_time_s));
    a->Visit(HHADP_NVP(simulate_cpu_s));
    a->Visit(HHADP_NVP(local_apply_cpu_s));
    a->Visit(HHADP_NVP(thread_cpu_s));
    a->Visit(HHADP_NVP(decision_memo_lookups));
    a->Visit(HHADP_NVP(decision_memo_hits));
    a->Visit(HHADP_NVP(decision_memo_bytes));
    a->Visit(HHADP_NVP(stopped_by_coordinator));
  }
};

// The problem a run announcement describes, as a worker rebuilds it from the
// announcement's scenario and training TOML.
struct AnnouncedProblem {
  Scenario scenario;
  TrainConfig config;
  std::unique_ptr<LearningProblem> problem;
  std::uint64_t cells = 0;  // addressable cells of the run's table
};
// What a worker does on joining a run: parses the scenario and training TOML and checks
// them against the announced scenario hash, table size, aggregation and mode. Throws
// InputError on the first mismatch or bad value.
AnnouncedProblem DecodeAnnouncement(const wire::RunAnnouncement& a);

class Worker {
 public:
  Worker(Transport& transport, WorkerOptions options);
  ~Worker();
  WorkerSummary Run();
  void Stop() { stop_.store(true); }  // async-signal-safe

 private:
  struct JoinedRun;
  double Now_s() const;
  std::uint32_t Credit() const;  // paths to hold now (WorkerOptions::credit, credit_s)
  std::uint32_t Wanted() const;  // the credit of a request now: 0 when the queue holds enough
  void Join(const wire::RunAnnouncement& a);
  void HandleAnnouncements();
  // True for a sample of the coordinator joined (and notes it alive); counts the others.
  bool FromCoordinator(const std::string& sender);
  void HandleChunks();
  void ApplyUpdate(TableUpdate& update);
  void HandleLeases();
  // FaultInjection::late_results_of_lease: sends the held results once `lease` (to any
  // worker) holds one of their paths.
  void SendLateResults(const wire::Lease& lease);
  void HandleControl();
  void RequestWork(bool force);
  void Heartbeat();
  bool SimulateOne();
  void FlushResults(bool force);

  Transport& transport_;
  WorkerOptions opt_;
  std::atomic<bool> stop_{false};
  std::unique_ptr<JoinedRun> run_;  // the joined run (problem, replica)
  WorkerSummary sum_;
  double last_request_s_ = -1e9, last_heartbeat_s_ = -1e9, last_coordinator_s_ = 0;
  double paths_rate_start_s_ = 0;
  std::uint64_t refused_incarnation_ = 0;  // last announcement not joined (logged once)
  // Thread CPU of the sampled paths (WorkerSummary::simulate_cpu_s).
  std::uint64_t sampled_paths_ = 0;
  double sampled_simulate_cpu_s_ = 0.0, sampled_apply_cpu_s_ = 0.0;
  double first_path_cpu_s_ = 0.0;  // the credit's estimate until a sample exists
};

}  // namespace hhadp
