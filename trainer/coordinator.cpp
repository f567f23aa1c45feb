#include "trainer/coordinator.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"

namespace hhadp {
namespace {

constexpr std::size_t kMaxObservationsPerPath = 100000;
// A worker batches the paths of one lease (WorkerOptions::credit <= 1024 paths).
constexpr std::size_t kMaxPathsPerBatch = 1024;

int LevelRank(const std::string& level) {
  if (level == "trace") return 0;
  if (level == "debug") return 1;
  if (level == "info") return 2;
  if (level == "warn" || level == "warning") return 3;
  if (level == "error") return 4;
  return 5;  // "off", "critical" and anything unknown: only errors get through as errors
}

std::string UtcNowIso() {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const std::time_t t = system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  const long ms =
      static_cast<long>(duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03d}Z", buf, ms);
}

}  // namespace

bool LogLevelEnabled(const std::string& min_level, const std::string& level) {
  return LevelRank(level) >= std::min(LevelRank(min_level), 4);
}

void DistributedLog(const std::string& format, const std::string& min_level,
                    const std::string& level, const std::string& source, const std::string& event,
                    const std::string& message, const nlohmann::json* fields) {
  if (!LogLevelEnabled(min_level, level)) return;
  std::string line;
  if (format == "json") {
    nlohmann::json j = {{"time", UtcNowIso()},
                        {"level", level},
                        {"source", source},
                        {"event", event.empty() ? std::string("log") : event}};
    if (!message.empty()) j["msg"] = message;
    if (fields)
      for (auto it = fields->begin(); it != fields->end(); ++it) j[it.key()] = it.value();
    line = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } else {
    line = fmt::format("[{}] {}", source, message);
  }
  line += '\n';
  std::fputs(line.c_str(), stderr);
  std::fflush(stderr);
}

std::uint64_t RefusalCounts::total() const {
  return unknown_lease + duplicate + stale + bad_cell + bad_value + bad_length + future_version;
}

void CoordinatorOptions::Validate() const {
  auto bad = [](const char* key, const std::string& v, const char* why) {
    throw InputError(fmt::format("coordinator.{} = {}: {}", key, v, why));
  };
  if (mode != "sync" && mode != "async") bad("mode", mode, "must be sync or async");
  if (run_id.empty()) bad("run_id", "\"\"", "must not be empty");
  if (round_paths < 1) bad("round_paths", std::to_string(round_paths), "must be >= 1");
  if (max_lease_paths < 1) bad("max_lease_paths", std::to_string(max_lease_paths), "must be >= 1");
  if (lease_timeout_ms < 100)
    bad("lease_timeout_ms", std::to_string(lease_timeout_ms), "must be >= 100");
  if (!(worker_timeout_s > 0))
    bad("worker_timeout_s", fmt::format("{}", worker_timeout_s), "must be > 0");
  if (!(checkpoint_every_s > 0))
    bad("checkpoint_every_s", fmt::format("{}", checkpoint_every_s), "must be > 0");
  if (log_format != "text" && log_format != "json")
    bad("log_format", log_format, "must be text or json");
  if (!(progress_every_s > 0))
    bad("progress_every_s", fmt::format("{}", progress_every_s), "must be > 0");
  if (!(loop_period_s >= 0 && loop_period_s <= 0.1))
    bad("loop_period_s", fmt::format("{}", loop_period_s), "must be between 0 and 0.1");
}

Coordinator::Coordinator(const Scenario& scenario, TrainConfig config, ValueTable& table,
                         Transport& transport, CoordinatorOptions options)
    : scenario_(scenario),
      config_(std::move(config)),
      problem_(scenario_, config_.aggregation, config_.lookahead),
      table_(table),
      transport_(transport),
      opt_(std::move(options)) {
  opt_.Validate();
  problem_.set_disturbance_levels(config_.disturbance_levels);
  scenario_toml_ = ScenarioToToml(scenario_);
  config_toml_ = TrainConfigToToml(config_);
  config_json_ = FieldsToJson(config_).dump();
  incarnation_ = static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch() /
                                            std::chrono::microseconds(1));
  next_path_ = config_.learner.first_path_id;
  sync_applied_through_ = next_path_;
  end_path_ = config_.learner.first_path_id + config_.learner.iterations;
  broadcast_version_ = table_.version();
  // The dirty-cell bitmap: 1 bit per cell, up to 2^26 cells (8 MB); larger tables
  // sort the (repeating) list instead.
  if (table_.cells() <= (std::uint64_t{1} << 26))
    dirty_mark_.assign(static_cast<std::size_t>((table_.cells() + 63) / 64), 0);
}

