#include "worker/worker.h"

#include <unistd.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <iostream>
#include <thread>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/progress.h"
#include "common/scenario.h"
#include "trainer/distributed/table_sync.h"
#include "trainer/learning/decision_memo.h"
#include "trainer/learning/learning_problem.h"

namespace hhadp {

void WorkerOptions::Validate() const {
  if (worker_id.empty()) throw InputError("worker.worker_id: must not be empty");
  if (credit < 1 || credit > 1024)
    throw InputError(fmt::format("worker.credit = {}: must be between 1 and 1024", credit));
  if (!(credit_s >= 0 && credit_s <= 10))
    throw InputError(fmt::format("worker.credit_s = {}: must be in [0, 10]", credit_s));
  if (batch_paths < 1 || batch_paths > 1024)
    throw InputError(
        fmt::format("worker.batch_paths = {}: must be between 1 and 1024", batch_paths));
  if (!(request_interval_s > 0))
    throw InputError(
        fmt::format("worker.request_interval_s = {}: must be > 0", request_interval_s));
  if (!(coordinator_timeout_s >= 0))
    throw InputError(
        fmt::format("worker.coordinator_timeout_s = {}: must be >= 0", coordinator_timeout_s));
  if (!(heartbeat_s > 0))
    throw InputError(fmt::format("worker.heartbeat_s = {}: must be > 0", heartbeat_s));
}

namespace {

// Leased paths not yet simulated, each lease held once with where it is up to. A
// lease's deadline is counted on this host's monotonic clock from its receipt.
class WorkQueue {
 public:
  struct Item {
    std::uint64_t lease_id = 0;
    std::uint64_t table_version = 0;
    double deadline_s = 0.0;
    std::uint64_t path = 0;
  };
  void Add(wire::Lease&& l, double now_s) {
    if (l.path_ids.empty()) return;
    paths_ += l.path_ids.size();
    leases_.push_back(
        {{l.lease_id, l.table_version, now_s + 1e-3 * static_cast<double>(l.timeout_ms), 0},
         std::move(l.path_ids),
         0});
  }
  bool empty() const { return paths_ == 0; }
  std::size_t size() const { return paths_; }  // paths
  Item front() const {
    Item i = leases_.front().head;
    i.path = leases_.front().paths[leases_.front().next];
    return i;
  }
  void pop_front() {
    --paths_;
    if (++leases_.front().next == leases_.front().paths.size()) leases_.pop_front();
  }
  std::uint64_t back_lease_id() const { return leases_.back().head.lease_id; }

 private:
  struct Held {
    Item head;
    std::vector<std::uint64_t> paths;
    std::size_t next = 0;
  };
  std::deque<Held> leases_;
  std::size_t paths_ = 0;
};

// Observations of one batch merged per cell, in order of first visit. Consecutive paths
// mostly visit the same cells in the same order, so a path's i-th cell is looked for
// first where the previous path's i-th observation went, and only then in the index.
class CellMerger {
 public:
  void Add(const std::vector<Observation>& obs) {
    if (hint_.size() < obs.size()) hint_.resize(obs.size(), 0);
    for (std::size_t i = 0; i < obs.size(); ++i) {
      std::uint32_t j = hint_[i];
      if (j >= cells_.size() || cells_[j] != obs[i].cell) {
        const auto [it, added] =
            index_.try_emplace(obs[i].cell, static_cast<std::uint32_t>(cells_.size()));
        j = it->second;
        if (added) {
          cells_.push_back(obs[i].cell);
          sums_.push_back(0.0);
          counts_.push_back(0);
        }
        hint_[i] = j;
      }
      sums_[j] += obs[i].value_N2;
      ++counts_[j];
    }
  }
  std::size_t cells() const { return cells_.size(); }
  // Moves the merged cells into `b` (cells, mean values, counts) and starts afresh.
  void TakeInto(wire::ObservationBatch& b) {
    b.merged_cells.assign(cells_.begin(), cells_.end());
    b.merged_values.resize(cells_.size());
    for (std::size_t j = 0; j < cells_.size(); ++j)
      b.merged_values[j] = sums_[j] / static_cast<double>(counts_[j]);
    b.merged_counts.assign(counts_.begin(), counts_.end());
    cells_.clear();
    sums_.clear();
    counts_.clear();
    index_.clear();
  }

