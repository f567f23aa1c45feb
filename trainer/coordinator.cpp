#include "trainer/coordinator.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"

namespace hhadp {
namespace {

constexpr std::size_t kDeltaChunkEntries = 2000;  // 2000 × 20 B ≈ 40 KB < 64 KB per sample
constexpr std::size_t kMaxObservationsPerPath = 100000;

PathResult ToPathResult(const wire::ObservationBatch& b) {
  PathResult r;
  r.path_id = b.path_id;
  r.objective_N2 = b.path_objective_N2;
  r.observations.reserve(b.cells.size());
  for (size_t i = 0; i < b.cells.size(); ++i) r.observations.push_back({b.cells[i], b.values[i]});
  return r;
}

}  // namespace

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
}

Coordinator::Coordinator(const Scenario& scenario, TrainConfig config, ValueTable& table,
                         Transport& transport, CoordinatorOptions options)
    : scenario_(scenario),
      config_(std::move(config)),
      problem_(scenario_, config_.aggregation),
      table_(table),
      transport_(transport),
      opt_(std::move(options)) {
  opt_.Validate();
  problem_.set_disturbance_levels(config_.disturbance_levels);
  scenario_toml_ = ScenarioToToml(scenario_);
  config_toml_ = TrainConfigToToml(config_);
  config_json_ = ToJson(config_).dump();
  incarnation_ = static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch() /
                                            std::chrono::microseconds(1));
  next_path_ = config_.learner.first_path_id;
  sync_applied_through_ = next_path_;
  end_path_ = config_.learner.first_path_id + config_.learner.iterations;
  broadcast_version_ = table_.version();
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
  std::vector<wire::WorkRequest> reqs;
  transport_.take(reqs);
  for (const auto& r : reqs) {
    auto& w = workers_[r.worker_id];
    if (w.last_seen_s == 0.0) ++sum_.workers_seen;
    w.last_seen_s = Now_s();
    w.lost = false;
    w.table_version = r.table_version;
    if (r.needs_snapshot) snapshot_requested_ = true;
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

bool Coordinator::Validate(const wire::ObservationBatch& b) {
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

void Coordinator::ApplyResult(const wire::ObservationBatch& b) {
  const std::uint64_t staleness = table_.version() - std::min(table_.version(), b.table_version);
  staleness_sum_ += static_cast<double>(staleness);
  sum_.max_staleness_seen = std::max(sum_.max_staleness_seen, staleness);
  ApplyObservations(table_, ToPathResult(b), config_.learner);
  ++sum_.paths_applied;
  sum_.observations_applied += b.cells.size();
  sum_.objective_N2.push_back(b.path_objective_N2);
}

void Coordinator::HandleObservations() {
  obs_buf_.clear();
  transport_.take(obs_buf_);
  for (auto& b : obs_buf_) {
    if (!Validate(b)) continue;
    if (opt_.mode == "sync") {
      if (b.table_version != round_version_ || b.path_id < round_first_ ||
          b.path_id >= round_end_) {
        // Computed on another round's table: refuse; the path stays leased and is
        // re-issued when its lease expires (or is still waiting for its holder).
        ++sum_.refused.stale;
        continue;
      }
      if (!book_.Accept(b.worker_id, b.path_id)) {
        ++sum_.refused.unknown_lease;
        continue;
      }
      round_results_.emplace(b.path_id, std::move(b));
      continue;
    }
    if (table_.version() - b.table_version > opt_.max_staleness) {
      if (book_.Accept(b.worker_id, b.path_id)) book_.Requeue(b.path_id);
      ++sum_.refused.stale;
      continue;
    }
    if (!book_.Accept(b.worker_id, b.path_id)) {
      ++sum_.refused.unknown_lease;
      continue;
    }
    ApplyResult(b);
    if (opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths) return;
  }
}

void Coordinator::FinishRoundIfComplete() {
  if (round_results_.size() < round_end_ - round_first_) return;
  // Apply in path-id order (std::map is ordered): deterministic whatever the arrival.
  for (auto& [path, b] : round_results_) ApplyResult(b);
  round_results_.clear();
  sync_applied_through_ = round_end_;
  BroadcastDelta(true);
  if (next_path_ < end_path_) StartRound();
  MaybeCheckpoint(false);
}

void Coordinator::PublishChunks(const std::vector<CellEntry>& entries, bool snapshot,
                                std::uint64_t from_version) {
  const auto chunks = static_cast<std::uint32_t>(
      std::max<std::size_t>(1, (entries.size() + kDeltaChunkEntries - 1) / kDeltaChunkEntries));
  for (std::uint32_t c = 0; c < chunks; ++c) {
    wire::TableChunk ch;
    ch.run_id = opt_.run_id;
    ch.snapshot = snapshot;
    ch.from_version = from_version;
    ch.to_version = table_.version();
    ch.chunk_index = c;
    ch.chunk_count = chunks;
    const std::size_t lo = c * kDeltaChunkEntries;
    const std::size_t hi = std::min(entries.size(), lo + kDeltaChunkEntries);
    for (std::size_t i = lo; i < hi; ++i) {
      ch.cells.push_back(entries[i].cell);
      ch.values.push_back(entries[i].value);
      ch.visits.push_back(entries[i].visits);
    }
    transport_.publish(ch);
  }
}

void Coordinator::BroadcastDelta(bool force) {
  const double now = Now_s();
  if (!force && now - last_delta_s_ < opt_.delta_interval_s) return;
  last_delta_s_ = now;
  if (table_.version() == broadcast_version_) return;
  std::vector<CellEntry> changed;
  table_.ChangedSince(broadcast_version_, changed);
  PublishChunks(changed, false, broadcast_version_);
  ++sum_.deltas_sent;
  broadcast_version_ = table_.version();
}

void Coordinator::SendSnapshot() {
  const double now = Now_s();
  if (!snapshot_requested_ || now - last_snapshot_s_ < 0.5) return;
  snapshot_requested_ = false;
  last_snapshot_s_ = now;
  BroadcastDelta(true);  // the snapshot must not skip changes not yet broadcast
  std::vector<CellEntry> all;
  table_.Visited(all);
  PublishChunks(all, true, 0);
  ++sum_.snapshots_sent;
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
  if (!final && now - last_progress_s_ < opt_.progress_every_s) return;
  last_progress_s_ = now;
  if (opt_.quiet && !final) return;
  const double elapsed = now - start_s_;
  const double rate = elapsed > 0 ? static_cast<double>(sum_.paths_applied) / elapsed : 0.0;
  const double obs_rate =
      elapsed > 0 ? static_cast<double>(sum_.observations_applied) / elapsed : 0.0;
  const std::size_t window = std::min<std::size_t>(sum_.objective_N2.size(), 200);
  double avg = 0.0;
  for (std::size_t i = sum_.objective_N2.size() - window; i < sum_.objective_N2.size(); ++i)
    avg += sum_.objective_N2[i];
  avg = window ? avg / static_cast<double>(window) : 0.0;
  int alive = 0;
  for (const auto& [id, w] : workers_) alive += w.lost ? 0 : 1;
  const double remaining = static_cast<double>(
      config_.learner.iterations - std::min(config_.learner.iterations, sum_.paths_applied));
  const double eta = rate > 0 ? remaining / rate : 0.0;
  const double stale =
      sum_.paths_applied ? staleness_sum_ / static_cast<double>(sum_.paths_applied) : 0.0;
  std::cerr << fmt::format(
      "[coordinator] {}/{} paths  {:.0f} paths/s  {:.0f} obs/s  objective(ma) {:.4g} kN^2  "
      "workers {}  staleness {:.1f}  v{}  ETA {:.0f} s\n",
      sum_.paths_applied, config_.learner.iterations, rate, obs_rate, avg * 1e-6, alive, stale,
      table_.version(), eta);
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
    HandleObservations();
    if (opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths) break;
    if (opt_.mode == "sync") {
      FinishRoundIfComplete();
      if (opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths) break;
    } else {
      BroadcastDelta(false);
      MaybeCheckpoint(false);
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
    transport_.wait(std::chrono::milliseconds(5));
  }
  if (!(opt_.crash_after_paths && sum_.paths_applied >= opt_.crash_after_paths)) {
    BroadcastDelta(true);
    if (sum_.completed) {
      wire::Control stop;
      stop.run_id = opt_.run_id;
      stop.sequence = 1;
      stop.command = "stop";
      transport_.publish(stop);
    }
    MaybeCheckpoint(true);
  }
  sum_.wall_time_s = Now_s() - start_s_;
  sum_.paths_per_s =
      sum_.wall_time_s > 0 ? static_cast<double>(sum_.paths_applied) / sum_.wall_time_s : 0;
  sum_.observations_per_s =
      sum_.wall_time_s > 0 ? static_cast<double>(sum_.observations_applied) / sum_.wall_time_s : 0;
  sum_.mean_staleness =
      sum_.paths_applied ? staleness_sum_ / static_cast<double>(sum_.paths_applied) : 0;
  sum_.final_version = table_.version();
  sum_.paths_reissued = book_.stats().reissued_paths;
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
  broadcast_version_ = 0;  // replicas must reload: ask them via a new incarnation
  snapshot_requested_ = true;
  sum_.resumed = true;
  return true;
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