Coordinator::~Coordinator() = default;

double Coordinator::Now_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::int64_t Coordinator::NowUnix_ms() const {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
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
  a.mode = opt_.mode;
  transport_.publish(a);
}

void Coordinator::StartRound() {
  round_first_ = next_path_;
  round_end_ = std::min(end_path_, next_path_ + opt_.round_paths);
  round_version_ = table_.version();
  book_.Enqueue(round_first_, round_end_ - round_first_);
  next_path_ = round_end_;
}

void Coordinator::HandleRequests() {
  // Requests that rode on observation batches (HandleObservations) come first: they
  // were sent before anything taken now.
  std::vector<wire::WorkRequest>& reqs = request_buf_;
  transport_.take(reqs);
  for (const auto& r : reqs) {
    auto& w = workers_[r.worker_id];
    if (w.last_seen_s == 0.0) ++sum_.workers_seen;
    w.last_seen_s = Now_s();
    w.lost = false;
    w.table_version = r.table_version;
    if (r.needs_snapshot) {
      snapshot_requested_ = true;
      // A worker (re)joining this incarnation starts with an empty replica and
      // asks for a snapshot first. Until then, requests come from a worker still
      // serving a previous incarnation of this coordinator: a lease granted to it
      // would be thrown away when it notices the new announcement and would hold
      // its paths (in sync mode the whole round) until the lease deadline.
      w.joined = true;
    }
    if (!w.joined) continue;
    if (opt_.mode == "async") {
      // Keep a window of waiting paths a little larger than what workers can take.
      const std::uint64_t want =
          4ull * opt_.max_lease_paths * std::max<std::size_t>(1, workers_.size());
      while (next_path_ < end_path_ && book_.waiting() < want) book_.EnqueueOne(next_path_++);
    }
    const std::uint32_t n = std::min(r.credit, opt_.max_lease_paths);
    LeaseGrant g = book_.Grant(r.worker_id, n, NowUnix_ms(), opt_.lease_timeout_ms);
    if (g.path_ids.empty()) continue;
    wire::Lease lease;
    lease.run_id = opt_.run_id;
    lease.worker_id = r.worker_id;
    lease.lease_id = g.lease_id;
    lease.path_ids = g.path_ids;
    lease.table_version = opt_.mode == "sync" ? round_version_ : table_.version();
    lease.deadline_unix_ms = g.deadline_ms;
    transport_.publish(lease);
    ++sum_.leases_granted;
  }
  reqs.clear();
}

void Coordinator::HandleHeartbeats() {
  std::vector<wire::Heartbeat> beats;
  transport_.take(beats);
  for (const auto& b : beats) {
    if (b.role != "worker") continue;
    auto& w = workers_[b.sender_id];
    if (w.last_seen_s == 0.0) ++sum_.workers_seen;
    w.last_seen_s = Now_s();
    w.lost = false;
    w.table_version = b.table_version;
  }
}

void Coordinator::HandleControl() {
  std::vector<wire::Control> ctl;
  transport_.take(ctl);
  for (const auto& c : ctl) {
    // An operator tool may ask for a checkpoint now. "stop" is for workers: the
    // coordinator is stopped by a signal, so a stray sample cannot end a run.
    if (c.command == "checkpoint") MaybeCheckpoint(true);
  }
}