 private:
  std::vector<std::uint64_t> cells_;
  std::vector<double> sums_;
  std::vector<std::uint32_t> counts_;
  std::unordered_map<std::uint64_t, std::uint32_t> index_;  // cell -> its entry
  std::vector<std::uint32_t> hint_;  // observation position -> entry of the last path's
};

}  // namespace

// Everything that belongs to one coordinator incarnation.
struct Worker::JoinedRun {
  std::string run_id;
  std::uint64_t incarnation = 0;
  // The participant that announced this incarnation (wire::*::sender): leases, table
  // chunks and control count only from it. Under DDS-Security that is the certificate
  // it authenticated with.
  std::string coordinator;
  double coordinator_heard_s = 0.0;  // last sample from it
  std::string mode;
  Scenario scenario;
  TrainConfig config;
  std::unique_ptr<LearningProblem> problem;
  std::unique_ptr<DecisionMemo> memo;  // of `problem` (declared after it: destroyed first)
  std::unique_ptr<ValueTable> replica;
  // Coordinator table version the replica was last synced to (delta or snapshot). Local
  // applications (WorkerOptions::local_apply) do not change it.
  std::uint64_t version = 0;
  bool have_table = false;   // holds a snapshot or started at version 0
  ChunkAssembler assembler;  // chunks of the deltas and snapshots being put together
  // Whole deltas that start past the replica, kept (by from version) while a snapshot is
  // awaited: a large snapshot goes out in windows with deltas between them, and those
  // deltas continue from the snapshot's version.
  std::map<std::uint64_t, std::pair<std::uint64_t, std::vector<wire::TableChunk>>> ahead;
  WorkQueue work;
  wire::ObservationBatch results;  // simulated paths of one lease not yet published
  CellMerger merged;               // their observations, when merged (merge_observations)
  bool merge = false;              // async run and merge_observations
  bool awaiting_lease = false;     // a request was sent and no lease has come since
  // FaultInjection::late_results_of_lease: that lease's id (0: none), and its results.
  std::uint64_t late_lease_id = 0;
  std::vector<wire::ObservationBatch> late;
};

Worker::Worker(Transport& transport, WorkerOptions options)
    : transport_(transport), opt_(std::move(options)) {
  opt_.Validate();
}

Worker::~Worker() = default;

namespace {
double ThreadCpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

double Worker::Now_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

AnnouncedProblem DecodeAnnouncement(const wire::RunAnnouncement& a) {
  AnnouncedProblem p;
  p.scenario = ParseScenario(a.scenario_toml, "run announcement");
  if (p.scenario.hash != a.scenario_hash)
    throw InputError("run announcement: scenario hash does not match its scenario text");
  p.config = ParseTrainConfig(a.training_toml, "run announcement", p.scenario);
  p.problem = std::make_unique<LearningProblem>(p.scenario, p.config);
  // The table the coordinator owns must be the one this worker's problem addresses.
  p.cells = TableCells(*p.problem, p.config.learner.algorithm);
  if (a.table_cells != p.cells)
    throw InputError(
        fmt::format("run announcement: table of {} cells, this worker's problem has {}",
                    a.table_cells, p.cells));
  if (a.aggregation_json != p.problem->aggregation().Describe(p.scenario).dump())
    throw InputError("run announcement: aggregation differs from this worker's for the scenario");
  if (a.mode != "sync" && a.mode != "async")
    throw InputError(fmt::format("run announcement: mode '{}' is not sync or async", a.mode));
  return p;
}

void Worker::Join(const wire::RunAnnouncement& a) {
  AnnouncedProblem p = DecodeAnnouncement(a);
  auto r = std::make_unique<JoinedRun>();
  r->run_id = a.run_id;
  r->incarnation = a.coordinator_incarnation;
  r->coordinator = a.sender;
  r->coordinator_heard_s = Now_s();
  r->mode = a.mode;
  r->merge = opt_.merge_observations && a.mode == "async";
  r->scenario = std::move(p.scenario);
  r->config = std::move(p.config);
  r->problem = std::move(p.problem);
  r->memo = std::make_unique<DecisionMemo>(*r->problem, r->config.learner.decision_memo_bytes());
  r->replica = std::make_unique<ValueTable>(p.cells, r->config.table);
  if (run_) ++sum_.reconnects;
  run_ = std::move(r);
  if (!opt_.quiet)
    logging::Event(
        "info", "worker " + opt_.worker_id, "joined",
        fmt::format("joined run {} ({} cells, {} mode)", run_->run_id, a.table_cells, run_->mode),
        {{"worker_id", opt_.worker_id},
         {"run_id", run_->run_id},
         {"table_cells", a.table_cells},
         {"mode", run_->mode}});
  RequestWork(true);
}

bool Worker::FromCoordinator(const std::string& sender) {
  if (run_ && sender == run_->coordinator) {
    run_->coordinator_heard_s = Now_s();
    return true;
  }
  ++sum_.foreign_samples;
  return false;
}

void Worker::HandleAnnouncements() {
  // A coordinator announces every second and sends leases, chunks and heartbeats in
  // between; one not heard from for this long has gone, and another participant's
  // announcement (a restarted coordinator) may be joined.
  constexpr double kCoordinatorGoneAfter_s = 3.0;
  std::vector<wire::RunAnnouncement> anns;
  transport_.take(anns);
  for (const auto& a : anns) {
    if (!opt_.run_id.empty() && a.run_id != opt_.run_id) continue;
    if (run_ && a.sender != run_->coordinator &&
        Now_s() - run_->coordinator_heard_s < kCoordinatorGoneAfter_s) {
      ++sum_.foreign_samples;  // a second coordinator, or a forgery: the joined one is alive
      continue;
    }
    if (run_ && run_->incarnation == a.coordinator_incarnation && a.sender == run_->coordinator) {
      FromCoordinator(a.sender);
      last_coordinator_s_ = Now_s();
      continue;
    }
    try {
      Join(a);
      last_coordinator_s_ = Now_s();
    } catch (const InputError& e) {
      // A worker told to join this run cannot work for it: that is the user's error.
      // One waiting for any run skips it (and says so once per incarnation).
      if (!opt_.run_id.empty()) throw;
      if (refused_incarnation_ != a.coordinator_incarnation) {
        refused_incarnation_ = a.coordinator_incarnation;
        logging::Event("warn", "worker " + opt_.worker_id, "refused_run",
                       fmt::format("not joining run {}: {}", a.run_id, e.what()));
      }
    }
  }
}

void Worker::ApplyUpdate(TableUpdate& u) {
  auto& r = *run_;
  auto apply = [&](const std::vector<wire::TableChunk>& ps, std::uint64_t to_version) {
    for (const auto& p : ps)
      for (size_t i = 0; i < p.cells.size(); ++i)
        r.replica->Set(p.cells[i], p.values[i], p.visits[i]);
    r.version = to_version;
  };
  if (u.snapshot && u.to_version >= r.version) {
    r.replica = std::make_unique<ValueTable>(r.replica->cells(), r.config.table);
    apply(u.chunks, u.to_version);
    r.have_table = true;
    ++sum_.snapshots_applied;
    // Deltas published after this snapshot that arrived before its last chunk.
    for (auto it = r.ahead.find(r.version); it != r.ahead.end(); it = r.ahead.find(r.version)) {
      apply(it->second.second, it->second.first);
      ++sum_.deltas_applied;
      r.ahead.erase(it);
    }
    r.ahead.erase(r.ahead.begin(), r.ahead.lower_bound(r.version));
  } else if (!u.snapshot && u.from_version > r.version) {
    r.have_table = false;                    // missed a delta: ask for a snapshot
    constexpr std::size_t kMaxAhead = 4096;  // deltas; a snapshot is due long before
    if (r.ahead.size() < kMaxAhead) r.ahead[u.from_version] = {u.to_version, std::move(u.chunks)};
  } else if (!u.snapshot && r.have_table && u.from_version == r.version) {
    apply(u.chunks, u.to_version);
    ++sum_.deltas_applied;
  }
}

void Worker::HandleChunks() {
  if (!run_) return;
  std::vector<wire::TableChunk> chunks;
  transport_.take(chunks);
  auto& r = *run_;
  for (auto& c : chunks) {
    if (!FromCoordinator(c.sender)) continue;
    if (std::optional<TableUpdate> u = r.assembler.Add(std::move(c), r.replica->cells()))
      ApplyUpdate(*u);
  }
  // Drop assemblies that can no longer apply, so lost chunks do not pile up.
  r.assembler.DropUseless(r.version, r.have_table);
}

void Worker::HandleLeases() {
  std::vector<wire::Lease> leases;
  transport_.take(leases);
  if (!run_) return;
  for (auto& l : leases) {
    if (l.run_id != run_->run_id) continue;
    if (l.worker_id != opt_.worker_id) {  // another worker's, only read for the late results
      if (l.sender == run_->coordinator) SendLateResults(l);
      continue;
    }
    if (!FromCoordinator(l.sender)) continue;
    SendLateResults(l);
    ++sum_.leases_received;
    const std::uint64_t lease_id = l.lease_id;
    const std::size_t paths = l.path_ids.size();
    run_->work.Add(std::move(l), Now_s());
    run_->awaiting_lease = false;
    const FaultInjection& f = opt_.faults;
    if (f.late_results_of_lease && sum_.leases_received == f.late_results_of_lease) {
      run_->late_lease_id = lease_id;
      logging::Event("info", "worker " + opt_.worker_id, "test_late_results",
                     fmt::format("test hook: holding the results of lease {} ({} paths) until "
                                 "its paths are leased again",
                                 lease_id, paths),
                     {{"lease_id", lease_id}});
    }
    if (f.hang_after_leases && sum_.leases_received == f.hang_after_leases) {
      logging::Event(
          "info", "worker " + opt_.worker_id, "test_hang",
          fmt::format("test hook: hanging with lease {} ({} paths) unworked", lease_id, paths),
          {{"lease_id", lease_id}});
      while (!stop_.load()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      return;
    }
  }
}

void Worker::SendLateResults(const wire::Lease& lease) {
  auto& r = *run_;
  if (r.late.empty()) return;
  const auto held = [&](std::uint64_t path) {
    for (const auto& b : r.late)
      for (const auto& p : b.paths)
        if (p.path_id == path) return true;
    return false;
  };
  if (std::none_of(lease.path_ids.begin(), lease.path_ids.end(), held)) return;
  logging::Event("info", "worker " + opt_.worker_id, "test_late_results",
                 fmt::format("test hook: sending the results of lease {} late, its paths being "
                             "leased again (lease {} to '{}')",
                             r.late_lease_id, lease.lease_id, lease.worker_id),
                 {{"lease_id", r.late_lease_id}});
  for (const auto& b : r.late) {
    transport_.publish(b);
    ++sum_.batches_sent;
  }
  r.late.clear();
}

void Worker::HandleControl() {
  std::vector<wire::Control> ctl;
  transport_.take(ctl);
  for (const auto& c : ctl)
    if (c.command == "stop" && run_ && c.run_id == run_->run_id && FromCoordinator(c.sender)) {
      sum_.stopped_by_coordinator = true;
      stop_.store(true);
    }
}

void Worker::RequestWork(bool force) {
  if (!run_) return;
  const double now = Now_s();
  const std::uint32_t want = Wanted();
  if (!force) {
    // Ask ahead: with fewer than `credit` paths queued the next lease is requested
    // while the queue is still being worked, so the worker never idles for a
    // request round trip. One request at a time; re-sent after request_interval_s
    // when no lease came (the coordinator had nothing to give, or the sample was lost).
    const bool low = want > 0 || !run_->have_table;
    if (!low) return;
    if (run_->awaiting_lease && now - last_request_s_ < opt_.request_interval_s) return;
    // While a lease's results are being gathered and a later lease is queued behind it,
    // the request waits for those results and rides on their sample (FlushResults): one
    // packet fewer per lease, and no idling, since the later lease is there to work on.
    const auto& r = *run_;
    if (!r.awaiting_lease && r.have_table && !r.results.paths.empty() && !r.work.empty() &&
        r.work.back_lease_id() != r.results.lease_id)
      return;
  }
  last_request_s_ = now;
  run_->awaiting_lease = true;
  wire::WorkRequest req;
  req.run_id = run_->run_id;
  req.worker_id = opt_.worker_id;
  // A worker waiting for a snapshot with work queued only signals it (credit 0):
  // asking for more would hoard paths it cannot start.
  req.credit = want;
  req.table_version = run_->version;
  // A replica that is empty while the coordinator's table is not, or that fell
  // behind a delta it missed, asks for a snapshot.
  req.needs_snapshot = !run_->have_table;
  transport_.publish(req);
}

std::uint32_t Worker::Credit() const {
  const double per_path_s = sampled_paths_ > 0
                                ? sampled_simulate_cpu_s_ / static_cast<double>(sampled_paths_)
                                : first_path_cpu_s_;
  if (!(opt_.credit_s > 0) || !(per_path_s > 0)) return opt_.credit;
  const double paths = std::ceil(opt_.credit_s / per_path_s);
  return static_cast<std::uint32_t>(std::clamp(paths, static_cast<double>(opt_.credit), 1024.0));
}

std::uint32_t Worker::Wanted() const {
  // By time, the worker keeps the credit in hand and asks for what it lacks, so the
  // paths in flight (and the staleness they bring) stay at the credit.
  const std::uint32_t credit = Credit();
  const auto queued = static_cast<std::uint32_t>(run_->work.size());
  if (queued >= credit) return 0;
  return opt_.credit_s > 0 ? credit - queued : credit;
}

void Worker::Heartbeat() {
  const double now = Now_s();
  if (now - last_heartbeat_s_ < opt_.heartbeat_s) return;
  last_heartbeat_s_ = now;
  wire::Heartbeat hb;
  hb.run_id = run_ ? run_->run_id : opt_.run_id;
  hb.sender_id = opt_.worker_id;
  hb.role = "worker";
  hb.state = run_ && !run_->work.empty() ? "working" : "idle";
  hb.table_version = run_ ? run_->version : 0;
  hb.paths_done = sum_.paths_done;
  const double elapsed = now - paths_rate_start_s_;
  hb.paths_per_s = elapsed > 0 ? static_cast<double>(sum_.paths_done) / elapsed : 0.0;
  hb.time_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                        std::chrono::system_clock::now().time_since_epoch())
                        .count();
  transport_.publish(hb);
}

bool Worker::SimulateOne() {
  if (!run_ || run_->work.empty()) return false;
  auto& r = *run_;
  const WorkQueue::Item lease = r.work.front();
  const std::uint64_t path = lease.path;
  if (Now_s() > lease.deadline_s) {  // the coordinator has given it to someone else
    r.work.pop_front();
    FlushResults(false);
    return true;
  }
  if (r.mode == "sync") {
    if (r.version < lease.table_version || !r.have_table) {
      if (!r.have_table && lease.table_version == 0 && r.version == 0) {
        r.have_table = true;  // the empty table is version 0
      } else {
        return false;  // wait for the deltas that bring the replica to the round's table
      }
    }
    if (r.version > lease.table_version) {  // a stale lease from an earlier round
      r.work.pop_front();
      FlushResults(false);
      return true;
    }
  } else if (!r.have_table && r.version == 0 && lease.table_version == 0) {
    r.have_table = true;
  } else if (!r.have_table) {
    return false;
  }
  // Sampled by a hash of the count, not every n-th: leases' first paths (colder caches)
  // would come out over-represented.
  const bool sampled = ((sum_.paths_done + 1) * 0x9E3779B97F4A7C15ull) >> 60 == 0;  // 1 in 16
  // The first path is timed too, for the credit until a sample exists, but is no sample:
  // its caches are cold.
  const bool first = sum_.paths_done == 0;
  const double cpu0 = sampled || first ? ThreadCpu_s() : 0.0;
  const PathResult res =
      SimulatePath(*r.problem, *r.replica, path, r.config.learner, false, r.memo.get());
  const double simulate_cpu_s = sampled || first ? ThreadCpu_s() - cpu0 : 0.0;
  if (first) first_path_cpu_s_ = simulate_cpu_s;
  if (sampled) {
    sampled_simulate_cpu_s_ += simulate_cpu_s;
    ++sampled_paths_;
  }
  if (!r.results.paths.empty() && r.results.lease_id != lease.lease_id) FlushResults(true);
  r.results.lease_id = lease.lease_id;
  wire::PathObservations& b = r.results.paths.emplace_back();
  b.path_id = path;
  b.table_version = r.version;
  if (r.merge) {
    b.observation_count = static_cast<std::uint32_t>(res.observations.size());
    r.merged.Add(res.observations);
  } else {
    b.cells.reserve(res.observations.size());
    b.values.reserve(res.observations.size());
    for (const auto& o : res.observations) {
      b.cells.push_back(o.cell);
      b.values.push_back(o.value_N2);
    }
  }
  // Σ C_t plus penalties, as serial training records it (its convergence curve).
  b.path_objective_N2 = res.objective_N2 + res.penalty_N2;
  b.explored_steps = static_cast<std::uint32_t>(res.explored_steps);
  ++sum_.paths_done;
  sum_.observations_sent += res.observations.size();
  r.work.pop_front();
  FlushResults(false);
  if (opt_.local_apply && r.mode == "async") {
    // The replica's own version counter (ValueTable::version) moves, r.version does
    // not: r.version is the coordinator version last synced by delta or snapshot, the
    // one results are tagged with and the next delta must continue from.
    const double cpu1 = sampled ? ThreadCpu_s() : 0.0;
    ApplyObservations(*r.replica, res, r.config.learner);
    if (sampled) sampled_apply_cpu_s_ += ThreadCpu_s() - cpu1;
    ++sum_.paths_applied_locally;
  }
  return true;
}

// Publishes the results gathered for the current lease when it has no more queued
// paths (the next one belongs to another lease, or none is queued), when the batch is
// full (batch_paths, or 2048 observations), or always with `force`. Waiting for a
// later path of the same lease costs the coordinator at most one lease's worth of
// latency.
void Worker::FlushResults(bool force) {
  if (!run_) return;
  auto& r = *run_;
  if (r.results.paths.empty()) return;
  // Samples stay well under 64 KB (16 bytes per observation, 20 per merged cell).
  constexpr std::size_t kMaxBatchObservations = 2048;
  std::size_t observations = r.merged.cells();
  for (const auto& p : r.results.paths) observations += p.cells.size();
  const bool lease_done = r.work.empty() || r.work.front().lease_id != r.results.lease_id;
  if (!force && !lease_done && r.results.paths.size() < opt_.batch_paths &&
      observations < kMaxBatchObservations)
    return;
  r.results.run_id = r.run_id;
  r.results.worker_id = opt_.worker_id;
  r.results.credit = 0;
  if (r.merge) {
    r.merged.TakeInto(r.results);
    sum_.merged_cells_sent += r.results.merged_cells.size();
  }
  if (r.late_lease_id != 0 && r.results.lease_id == r.late_lease_id) {
    r.late.push_back(r.results);  // FaultInjection::late_results_of_lease
  } else {
    // The next request rides on these results when one is due (see RequestWork).
    const std::uint32_t want = Wanted();
    if (r.have_table && want > 0 && !r.awaiting_lease) {
      r.results.credit = want;
      r.results.table_version = r.version;
      r.awaiting_lease = true;
      last_request_s_ = Now_s();
    }
    transport_.publish(r.results);
    ++sum_.batches_sent;
  }
  r.results.paths.clear();
  r.results.merged_cells.clear();
  r.results.merged_values.clear();
  r.results.merged_counts.clear();
}

WorkerSummary Worker::Run() {
  const double start = Now_s();
  const double cpu_start = ThreadCpu_s();
  paths_rate_start_s_ = start;
  last_coordinator_s_ = start;
  while (!stop_.load()) {
    HandleAnnouncements();
    HandleChunks();
    HandleLeases();
    HandleControl();
    if (stop_.load()) break;
    const bool worked = SimulateOne();
    RequestWork(false);
    Heartbeat();
    if (opt_.coordinator_timeout_s > 0 &&
        Now_s() - last_coordinator_s_ > opt_.coordinator_timeout_s)
      break;
    if (!worked) {
      FlushResults(true);  // nothing to simulate now: do not sit on finished paths
      transport_.wait(std::chrono::milliseconds(5));
    }
  }
  sum_.wall_time_s = Now_s() - start;
  sum_.thread_cpu_s = ThreadCpu_s() - cpu_start;
  if (sampled_paths_ > 0) {
    const double scale = static_cast<double>(sum_.paths_done) / static_cast<double>(sampled_paths_);
    sum_.simulate_cpu_s = sampled_simulate_cpu_s_ * scale;
    sum_.local_apply_cpu_s = sampled_apply_cpu_s_ * scale;
  }
  if (run_ && run_->memo) {
    const DecisionMemo::Stats m = run_->memo->stats();
    sum_.decision_memo_lookups = m.lookups;
    sum_.decision_memo_hits = m.hits;
    sum_.decision_memo_bytes = m.bytes;
  }
  return sum_;
}

}  // namespace hhadp
