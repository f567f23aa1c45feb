#include "trainer/distributed/coordinator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp {
namespace {

// A worker batches the paths of one lease (WorkerOptions::credit <= 1024 paths).
constexpr std::size_t kMaxPathsPerBatch = 1024;
// Bad results of one path from its lease holder before the run gives up.
constexpr int kMaxBadResultsPerPath = 3;
// Worker ids the coordinator keeps track of; lost ones are forgotten after a while.
constexpr std::size_t kMaxWorkers = 4096;
constexpr double kForgetLostWorkerAfter_s = 60.0;
// Least time between two checkpoints an operator's Control "checkpoint" asks for.
constexpr double kControlCheckpointEvery_s = 5.0;

// An observed value or a path objective (N²) no result may carry.
bool BadValue(double v) {
  return !std::isfinite(v) || v < 0.0;
}

}  // namespace

std::uint64_t RefusalCounts::total() const {
  std::uint64_t sum = 0;
  for (std::uint64_t k : n_) sum += k;
  return sum;
}

void CoordinatorOptions::Validate() const {
  auto bad = [](const char* key, const std::string& v, const char* why) {
    throw InputError(fmt::format("coordinator.{} = {}: {}", key, v, why));
  };
  auto num = [](double v) { return fmt::format("{}", v); };
  if (run_id.empty()) bad("run_id", "\"\"", "must not be empty");
  if (round_paths < 1) bad("round_paths", std::to_string(round_paths), "must be >= 1");
  if (min_workers < 0 || min_workers > 4096)
    bad("min_workers", std::to_string(min_workers), "must be in [0, 4096]");
  if (max_lease_paths < 1 || max_lease_paths > 1024)
    bad("max_lease_paths", std::to_string(max_lease_paths), "must be between 1 and 1024");
  if (lease_timeout_ms < 100)
    bad("lease_timeout_ms", std::to_string(lease_timeout_ms), "must be >= 100");
  if (!(worker_timeout_s > 0)) bad("worker_timeout_s", num(worker_timeout_s), "must be > 0");
  if (!(delta_interval_s >= 0)) bad("delta_interval_s", num(delta_interval_s), "must be >= 0");
  if (!(announce_interval_s > 0))
    bad("announce_interval_s", num(announce_interval_s), "must be > 0");
  if (!(checkpoint_every_s > 0)) bad("checkpoint_every_s", num(checkpoint_every_s), "must be > 0");
  if (!(progress_every_s > 0)) bad("progress_every_s", num(progress_every_s), "must be > 0");
  if (!(stop_linger_s >= 0 && stop_linger_s <= 60))
    bad("stop_linger_s", num(stop_linger_s), "must be between 0 and 60");
  if (!(no_worker_timeout_s >= 0))
    bad("no_worker_timeout_s", num(no_worker_timeout_s), "must be >= 0");
  if (!(loop_period_s >= 0 && loop_period_s <= 0.1))
    bad("loop_period_s", num(loop_period_s), "must be between 0 and 0.1");
}

Coordinator::Coordinator(const Scenario& scenario, TrainConfig config, ValueTable& table,
                         Transport& transport, CoordinatorOptions options)
    : scenario_(scenario),
      config_(std::move(config)),
      problem_(scenario_, config_),
      table_(table),
      transport_(transport),
      opt_(std::move(options)),
      dirty_(table.cells()) {
  opt_.Validate();
  // One observation per epoch, and one for the terminal state (Q-learning: two).
  max_observations_per_path_ = static_cast<std::size_t>(problem_.horizon_epochs()) + 2;
  scenario_toml_ = ScenarioToToml(scenario_);
  config_toml_ = TrainConfigToToml(config_);
  config_json_ = FieldsToJson(config_).dump();
  incarnation_ = static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch() /
                                            std::chrono::microseconds(1));
  PathScheduleOptions so;
  so.first_path = config_.learner.first_path_id;
  so.end_path = config_.learner.first_path_id + config_.learner.iterations;
  so.round_paths = opt_.round_paths;
  so.max_staleness = opt_.max_staleness;
  so.max_lease_paths = opt_.max_lease_paths;
  auto apply = [this](const std::string& w, const wire::PathObservations& b) { ApplyResult(w, b); };
  schedule_ = opt_.mode == CoordinatorMode::kSync ? MakeSyncSchedule(so, table_, apply)
                                                  : MakeAsyncSchedule(so, table_, apply);
  broadcast_version_ = table_.version();
}