bool Coordinator::Validate(const wire::PathObservations& b) {
  // Cheapest checks first; nothing here allocates. Every refusal is counted by
  // reason and the path is dropped: a bad sample never reaches the table.
  if (b.cells.size() != b.values.size() || b.cells.size() > kMaxObservationsPerPath) {
    ++sum_.refused.bad_length;
    return false;
  }
  for (std::uint64_t c : b.cells)
    if (c >= table_.cells()) {
      ++sum_.refused.bad_cell;
      return false;
    }
  for (double v : b.values)
    if (!std::isfinite(v) || v < 0.0) {
      ++sum_.refused.bad_value;
      return false;
    }
  if (!std::isfinite(b.path_objective_N2) || b.path_objective_N2 < 0.0) {
    ++sum_.refused.bad_value;
    return false;
  }
  if (b.table_version > table_.version()) {
    ++sum_.refused.future_version;
    return false;
  }
  if (book_.IsDone(b.path_id)) {
    ++sum_.refused.duplicate;
    return false;
  }
  return true;
}

void Coordinator::ApplyResult(const std::string& worker_id, const wire::PathObservations& b) {
  const std::uint64_t staleness = table_.version() - std::min(table_.version(), b.table_version);
  staleness_sum_ += static_cast<double>(staleness);
  sum_.max_staleness_seen = std::max(sum_.max_staleness_seen, staleness);
  // One reused PathResult: the ingest path allocates nothing per batch once the
  // buffer has grown to the longest path (see docs/PERFORMANCE.md, ingest).
  apply_buf_.path_id = b.path_id;
  apply_buf_.objective_N2 = b.path_objective_N2;
  apply_buf_.observations.resize(b.cells.size());
  for (std::size_t i = 0; i < b.cells.size(); ++i)
    apply_buf_.observations[i] = {b.cells[i], b.values[i]};
  ApplyObservations(table_, apply_buf_, config_.learner);
  if (!dirty_mark_.empty()) {
    // Dense tables: one bit per cell keeps dirty_ free of repeats, so a delta sorts
    // only distinct cells (sorting every observation of a 20 ms period, repeats
    // included, was 15 % of the coordinator's instructions under callgrind).
    for (std::uint64_t c : b.cells) {
      std::uint64_t& word = dirty_mark_[c >> 6];
      const std::uint64_t bit = std::uint64_t{1} << (c & 63);
      if (!(word & bit)) {
        word |= bit;
        dirty_.push_back(c);
      }
    }
  } else {
    dirty_.insert(dirty_.end(), b.cells.begin(), b.cells.end());
  }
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
}

void Coordinator::HandleObservations() {
  obs_buf_.clear();
  transport_.take(obs_buf_);
  for (auto& batch : obs_buf_) {
    if (batch.paths.empty() || batch.paths.size() > kMaxPathsPerBatch) {
      ++sum_.refused.bad_length;  // one refusal for the whole sample
      continue;
    }
    if (batch.credit > 0) {  // a work request riding on the results
      wire::WorkRequest& r = request_buf_.emplace_back();
      r.run_id = batch.run_id;
      r.worker_id = batch.worker_id;
      r.credit = batch.credit;
      r.table_version = batch.table_version;
    }
    // Each path of a batch is judged on its own: one bad or stale path does not take
    // the others with it.
    for (auto& b : batch.paths) {
      if (!Validate(b)) continue;
      const bool stale = opt_.mode == "sync"
                             // Sync: only the current round's table counts, whatever the worker.
                             ? b.table_version != round_version_ || b.path_id < round_first_ ||
                                   b.path_id >= round_end_
                             : table_.version() - b.table_version > opt_.max_staleness;
      if (stale) {
        // If the sample's lease still holds the path, hand it out again now rather
        // than at the deadline; otherwise it already went back (or is done).
        book_.Release(batch.worker_id, batch.lease_id, b.path_id);
        ++sum_.refused.stale;
        continue;
      }
      if (!book_.Accept(batch.worker_id, batch.lease_id, b.path_id)) {
        ++sum_.refused.unknown_lease;
        continue;
      }
      if (opt_.mode == "sync") {
        const std::uint64_t id = b.path_id;
        round_results_.emplace(id, RoundResult{batch.worker_id, std::move(b)});
        continue;
      }
      ApplyResult(batch.worker_id, b);
      if (opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths) return;
    }
  }
}

void Coordinator::FinishRoundIfComplete() {
  if (round_results_.size() < round_end_ - round_first_) return;
  // Apply in path-id order (std::map is ordered): deterministic whatever the arrival.
  for (auto& [path, r] : round_results_) ApplyResult(r.worker_id, r.path);
  round_results_.clear();
  sync_applied_through_ = round_end_;
  BroadcastDelta(true);
  if (next_path_ < end_path_) StartRound();
  MaybeCheckpoint(false);
}

namespace {

std::uint32_t ChunkCount(std::size_t entries) {
  return static_cast<std::uint32_t>(
      std::max<std::size_t>(1, (entries + kTableChunkEntries - 1) / kTableChunkEntries));
}

// Publishes chunks [first, end) of `entries`; `ch` carries run id, kind and versions.
void PublishChunkRange(Transport& transport, const std::vector<CellEntry>& entries,
                       wire::TableChunk& ch, std::uint32_t first, std::uint32_t end) {
  for (std::uint32_t c = first; c < end; ++c) {
    ch.chunk_index = c;
    const std::size_t lo = c * kTableChunkEntries;
    const std::size_t hi = std::min(entries.size(), lo + kTableChunkEntries);
    ch.first_cell = ch.snapshot && lo < hi ? entries[lo].cell : 0;
    ch.cells.clear();
    ch.values.clear();
    ch.visits.clear();
    for (std::size_t i = lo; i < hi; ++i) {
      ch.cells.push_back(entries[i].cell);
      ch.values.push_back(entries[i].value);
      ch.visits.push_back(entries[i].visits);
    }
    transport.publish(ch);
  }
}

}  // namespace

void PublishTableChunks(Transport& transport, const std::string& run_id,
                        const std::vector<CellEntry>& entries, bool snapshot,
                        std::uint64_t from_version, std::uint64_t to_version) {
  wire::TableChunk ch;  // reused: its vectors keep their capacity from chunk to chunk
  ch.run_id = run_id;
  ch.snapshot = snapshot;
  ch.from_version = from_version;
  ch.to_version = to_version;
  ch.chunk_count = ChunkCount(entries.size());
  PublishChunkRange(transport, entries, ch, 0, ch.chunk_count);
}

PacedSnapshot::PacedSnapshot(std::vector<CellEntry> entries, std::uint64_t version,
                             std::uint32_t window_chunks, double window_timeout_s)
    : entries_(std::move(entries)),
      version_(version),
      window_(std::max<std::uint32_t>(1, window_chunks)),
      timeout_s_(window_timeout_s),
      chunk_count_(ChunkCount(entries_.size())) {}

bool PacedSnapshot::Poll(Transport& transport, const std::string& run_id, double now_s) {
  if (done()) return true;
  if (next_chunk_ > 0 && !transport.table_chunks_acknowledged()) {
    if (now_s - window_sent_s_ < timeout_s_) return false;
    ++windows_timed_out_;
  }
  chunk_.run_id = run_id;
  chunk_.snapshot = true;
  chunk_.from_version = 0;
  chunk_.to_version = version_;
  chunk_.chunk_count = chunk_count_;
  const std::uint32_t end = std::min(chunk_count_, next_chunk_ + window_);
  PublishChunkRange(transport, entries_, chunk_, next_chunk_, end);
  next_chunk_ = end;
  window_sent_s_ = now_s;
  ++windows_;
  if (done()) {
    entries_.clear();
    entries_.shrink_to_fit();
  }
  return done();
}

void Coordinator::PublishChunks(const std::vector<CellEntry>& entries, bool snapshot,
                                std::uint64_t from_version) {
  PublishTableChunks(transport_, opt_.run_id, entries, snapshot, from_version, table_.version());
}