Coordinator::~Coordinator() = default;

double Coordinator::Now_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::int64_t Coordinator::NowSteady_ms() const {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::int64_t Coordinator::NowUnix_ms() const {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool Coordinator::CrashHookFired() const {
  return opt_.faults.crash_after_paths && sum_.paths_applied >= opt_.faults.crash_after_paths;
}

void Coordinator::Announce() {
  wire::RunAnnouncement a;
  a.run_id = opt_.run_id;
  a.scenario_hash = scenario_.hash;
  a.scenario_toml = scenario_toml_;
  a.aggregation_json = problem_.aggregation().Describe(scenario_).dump();
  a.training_toml = config_toml_;
  a.table_cells = table_.cells();
  a.coordinator_incarnation = incarnation_;
  a.mode = std::string(ToString(opt_.mode));
  transport_.publish(a);
}

Coordinator::WorkerInfo* Coordinator::Seen(const std::string& worker_id,
                                           std::uint64_t table_version, const std::string& sender) {
  auto it = workers_.find(worker_id);
  if (it == workers_.end()) {
    if (workers_.size() >= kMaxWorkers) {  // a flood of ids: known workers only
      Refuse(Refusal::kUnknownWorker, worker_id, 0);
      return nullptr;
    }
    it = workers_.emplace(worker_id, WorkerInfo{}).first;
    it->second.sender = sender;
    ++sum_.workers_seen;
  } else if (it->second.sender != sender) {
    // A lost worker holds no paths any more (CheckLiveness released them), so its id may
    // pass to the participant that uses it now, e.g. the worker restarted under that id.
    if (!it->second.lost) {
      Refuse(Refusal::kWrongSender, worker_id, 0, sender);
      return nullptr;
    }
    it->second = WorkerInfo{};
    it->second.sender = sender;
  }
  WorkerInfo& w = it->second;
  w.last_seen_s = Now_s();
  w.lost = false;
  w.table_version = table_version;
  return &w;
}

void Coordinator::HandleRequests() {
  // Requests that rode on observation batches (HandleObservations) come first: they
  // were sent before anything taken now.
  std::vector<wire::WorkRequest>& reqs = request_buf_;
  transport_.take(reqs);
  for (const auto& r : reqs) {
    WorkerInfo* found = Seen(r.worker_id, r.table_version, r.sender);
    if (!found) continue;
    WorkerInfo& w = *found;
    if (r.needs_snapshot) {
      snapshot_requested_ = true;
      // A worker (re)joining this incarnation starts with an empty replica and asks
      // for a snapshot first. Until then, requests come from a worker still serving a
      // previous incarnation of this coordinator: a lease granted to it would be thrown
      // away when it notices the new announcement and would hold its paths (in sync
      // mode the whole round) until the lease deadline.
      w.joined = true;
    }
    w.wanted = r.credit;  // the latest request replaces what it asked before
  }
  reqs.clear();
  GrantWanted();
}

void Coordinator::GrantWanted() {
  // A request that found nothing to give waits here, so the paths of a new sync round
  // go out as soon as the round starts rather than at the workers' next request.
  if (!enough_workers_) {
    int joined = 0;
    for (const auto& [id, w] : workers_) joined += w.joined && !w.lost ? 1 : 0;
    if (joined < opt_.min_workers) return;
    enough_workers_ = true;
  }
  for (auto& [id, w] : workers_) {
    if (!w.joined || w.lost || w.wanted == 0) continue;
    schedule_->Refill(book_, static_cast<std::size_t>(std::max(1, LiveWorkers())));
    const std::uint32_t n = std::min(w.wanted, opt_.max_lease_paths);
    LeaseGrant g = book_.Grant(id, n, NowSteady_ms(), opt_.lease_timeout_ms);
    if (g.path_ids.empty()) return;  // nothing waiting for anyone
    w.wanted = 0;                    // the lease's results carry the next request
    wire::Lease lease;
    lease.run_id = opt_.run_id;
    lease.worker_id = id;
    lease.lease_id = g.lease_id;
    lease.path_ids = std::move(g.path_ids);
    lease.table_version = schedule_->lease_version();
    lease.timeout_ms = opt_.lease_timeout_ms;
    transport_.publish(lease);
    ++sum_.leases_granted;
  }
}

void Coordinator::HandleHeartbeats() {
  std::vector<wire::Heartbeat> beats;
  transport_.take(beats);
  for (const auto& b : beats)
    if (b.role == "worker") Seen(b.sender_id, b.table_version, b.sender);
}

void Coordinator::HandleAnnouncements() {
  std::vector<wire::RunAnnouncement> anns;
  transport_.take(anns);
  const double now = Now_s();
  // Discovery takes up to a few announcement periods; a coordinator still inside this
  // window has hardly started and is the one to give way.
  const double window_s = std::max(3.0, 3.0 * opt_.announce_interval_s);
  for (const auto& a : anns) {
    if (a.run_id != opt_.run_id || a.coordinator_incarnation == incarnation_) continue;
    const bool starting = now - start_s_ < window_s;
    // Two starting at once: the earlier incarnation stays.
    if (starting && a.coordinator_incarnation < incarnation_) {
      sum_.rival_coordinator = true;
      sum_.stop_reason = fmt::format(
          "run {} already has a coordinator (incarnation {}); refusing to run a second one "
          "(stop it, or give this one another --run-id)",
          opt_.run_id, a.coordinator_incarnation);
      return;
    }
    if (now - last_rival_log_s_ >= 10.0) {
      last_rival_log_s_ = now;
      logging::Event("warn", "coordinator", "rival_coordinator",
                     fmt::format("another coordinator (incarnation {}) announces run {}; it "
                                 "should refuse to run",
                                 a.coordinator_incarnation, opt_.run_id),
                     {{"incarnation", a.coordinator_incarnation}});
    }
  }
}

void Coordinator::HandleControl() {
  std::vector<wire::Control> ctl;
  transport_.take(ctl);
  for (const auto& c : ctl) {
    // An operator tool may ask for a checkpoint now. "stop" is for workers: the
    // coordinator is stopped by a signal, so a stray sample cannot end a run.
    if (c.command == "checkpoint" &&
        Now_s() - last_control_checkpoint_s_ >= kControlCheckpointEvery_s) {
      last_control_checkpoint_s_ = Now_s();
      MaybeCheckpoint(true);
    }
  }
}

Refusal Coordinator::Check(const wire::PathObservations& b) const {
  // Cheapest checks first; nothing here allocates.
  // observation_count belongs to merged batches: here it is 0 or the cells' count.
  if (b.cells.size() != b.values.size() || b.cells.size() > max_observations_per_path_ ||
      (b.observation_count != 0 && b.observation_count != b.cells.size()))
    return Refusal::kBadLength;
  for (std::uint64_t c : b.cells)
    if (c >= table_.cells()) return Refusal::kBadCell;
  for (double v : b.values)
    if (BadValue(v)) return Refusal::kBadValue;
  return CheckPath(b);
}

Refusal Coordinator::CheckPath(const wire::PathObservations& b) const {
  if (BadValue(b.path_objective_N2)) return Refusal::kBadValue;
  if (b.table_version > table_.version()) return Refusal::kFutureVersion;
  if (book_.IsDone(b.path_id)) return Refusal::kDuplicate;
  return Refusal::kNone;
}

bool Coordinator::FromBoundSender(const std::string& worker_id, const std::string& sender) const {
  const auto it = workers_.find(worker_id);
  return it == workers_.end() || it->second.sender == sender;
}

void Coordinator::Refuse(Refusal why, const std::string& worker_id, std::uint64_t path,
                         const std::string& participant) {
  ++sum_.refused.count(why);
  // One line per reason per second at most, with how many it stands for.
  RefusalLogState& l = refusal_log_[static_cast<std::size_t>(why)];
  ++l.unlogged;
  const double now = Now_s();
  if (now - l.last_s < 1.0) return;
  const std::string from = participant.empty()
                               ? fmt::format("'{}'", worker_id)
                               : fmt::format("'{}' sent by participant {}", worker_id, participant);
  nlohmann::ordered_json fields = {
      {"reason", ToString(why)}, {"sender", worker_id}, {"path_id", path}, {"count", l.unlogged}};
  if (!participant.empty()) fields["participant"] = participant;
  logging::Event("warn", "coordinator", "refused",
                 fmt::format("refused {} sample(s) as {} (latest: path {} from {})", l.unlogged,
                             ToString(why), path, from),
                 fields);
  l.last_s = now;
  l.unlogged = 0;
}

void Coordinator::ApplyResult(const std::string& worker_id, const wire::PathObservations& b) {
  const std::uint64_t staleness = table_.version() - std::min(table_.version(), b.table_version);
  staleness_sum_ += static_cast<double>(staleness);
  sum_.max_staleness_seen = std::max(sum_.max_staleness_seen, staleness);
  // One reused PathResult: the ingest path allocates nothing per batch once the
  // buffer has grown to the longest path.
  apply_buf_.path_id = b.path_id;
  apply_buf_.objective_N2 = b.path_objective_N2;
  apply_buf_.observations.resize(b.cells.size());
  for (std::size_t i = 0; i < b.cells.size(); ++i)
    apply_buf_.observations[i] = {b.cells[i], b.values[i]};
  ApplyObservations(table_, apply_buf_, config_.learner);
  for (std::uint64_t c : b.cells) dirty_.Mark(c);
  ++sum_.paths_applied;
  ++sum_.paths_by_worker[worker_id];
  sum_.observations_applied += b.cells.size();
  last_apply_s_ = Now_s();
  if (first_apply_s_ < 0) {  // the first applied path opens the interval of the active rates
    first_apply_s_ = last_apply_s_;
    paths_at_first_apply_ = sum_.paths_applied;
    obs_at_first_apply_ = sum_.observations_applied;
  }
  sum_.objective_N2.push_back(b.path_objective_N2);
  if (progress_)
    progress_->Update(static_cast<long>(sum_.paths_applied), b.path_objective_N2 * 1e-6);
}

void Coordinator::HandleObservations() {
  obs_buf_.clear();
  transport_.take(obs_buf_);
  for (auto& batch : obs_buf_) {
    // Results for a worker id count only from the participant the id is bound to: no
    // other participant may fill (or spoil) another worker's leases.
    if (!FromBoundSender(batch.worker_id, batch.sender)) {
      Refuse(Refusal::kWrongSender, batch.worker_id, 0, batch.sender);
      continue;
    }
    if (batch.paths.empty() || batch.paths.size() > kMaxPathsPerBatch) {
      Refuse(Refusal::kBadLength, batch.worker_id, 0);  // one refusal for the whole sample
      continue;
    }
    if (batch.credit > 0) {  // a work request riding on the results
      wire::WorkRequest& r = request_buf_.emplace_back();
      r.run_id = batch.run_id;
      r.worker_id = batch.worker_id;
      r.credit = batch.credit;
      r.table_version = batch.table_version;
      r.sender = batch.sender;
    }
    if (!batch.merged_counts.empty() || !batch.merged_cells.empty() ||
        !batch.merged_values.empty()) {
      AcceptMerged(batch);
      if (CrashHookFired()) return;
      continue;
    }
    // Each path of a batch is judged on its own: one bad or stale path does not take
    // the others with it. A bad result is dropped and never reaches the table.
    for (auto& b : batch.paths) {
      if (const Refusal why = Check(b); why != Refusal::kNone) {
        Refuse(why, batch.worker_id, b.path_id);
        if (why != Refusal::kDuplicate && book_.Holds(batch.worker_id, batch.lease_id, b.path_id))
          CountBadResult(batch.worker_id, b.path_id, why);
        continue;
      }
      if (schedule_->Stale(b.path_id, b.table_version)) {
        // If the sample's lease still holds the path, hand it out again now rather
        // than at the deadline; otherwise it already went back (or is done).
        book_.Release(batch.worker_id, batch.lease_id, b.path_id);
        Refuse(Refusal::kStale, batch.worker_id, b.path_id);
        continue;
      }
      if (!book_.Accept(batch.worker_id, batch.lease_id, b.path_id)) {
        Refuse(Refusal::kUnknownLease, batch.worker_id, b.path_id);
        continue;
      }
      schedule_->Accept(batch.worker_id, std::move(b));
      if (CrashHookFired()) return;
    }
  }
}

void Coordinator::CountBadResult(const std::string& worker_id, std::uint64_t path, Refusal why) {
  if (++bad_results_of_path_[path] >= kMaxBadResultsPerPath && sum_.stop_reason.empty())
    sum_.stop_reason = fmt::format(
        "path {}: its result was refused {} times as {} (from '{}'); the workers cannot "
        "produce a result this coordinator accepts",
        path, kMaxBadResultsPerPath, ToString(why), worker_id);
}

Refusal Coordinator::CheckMerged(const wire::ObservationBatch& batch, std::uint64_t* culprit) {
  *culprit = batch.paths.front().path_id;  // HandleObservations refuses an empty batch
  const std::size_t n = batch.merged_cells.size();
  if (opt_.mode != CoordinatorMode::kAsync || batch.merged_values.size() != n ||
      batch.merged_counts.size() != n)
    return Refusal::kBadLength;  // sync rounds apply path by path, in path order
  std::uint64_t claimed = 0;
  for (const auto& b : batch.paths) {
    *culprit = b.path_id;
    // A path may have no observation (one that ends at once): it adds nothing here.
    if (!b.cells.empty() || !b.values.empty() || b.observation_count > max_observations_per_path_)
      return Refusal::kBadLength;
    claimed += b.observation_count;
    if (const Refusal why = CheckPath(b); why != Refusal::kNone) return why;
  }
  // A path twice in one sample would be applied twice.
  path_buf_.clear();
  for (const auto& b : batch.paths) path_buf_.push_back(b.path_id);
  std::sort(path_buf_.begin(), path_buf_.end());
  if (const auto twice = std::adjacent_find(path_buf_.begin(), path_buf_.end());
      twice != path_buf_.end()) {
    *culprit = *twice;
    return Refusal::kDuplicate;
  }
  *culprit = batch.paths.front().path_id;
  std::uint64_t counted = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (batch.merged_cells[i] >= table_.cells()) return Refusal::kBadCell;
    if (BadValue(batch.merged_values[i])) return Refusal::kBadValue;
    if (batch.merged_counts[i] == 0) return Refusal::kBadLength;
    counted += batch.merged_counts[i];
  }
  if (counted != claimed) return Refusal::kBadLength;
  for (const auto& b : batch.paths) {
    *culprit = b.path_id;
    if (schedule_->Stale(b.path_id, b.table_version)) return Refusal::kStale;
    if (!book_.Holds(batch.worker_id, batch.lease_id, b.path_id)) return Refusal::kUnknownLease;
  }
  return Refusal::kNone;
}

void Coordinator::AcceptMerged(wire::ObservationBatch& batch) {
  std::uint64_t culprit = 0;
  if (const Refusal why = CheckMerged(batch, &culprit); why != Refusal::kNone) {
    // Its observations cannot be split by path: every path of the sample is refused,
    // and those this lease still holds are handed out again at once.
    // The culprit first: a burst of refusals is logged by its first.
    const bool bad =
        why != Refusal::kDuplicate && why != Refusal::kStale && why != Refusal::kUnknownLease;
    Refuse(why, batch.worker_id, culprit);
    for (const auto& b : batch.paths)
      if (b.path_id != culprit) Refuse(why, batch.worker_id, b.path_id);
    for (const auto& b : batch.paths) {
      if (!book_.Holds(batch.worker_id, batch.lease_id, b.path_id)) continue;
      if (bad) CountBadResult(batch.worker_id, b.path_id, why);
      book_.Release(batch.worker_id, batch.lease_id, b.path_id);
    }
    return;
  }
  for (auto& b : batch.paths) {
    book_.Accept(batch.worker_id, batch.lease_id, b.path_id);
    schedule_->Accept(batch.worker_id, std::move(b));  // async: its bookkeeping, at once
  }
  ApplyMergedObservations(table_, batch.merged_cells, batch.merged_values, batch.merged_counts,
                          config_.learner);
  for (std::uint64_t c : batch.merged_cells) dirty_.Mark(c);
  for (std::uint32_t k : batch.merged_counts) sum_.observations_applied += k;
}

void Coordinator::BroadcastDelta(bool force) {
  const double now = Now_s();
  // By time, or sooner once the table is half the accepted staleness past the last
  // delta: results are tagged with the replica's last delta, and a period longer than
  // that takes to fill would make them all stale.
  const bool behind =
      table_.version() > broadcast_version_ &&
      table_.version() - broadcast_version_ >= std::max<std::uint64_t>(1, opt_.max_staleness / 2);
  if (!force && !behind && now - last_delta_s_ < opt_.delta_interval_s) return;
  last_delta_s_ = now;
  if (table_.version() == broadcast_version_) return;
  // The cells applied since the last delta: the cost is that of the change, not of the
  // table (a scan of a dense table, 2 million cells on Case 1, would take a core).
  dirty_.Take(dirty_buf_);
  delta_buf_.clear();
  delta_buf_.reserve(dirty_buf_.size());
  for (std::uint64_t c : dirty_buf_) delta_buf_.push_back({c, table_.value(c), table_.visits(c)});
  PublishTableChunks(transport_, opt_.run_id, delta_buf_, false, broadcast_version_,
                     table_.version());
  ++sum_.deltas_sent;
  broadcast_version_ = table_.version();
}

void Coordinator::SendSnapshot() {
  const double now = Now_s();
  if (snapshot_) {  // a large snapshot still going out, window by window
    if (snapshot_->Poll(transport_, opt_.run_id, now)) {
      sum_.snapshot_windows_timed_out += snapshot_->windows_timed_out();
      snapshot_.reset();
    }
    return;
  }
  if (!snapshot_requested_ || now - last_snapshot_s_ < 0.5) return;
  snapshot_requested_ = false;
  last_snapshot_s_ = now;
  BroadcastDelta(true);  // the snapshot must not skip changes not yet broadcast
  std::vector<CellEntry> all;
  table_.Visited(all);
  // Deltas published while the windows go out start at this version; workers waiting
  // for the snapshot keep them and apply them after it (worker/worker.cpp).
  snapshot_ = std::make_unique<PacedSnapshot>(std::move(all), table_.version());
  ++sum_.snapshots_sent;
  if (snapshot_->Poll(transport_, opt_.run_id, now)) snapshot_.reset();  // small: one window
}

int Coordinator::LiveWorkers() const {
  int alive = 0;
  for (const auto& [id, w] : workers_) alive += w.lost ? 0 : 1;
  return alive;
}

void Coordinator::CheckLiveness() {
  const double now = Now_s();
  for (auto& [id, w] : workers_) {
    if (!w.lost && now - w.last_seen_s > opt_.worker_timeout_s) {
      w.lost = true;
      w.wanted = 0;
      ++sum_.workers_lost;
      book_.DropWorker(id);
    }
  }
  book_.ExpireLeases(NowSteady_ms());
  if (LiveWorkers() > 0) last_worker_s_ = now;
  // Forget workers lost long ago: what they held is back in the queue.
  std::erase_if(workers_, [&](const auto& kv) {
    return kv.second.lost && now - kv.second.last_seen_s > kForgetLostWorkerAfter_s;
  });
}

void Coordinator::UpdateProgress(bool final) {
  if (!progress_) return;
  const double now = Now_s();
  if (!final && now - last_detail_s_ < 0.2) return;  // lines come at most 5 times a second
  last_detail_s_ = now;
  const double stale =
      sum_.paths_applied ? staleness_sum_ / static_cast<double>(sum_.paths_applied) : 0.0;
  const double elapsed = now - start_s_;
  const double obs_rate =
      elapsed > 0 ? static_cast<double>(sum_.observations_applied) / elapsed : 0.0;
  const int alive = LiveWorkers();
  const std::string workers =
      alive > 0 ? fmt::format("workers {}", alive) : std::string("waiting for workers");
  const std::string status = opt_.status ? opt_.status() : std::string();
  progress_->SetDetail(fmt::format("{}  {:.0f} obs/s  staleness {:.1f}  v{}  refused {}{}{}",
                                   workers, obs_rate, stale, table_.version(), sum_.refused.total(),
                                   status.empty() ? "" : "  ", status),
                       {{"observations_per_s", obs_rate},
                        {"workers_alive", alive},
                        {"staleness_mean", stale},
                        {"staleness_max", sum_.max_staleness_seen},
                        {"table_version", table_.version()},
                        {"refused", sum_.refused.total()}});
  if (final)
    progress_->Finish();
  else
    progress_->Update(static_cast<long>(sum_.paths_applied));
}

void Coordinator::StartProgress() {
  ProgressOptions po;
  po.label = "coordinator";
  po.total = static_cast<long>(config_.learner.iterations);
  po.quiet = opt_.quiet;
  po.plain_interval_s = opt_.progress_every_s;
  po.live_interval_s = std::min(0.25, opt_.progress_every_s);
  po.moving_average_window = 200;
  progress_.emplace(po);
  // Paths applied before a resume count in the progress line from the start.
  for (double o : sum_.objective_N2) progress_->Update(0, o * 1e-6);
}

void Coordinator::AnnounceAndBeat() {
  Announce();
  wire::Heartbeat hb;
  hb.run_id = opt_.run_id;
  hb.sender_id = "coordinator";
  hb.role = "coordinator";
  hb.state = "working";
  hb.table_version = table_.version();
  hb.paths_done = sum_.paths_applied;
  hb.time_unix_ms = NowUnix_ms();
  transport_.publish(hb);
}

bool Coordinator::OfferApplied() {
  if (!opt_.on_applied || sum_.paths_applied == paths_offered_) return true;
  paths_offered_ = sum_.paths_applied;
  if (opt_.on_applied(table_, sum_.paths_applied)) return true;
  sum_.completed = true;
  sum_.ended_early = true;
  return false;
}

bool Coordinator::Over(double pass_start_s) {
  if (!sum_.stop_reason.empty()) return true;  // a path no worker can deliver
  if (sum_.paths_applied >= config_.learner.iterations || schedule_->Finished(book_)) {
    sum_.completed = true;
    return true;
  }
  if (opt_.no_worker_timeout_s > 0 && pass_start_s - last_worker_s_ > opt_.no_worker_timeout_s) {
    sum_.stop_reason = fmt::format("no live worker for {:.0f} s (--no-worker-timeout-s)",
                                   opt_.no_worker_timeout_s);
    return true;
  }
  return false;
}

bool Coordinator::Pass() {
  const double now = Now_s();
  if (now - last_announce_s_ >= opt_.announce_interval_s) {
    AnnounceAndBeat();
    last_announce_s_ = now;
  }
  HandleAnnouncements();
  if (sum_.rival_coordinator) return false;
  HandleHeartbeats();
  HandleControl();
  HandleObservations();
  if (CrashHookFired()) return false;
  if (schedule_->Advance(book_)) {  // a sync round is complete
    BroadcastDelta(true);
    MaybeCheckpoint(false);
  }
  if (CrashHookFired()) return false;
  const bool sync = opt_.mode == CoordinatorMode::kSync;
  if (!sync) {
    BroadcastDelta(false);
    MaybeCheckpoint(false);
  }
  if (!OfferApplied()) return false;
  SendSnapshot();
  HandleRequests();
  CheckLiveness();
  UpdateProgress(false);
  if (Over(now)) return false;
  if (!sync && opt_.loop_period_s > 0) {
    // Let samples gather: one pass for all of them instead of a wake-up each (the
    // doorbell stays rung, so the wait below returns at once if any came).
    const double rest = opt_.loop_period_s - (Now_s() - now);
    if (rest > 0) std::this_thread::sleep_for(std::chrono::duration<double>(rest));
  }
  transport_.wait(std::chrono::milliseconds(5));
  return true;
}

void Coordinator::LingerStop() {
  // The transports do not wait for acknowledgements when the process ends, so a single
  // stop published just before exit can be lost; a few copies over stop_linger_s reach
  // every worker (it acts on the first, ignores the rest). A sleep, not
  // transport_.wait: the coordinator reads its own Control samples, so a wait would
  // return at once and the loop would flood the domain with stops.
  wire::Control stop;
  stop.run_id = opt_.run_id;
  stop.command = "stop";
  // It ends early once no participant is matched any more: the workers have gone.
  const double linger_end = Now_s() + opt_.stop_linger_s;
  do {
    ++stop.sequence;
    transport_.publish(stop);
    ++sum_.stops_sent;
    if (Now_s() >= linger_end) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  } while (Now_s() < linger_end && transport_.matched_peers() > 0);
}

void Coordinator::FinishSummary() {
  sum_.wall_time_s = Now_s() - start_s_;
  sum_.paths_per_s =
      sum_.wall_time_s > 0 ? static_cast<double>(sum_.paths_applied) / sum_.wall_time_s : 0;
  sum_.observations_per_s =
      sum_.wall_time_s > 0 ? static_cast<double>(sum_.observations_applied) / sum_.wall_time_s : 0;
  sum_.mean_staleness =
      sum_.paths_applied ? staleness_sum_ / static_cast<double>(sum_.paths_applied) : 0;
  if (first_apply_s_ >= 0 && last_apply_s_ > first_apply_s_) {
    const double span = last_apply_s_ - first_apply_s_;
    sum_.active_paths_per_s =
        static_cast<double>(sum_.paths_applied - paths_at_first_apply_) / span;
    sum_.active_observations_per_s =
        static_cast<double>(sum_.observations_applied - obs_at_first_apply_) / span;
  }
  sum_.final_version = table_.version();
  sum_.paths_reissued = book_.stats().reissued_paths;
  sum_.transport = transport_.stats();
}

CoordinatorSummary Coordinator::Run() {
  start_s_ = Now_s();
  last_checkpoint_s_ = start_s_;
  last_worker_s_ = start_s_;
  StartProgress();
  while (!stop_.load() && Pass()) {
  }
  if (stop_.load() && sum_.stop_reason.empty()) sum_.stop_reason = "stopped";
  if (CrashHookFired() && !sum_.completed) sum_.stop_reason = "crash hook";
  // A refused second coordinator leaves the run's checkpoints and workers alone.
  if (!CrashHookFired() && !sum_.rival_coordinator) {
    BroadcastDelta(true);
    MaybeCheckpoint(true);
    if (sum_.completed) LingerStop();
  }
  FinishSummary();
  UpdateProgress(true);
  return sum_;
}

CheckpointState Coordinator::CheckpointHeader() const {
  CheckpointState s;
  s.run_id = opt_.run_id;
  s.scenario_hash = scenario_.hash;
  s.config_json = config_json_;
  s.mode = std::string(ToString(opt_.mode));
  return s;
}

void Coordinator::MaybeCheckpoint(bool force) {
  if (opt_.checkpoint_dir.empty()) return;
  const double now = Now_s();
  const bool by_paths = opt_.checkpoint_every_paths &&
                        sum_.paths_applied - paths_at_checkpoint_ >= opt_.checkpoint_every_paths;
  if (!force && !by_paths && now - last_checkpoint_s_ < opt_.checkpoint_every_s) return;
  last_checkpoint_s_ = now;
  CheckpointState s = CheckpointHeader();
  s.table_version = table_.version();
  s.next_path = schedule_->resume_next_path();
  s.pending = schedule_->ResumePending(book_);
  s.paths_applied = sum_.paths_applied;
  s.objective_N2 = sum_.objective_N2;
  try {
    WriteCheckpoint(opt_.checkpoint_dir, s, table_);
  } catch (const CheckpointWriteError& e) {
    // The previous checkpoint is intact; the next period tries again.
    ++sum_.checkpoint_failures;
    logging::Event("warn", "coordinator", "checkpoint_failed",
                   fmt::format("checkpoint not written, the run goes on: {}", e.what()));
    return;
  }
  paths_at_checkpoint_ = sum_.paths_applied;
  ++sum_.checkpoints_written;
}

bool Coordinator::Resume() {
  if (opt_.checkpoint_dir.empty()) return false;
  const std::optional<CheckpointState> s =
      ReadCheckpoint(opt_.checkpoint_dir, CheckpointHeader(), table_);
  if (!s) return false;
  // Restore the version count so staleness and replicas continue consistently.
  while (table_.version() < s->table_version) table_.BumpVersion();
  schedule_->Restore(s->next_path, s->pending, book_);
  sum_.paths_applied = s->paths_applied;
  sum_.objective_N2 = s->objective_N2;
  paths_at_checkpoint_ = sum_.paths_applied;
  // Replicas start over from a snapshot of this incarnation (workers rejoin on the new
  // incarnation); deltas continue from the restored version.
  broadcast_version_ = table_.version();
  snapshot_requested_ = true;
  sum_.resumed = true;
  return true;
}

nlohmann::ordered_json CoordinatorSummary::ToJson() const {
  return FieldsToJson(*this);
}

std::string CoordinatorSummary::Format() const {
  std::string out;
  const nlohmann::ordered_json j = ToJson();  // items() must not outlive it
  for (const auto& [key, value] : j.items()) {
    const std::string text = value.is_string()         ? value.get<std::string>()
                             : value.is_number_float() ? fmt::format("{:.6g}", value.get<double>())
                                                       : value.dump();
    if (!text.empty()) out += fmt::format("{:<27} {}\n", key, text);
  }
  return out;
}

}  // namespace hhadp