void Coordinator::BroadcastDelta(bool force) {
  const double now = Now_s();
  if (!force && now - last_delta_s_ < opt_.delta_interval_s) return;
  last_delta_s_ = now;
  if (table_.version() == broadcast_version_) return;
  // The cells applied since the last delta, collected in ApplyResult: the cost is
  // that of the change, not of the table (ValueTable::ChangedSince scans all of a
  // dense table, 2 million cells on Case 1, which every 20 ms would take a core).
  if (dirty_mark_.empty()) {
    std::sort(dirty_.begin(), dirty_.end());
    dirty_.erase(std::unique(dirty_.begin(), dirty_.end()), dirty_.end());
  } else {
    for (std::uint64_t c : dirty_) dirty_mark_[c >> 6] &= ~(std::uint64_t{1} << (c & 63));
    // Still sorted (now without repeats, so far fewer elements): workers apply a delta
    // in cell order, which walks a dense replica forwards instead of at random.
    std::sort(dirty_.begin(), dirty_.end());
  }
  delta_buf_.clear();
  delta_buf_.reserve(dirty_.size());
  for (std::uint64_t c : dirty_) delta_buf_.push_back({c, table_.value(c), table_.visits(c)});
  dirty_.clear();
  PublishChunks(delta_buf_, false, broadcast_version_);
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

void Coordinator::CheckLiveness() {
  const double now = Now_s();
  for (auto& [id, w] : workers_) {
    if (!w.lost && now - w.last_seen_s > opt_.worker_timeout_s) {
      w.lost = true;
      ++sum_.workers_lost;
      book_.DropWorker(id);
    }
  }
  book_.ExpireLeases(NowUnix_ms());
}

void Coordinator::Progress(bool final) {
  const double now = Now_s();
  if (live_ < 0) live_ = (opt_.log_format == "text" && isatty(fileno(stderr))) ? 1 : 0;
  const double period = live_ ? std::min(0.25, opt_.progress_every_s) : opt_.progress_every_s;
  if (!final && now - last_progress_s_ < period) return;
  const double dt = now - std::max(last_progress_s_, start_s_);
  if (dt > 0 && !final) {
    // Rates over the last interval (what ETA needs; the summary has the whole-run rates).
    rate_paths_ = static_cast<double>(sum_.paths_applied - paths_at_progress_) / dt;
    rate_obs_ = static_cast<double>(sum_.observations_applied - obs_at_progress_) / dt;
  }
  last_progress_s_ = now;
  paths_at_progress_ = sum_.paths_applied;
  obs_at_progress_ = sum_.observations_applied;
  if (opt_.quiet && !final) return;
  if (!LogLevelEnabled(opt_.log_level, "info")) return;
  const double elapsed = now - start_s_;
  if (final) {
    rate_paths_ = elapsed > 0 ? static_cast<double>(sum_.paths_applied) / elapsed : 0.0;
    rate_obs_ = elapsed > 0 ? static_cast<double>(sum_.observations_applied) / elapsed : 0.0;
  }
  const std::size_t window = std::min<std::size_t>(sum_.objective_N2.size(), 200);
  double avg = 0.0;
  for (std::size_t i = sum_.objective_N2.size() - window; i < sum_.objective_N2.size(); ++i)
    avg += sum_.objective_N2[i];
  avg = window ? avg / static_cast<double>(window) : std::nan("");
  int alive = 0;
  for (const auto& [id, w] : workers_) alive += w.lost ? 0 : 1;
  const double remaining = static_cast<double>(
      config_.learner.iterations - std::min(config_.learner.iterations, sum_.paths_applied));
  const double eta = final ? 0.0 : (rate_paths_ > 0 ? remaining / rate_paths_ : std::nan(""));
  const double stale =
      sum_.paths_applied ? staleness_sum_ / static_cast<double>(sum_.paths_applied) : 0.0;
  if (opt_.log_format == "json") {
    auto num = [](double v) -> nlohmann::json {
      return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
    };
    const nlohmann::json f = {{"paths_applied", sum_.paths_applied},
                              {"paths_total", config_.learner.iterations},
                              {"paths_per_s", num(rate_paths_)},
                              {"observations_per_s", num(rate_obs_)},
                              {"objective_moving_average_kN2", num(avg * 1e-6)},
                              {"objective_window", window},
                              {"workers_alive", alive},
                              {"staleness_mean", stale},
                              {"staleness_max", sum_.max_staleness_seen},
                              {"table_version", table_.version()},
                              {"refused", sum_.refused.total()},
                              {"elapsed_s", elapsed},
                              {"eta_s", num(eta)},
                              {"final", final}};
    DistributedLog("json", opt_.log_level, "info", "coordinator", final ? "finished" : "progress",
                   "", &f);
    return;
  }
  const std::string eta_text =
      final ? fmt::format("done in {:.1f} s", elapsed)
            : (std::isfinite(eta) ? fmt::format("ETA {:.0f} s", eta) : std::string("ETA ?"));
  const std::string line = fmt::format(
      "[coordinator] {}/{} paths  {:.0f} paths/s  {:.0f} obs/s  objective(ma) {} kN^2  "
      "workers {}  staleness {:.1f}  v{}  {}",
      sum_.paths_applied, config_.learner.iterations, rate_paths_, rate_obs_,
      window ? fmt::format("{:.4g}", avg * 1e-6) : std::string("-"), alive, stale, table_.version(),
      eta_text);
  if (live_) {
    const std::size_t pad = live_width_ > line.size() ? live_width_ - line.size() : 0;
    std::fprintf(stderr, "\r%s%*s%s", line.c_str(), static_cast<int>(pad), "", final ? "\n" : "");
    live_width_ = line.size();
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

CoordinatorSummary Coordinator::Run() {
  start_s_ = Now_s();
  last_checkpoint_s_ = start_s_;
  if (opt_.mode == "sync" && round_end_ <= round_first_ && next_path_ < end_path_) StartRound();
  while (!stop_.load()) {
    const double now = Now_s();
    if (now - last_announce_s_ >= opt_.announce_interval_s) {
      Announce();
      last_announce_s_ = now;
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
    HandleHeartbeats();
    HandleControl();
    HandleObservations();
    if (opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths) break;
    if (opt_.mode == "sync") {
      FinishRoundIfComplete();
      if (opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths) break;
    } else {
      BroadcastDelta(false);
      MaybeCheckpoint(false);
    }
    if (opt_.on_applied && sum_.paths_applied != paths_offered_) {
      paths_offered_ = sum_.paths_applied;
      opt_.on_applied(table_, sum_.paths_applied);
    }
    SendSnapshot();
    HandleRequests();
    CheckLiveness();
    Progress(false);
    if (sum_.paths_applied >= config_.learner.iterations ||
        (next_path_ >= end_path_ && book_.waiting() == 0 && book_.outstanding() == 0 &&
         round_results_.empty())) {
      sum_.completed = true;
      break;
    }
    if (opt_.mode == "async" && opt_.loop_period_s > 0) {
      // Let samples gather: one pass for all of them instead of a wake-up each (the
      // doorbell stays rung, so the wait below returns at once if any came).
      const double rest = opt_.loop_period_s - (Now_s() - now);
      if (rest > 0) std::this_thread::sleep_for(std::chrono::duration<double>(rest));
    }
    transport_.wait(std::chrono::milliseconds(5));
  }
  if (!(opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths)) {
    BroadcastDelta(true);
    MaybeCheckpoint(true);
    if (sum_.completed) {
      // The transports do not wait for acknowledgements when the process ends, so a
      // single stop published just before exit can be lost; a few copies over
      // stop_linger_s reach every worker (it acts on the first, ignores the rest).
      wire::Control stop;
      stop.run_id = opt_.run_id;
      stop.command = "stop";
      const double linger_end = Now_s() + opt_.stop_linger_s;
      do {
        ++stop.sequence;
        transport_.publish(stop);
        transport_.wait(std::chrono::milliseconds(200));
      } while (Now_s() < linger_end);
    }
  }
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
  Progress(true);
  return sum_;
}

// ---- checkpoints: <dir>/checkpoint.bin, written to a temp file, fsync'ed, renamed ----

void Coordinator::MaybeCheckpoint(bool force) {
  if (opt_.checkpoint_dir.empty()) return;
  const double now = Now_s();
  const bool by_paths = opt_.checkpoint_every_paths &&
                        sum_.paths_applied - paths_at_checkpoint_ >= opt_.checkpoint_every_paths;
  if (!force && !by_paths && now - last_checkpoint_s_ < opt_.checkpoint_every_s) return;
  WriteCheckpoint();
  last_checkpoint_s_ = now;
  paths_at_checkpoint_ = sum_.paths_applied;
  ++sum_.checkpoints_written;
}

void Coordinator::WriteCheckpoint() {
  namespace fs = std::filesystem;
  fs::create_directories(opt_.checkpoint_dir);
  std::vector<CellEntry> cells;
  table_.Visited(cells);
  std::vector<std::uint64_t> pending = book_.Pending();
  // Sync: the current round is re-run whole after a resume (its results are not applied).
  std::uint64_t next = next_path_;
  if (opt_.mode == "sync") {
    // Only whole rounds are in the table; a partial round is recomputed after resume.
    next = sync_applied_through_;
    pending.clear();
  }
  nlohmann::json meta = {{"format", "hhadp-checkpoint-1"},
                         {"run_id", opt_.run_id},
                         {"scenario_hash", scenario_.hash},
                         {"config", nlohmann::json::parse(config_json_)},
                         {"mode", opt_.mode},
                         {"version", table_.version()},
                         {"next_path", next},
                         {"pending", pending},
                         {"paths_applied", sum_.paths_applied},
                         {"cells", cells.size()},
                         {"objective_N2", sum_.objective_N2}};
  const std::string header = meta.dump();
  const std::string final_path = opt_.checkpoint_dir + "/checkpoint.bin";
  const std::string tmp = final_path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write checkpoint " + tmp);
    const std::uint64_t len = header.size();
    out.write("HHADPCK1", 8);
    out.write(reinterpret_cast<const char*>(&len), sizeof len);
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    for (const auto& c : cells) {
      out.write(reinterpret_cast<const char*>(&c.cell), sizeof c.cell);
      out.write(reinterpret_cast<const char*>(&c.value), sizeof c.value);
      out.write(reinterpret_cast<const char*>(&c.visits), sizeof c.visits);
    }
    if (!out) throw std::runtime_error("short write on checkpoint " + tmp);
  }
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  std::filesystem::rename(tmp, final_path);
  const int dfd = ::open(opt_.checkpoint_dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

bool Coordinator::Resume() {
  if (opt_.checkpoint_dir.empty()) return false;
  const std::string path = opt_.checkpoint_dir + "/checkpoint.bin";
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  char magic[8];
  std::uint64_t len = 0;
  in.read(magic, 8);
  in.read(reinterpret_cast<char*>(&len), sizeof len);
  if (!in || std::string(magic, 8) != "HHADPCK1" || len > (1ull << 30))
    throw InputError(path + ": not an hhadp checkpoint (bad header)");
  std::string header(len, '\0');
  in.read(header.data(), static_cast<std::streamsize>(len));
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(header);
  } catch (const std::exception&) {
    throw InputError(path + ": corrupted checkpoint header");
  }
  if (meta.value("scenario_hash", "") != scenario_.hash)
    throw InputError(path + ": checkpoint is for another scenario (hash differs)");
  if (meta.value("mode", "") != opt_.mode)
    throw InputError(path + ": checkpoint was written in " + meta.value("mode", "?") + " mode");
  if (meta["config"].dump() != nlohmann::json::parse(config_json_).dump())
    throw InputError(path + ": checkpoint has other learner options or aggregation");
  const auto n = meta.at("cells").get<std::uint64_t>();
  for (std::uint64_t i = 0; i < n; ++i) {
    CellEntry c;
    in.read(reinterpret_cast<char*>(&c.cell), sizeof c.cell);
    in.read(reinterpret_cast<char*>(&c.value), sizeof c.value);
    in.read(reinterpret_cast<char*>(&c.visits), sizeof c.visits);
    if (!in || c.cell >= table_.cells())
      throw InputError(path + ": truncated or corrupted checkpoint");
    table_.Set(c.cell, c.value, c.visits);
  }
  // Restore the version count so staleness and replicas continue consistently.
  while (table_.version() < meta.at("version").get<std::uint64_t>()) table_.BumpVersion();
  next_path_ = meta.at("next_path").get<std::uint64_t>();
  sync_applied_through_ = next_path_;
  for (std::uint64_t p : meta.at("pending").get<std::vector<std::uint64_t>>()) book_.EnqueueOne(p);
  sum_.paths_applied = meta.at("paths_applied").get<std::uint64_t>();
  sum_.objective_N2 = meta.at("objective_N2").get<std::vector<double>>();
  paths_at_checkpoint_ = sum_.paths_applied;
  // Replicas start over from a snapshot of this incarnation (workers rejoin on the new
  // incarnation); deltas continue from the restored version.
  broadcast_version_ = table_.version();
  snapshot_requested_ = true;
  sum_.resumed = true;
  return true;
}

nlohmann::json CoordinatorSummary::ToJson() const {
  return {{"paths_applied", paths_applied},
          {"observations_applied", observations_applied},
          {"leases_granted", leases_granted},
          {"paths_reissued", paths_reissued},
          {"refused",
           {{"total", refused.total()},
            {"unknown_lease", refused.unknown_lease},
            {"duplicate", refused.duplicate},
            {"stale", refused.stale},
            {"bad_cell", refused.bad_cell},
            {"bad_value", refused.bad_value},
            {"bad_length", refused.bad_length},
            {"future_version", refused.future_version}}},
          {"transport",
           {{"received", transport.received},
            {"published", transport.published},
            {"rejected_foreign_run", transport.rejected_foreign_run},
            {"rejected_schema", transport.rejected_schema},
            {"publish_failures", transport.publish_failures}}},
          {"workers_seen", workers_seen},
          {"workers_lost", workers_lost},
          {"snapshots_sent", snapshots_sent},
          {"snapshot_windows_timed_out", snapshot_windows_timed_out},
          {"deltas_sent", deltas_sent},
          {"checkpoints_written", checkpoints_written},
          {"table_version", final_version},
          {"wall_time_s", wall_time_s},
          {"paths_per_s", paths_per_s},
          {"observations_per_s", observations_per_s},
          {"active_paths_per_s", active_paths_per_s},
          {"active_observations_per_s", active_observations_per_s},
          {"mean_staleness", mean_staleness},
          {"max_staleness_seen", max_staleness_seen},
          {"paths_by_worker", paths_by_worker},
          {"completed", completed},
          {"resumed", resumed}};
}

std::string CoordinatorSummary::Format() const {
  return fmt::format(
      "paths applied          {}\nobservations applied   {}\nwall time              {:.2f} s\n"
      "throughput             {:.1f} paths/s, {:.0f} observations/s\nleases granted         {}\n"
      "paths re-issued        {}\nrefused                {} (unknown lease {}, duplicate {}, stale "
      "{}, "
      "bad cell {}, bad value {}, bad length {}, future version {})\nworkers seen / lost    {} / "
      "{}\n"
      "staleness mean / max   {:.2f} / {}\ndeltas / snapshots     {} / {}\ncheckpoints            "
      "{}\n"
      "table version          {}\ncompleted              {}{}\n",
      paths_applied, observations_applied, wall_time_s, paths_per_s, observations_per_s,
      leases_granted, paths_reissued, refused.total(), refused.unknown_lease, refused.duplicate,
      refused.stale, refused.bad_cell, refused.bad_value, refused.bad_length,
      refused.future_version, workers_seen, workers_lost, mean_staleness, max_staleness_seen,
      deltas_sent, snapshots_sent, checkpoints_written, final_version, completed ? "yes" : "no",
      resumed ? " (resumed)" : "");
}

}  // namespace hhadp
