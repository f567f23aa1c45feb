// Benchmarks of the distributed trainer (docs/PERFORMANCE.md, "Distributed trainer").
// Prints figures; asserts nothing. Subcommands:
//
//   scaling  [--vendor V] [--paths N] [--workers 1,2,4,8] [--delta-interval-s S]
//            [--max-lease-paths P] [--local-apply 1|0] [--loop-period-s L]
//       serial Case 1 sample paths/s (in process) against an async coordinator plus K
//       worker processes over DDS, for each K: processes of this program running the
//       Coordinator and Worker of `hhadp coordinator` and `hhadp worker`, with the
//       tuning of these flags (no `hhadp` flag sets it), by default that of
//       `hhadp train --workers K`.
//   ingest   [--vendor V] [--workers K] [--paths N] [--obs-per-path M] [--batch-paths P]
//       a coordinator (in this process) fed by K synthetic worker processes that
//       answer every lease with a pre-made batch of M observations: the
//       coordinator's ingest rate in observations/s.
//   snapshot [--vendor V] [--cells C] [--table-cells T] [--storage S] [--paced 1|0]
//            [--window W]
//       one snapshot of a table with C visited cells, published as the coordinator
//       does (PacedSnapshot: windows of W = 256 chunks, the next after the previous is
//       acknowledged; --paced 0: all chunks at once, unpaced) to a receiver
//       process: time and MB/s. With T > 0 the C cells are spread over a ValueTable of
//       T addressable cells (--storage auto|dense|hash, default auto), and the snapshot
//       is collected from it as the coordinator does (ValueTable::Visited, timed and
//       included).
//
// All runs use the loopback profiles of deploy/dds (Fast DDS UDP only), a fresh run id
// and DDS domain 200 + pid % 30.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/child_process.h"
#include "common/json_archive.h"
#include "trainer/distributed/coordinator.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/train_config.h"
#include "trainer/learning/value_table.h"
#include "transport/transport.h"
#include "worker/worker.h"

namespace hhadp::bench {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kDds = std::string(HHADP_SOURCE_DIR) + "/deploy/dds";
const std::string kCase1 = std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml";

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Args {
  std::map<std::string, std::string> kv;
  std::string get(const std::string& k, const std::string& def) const {
    auto it = kv.find(k);
    return it == kv.end() ? def : it->second;
  }
};

Args Parse(int argc, char** argv, int first) {
  Args a;
  for (int i = first; i + 1 < argc; i += 2) a.kv[argv[i]] = argv[i + 1];
  return a;
}

TransportOptions Loopback(const std::string& vendor, const std::string& run, int domain,
                          TransportRole role, const std::string& name) {
  TransportOptions o;
  SelectTransport(o, vendor);
  o.domain_id = domain;
  o.run_id = run;
  o.role = role;
  o.participant_name = name;
  o.qos_profiles_file = kDds + "/qos.xml";
  if (vendor == "fastdds") {
    o.participant_profiles_file = kDds + "/fastdds-loopback.xml";
    o.participant_profile = "hhadp_loopback";
  } else {
    o.cyclone_config_uri = "file://" + kDds + "/cyclone-loopback.xml";
  }
  return o;
}

using Children = std::vector<std::unique_ptr<ChildProcess>>;

std::unique_ptr<ChildProcess> Spawn(std::vector<std::string> argv, const std::string& log) {
  return std::make_unique<ChildProcess>(std::move(argv), log);
}

// Waits for the child to end; its CPU time (user + system, all threads) in seconds.
double WaitCpu_s(ChildProcess& p) {
  p.WaitOrKill(std::chrono::hours(24));
  return p.cpu_s();
}

// Stops the children; returns their CPU time in seconds.
double Reap(Children& children) {
  for (auto& c : children) c->Signal(SIGTERM);
  double cpu_s = 0.0;
  for (auto& c : children) cpu_s += WaitCpu_s(*c);
  return cpu_s;
}

// simulate_cpu_s of the worker's JSON "finished" line in its log (0 if none).
double WorkerSimulateCpu_s(const std::string& log) {
  std::ifstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.find("\"event\":\"finished\"") == std::string::npos) continue;
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object() && j.contains("simulate_cpu_s")) return j["simulate_cpu_s"].get<double>();
  }
  return 0.0;
}

std::string RunId(const std::string& tag) {
  return fmt::format("bench-{}-{}", tag, ::getpid());
}
int Domain() {
  return 200 + static_cast<int>(::getpid() % 30);
}

// ---- scaling: serial vs 1..8 worker processes -----------------------------------------

// The coordinator of a scaling run, a process of its own (its CPU time is measured):
// Case 1, async, with the tuning of the flags; writes OUT/coordinator_summary.json.
int ScalingCoordinator(const Args& a) {
  const Scenario sc = LoadScenario(kCase1);
  TrainConfig tc = DefaultTrainConfig(sc);
  tc.learner.iterations = std::stoull(a.get("--paths", "400"));
  const LearningProblem probe(sc, tc);
  ValueTable table(TableCells(probe, tc.learner.algorithm), tc.table);
  const std::string run = a.get("--run-id", "");
  auto transport =
      MakeTransport(Loopback(a.get("--vendor", "fastdds"), run, std::stoi(a.get("--domain", "0")),
                             TransportRole::kCoordinator, "coordinator"));
  CoordinatorOptions co;
  co.run_id = run;
  co.mode = CoordinatorMode::kAsync;
  co.quiet = true;
  co.delta_interval_s = std::stod(a.get("--delta-interval-s", "0.002"));
  co.max_lease_paths = static_cast<std::uint32_t>(std::stoul(a.get("--max-lease-paths", "4")));
  co.loop_period_s = std::stod(a.get("--loop-period-s", "0.0005"));
  Coordinator coord(sc, tc, table, *transport, co);
  const CoordinatorSummary s = coord.Run();
  const std::string out = a.get("--out", "");
  std::filesystem::create_directories(out);
  std::ofstream(out + "/coordinator_summary.json") << s.ToJson().dump(2) << "\n";
  return s.completed ? 0 : 1;
}

std::atomic<Worker*> g_worker{nullptr};

// A worker of a scaling run: stops on the coordinator's stop (or SIGTERM) and prints
// its summary as one JSON line with "event": "finished".
int ScalingWorker(const Args& a) {
  WorkerOptions wo;
  wo.worker_id = a.get("--id", "w");
  wo.run_id = a.get("--run-id", "");
  wo.quiet = true;
  wo.coordinator_timeout_s = 60;
  wo.credit = static_cast<std::uint32_t>(std::stoul(a.get("--credit", "8")));
  wo.local_apply = a.get("--local-apply", "1") != "0";
  auto transport = MakeTransport(Loopback(a.get("--vendor", "fastdds"), wo.run_id,
                                          std::stoi(a.get("--domain", "0")), TransportRole::kWorker,
                                          wo.worker_id));
  Worker worker(*transport, wo);
  g_worker.store(&worker);
  struct sigaction sa {};
  sa.sa_handler = [](int) {
    if (Worker* w = g_worker.load()) w->Stop();
  };
  sigaction(SIGTERM, &sa, nullptr);
  nlohmann::ordered_json j = FieldsToJson(worker.Run());
  g_worker.store(nullptr);
  j["event"] = "finished";
  std::cout << j.dump() << std::endl;
  return 0;
}

int Scaling(const Args& a, const std::string& self) {
  const std::string vendor = a.get("--vendor", "fastdds");
  const auto paths = std::stoull(a.get("--paths", "400"));
  std::vector<int> counts;
  std::stringstream ws(a.get("--workers", "1,2,4,8"));
  for (std::string t; std::getline(ws, t, ',');) counts.push_back(std::stoi(t));
  // Defaults: the loopback settings of `hhadp train --workers N` (app/training.cpp).
  const std::string delta_s = a.get("--delta-interval-s", "0.002");
  const std::string lease_paths = a.get("--max-lease-paths", "4");
  const std::string local_apply = a.get("--local-apply", "1");
  const std::string loop_s = a.get("--loop-period-s", "0.0005");

  const Scenario sc = LoadScenario(kCase1);
  TrainConfig tc = DefaultTrainConfig(sc);
  tc.learner.iterations = paths;
  LearningProblem problem(sc, tc.aggregation, tc.lookahead);
  problem.set_disturbance_levels(tc.disturbance_levels);
  ValueTable table(TableCells(problem, tc.learner.algorithm), tc.table);
  const TrainingSummary serial = Train(problem, tc.learner, table);
  fmt::print("serial            {:8.1f} paths/s  ({} paths, {:.0f} epochs/path)\n",
             serial.paths_per_s, paths, serial.epochs_per_s / serial.paths_per_s);

  const auto tmp = std::filesystem::temp_directory_path() / RunId("scaling");
  std::filesystem::create_directories(tmp);
  for (int k : counts) {
    const std::string run = RunId(fmt::format("s{}", k));
    const std::string out = (tmp / fmt::format("k{}", k)).string();
    const std::vector<std::string> transport = {"--vendor", vendor,     "--run-id",
                                                run,        "--domain", std::to_string(Domain())};
    std::vector<std::string> c = {self,
                                  "scaling-coordinator",
                                  "--out",
                                  out,
                                  "--paths",
                                  std::to_string(paths),
                                  "--delta-interval-s",
                                  delta_s,
                                  "--max-lease-paths",
                                  lease_paths,
                                  "--loop-period-s",
                                  loop_s};
    c.insert(c.end(), transport.begin(), transport.end());
    const auto coord = Spawn(c, out + ".coordinator.log");
    Children pids;
    for (int i = 0; i < k; ++i) {
      std::vector<std::string> w = {self,
                                    "scaling-worker",
                                    "--id",
                                    fmt::format("w{}", i),
                                    "--credit",  // two leases, as train --workers N
                                    std::to_string(2 * std::stoi(lease_paths)),
                                    "--local-apply",
                                    local_apply};
      w.insert(w.end(), transport.begin(), transport.end());
      pids.push_back(Spawn(w, fmt::format("{}.w{}.log", out, i)));
    }
    const double coord_cpu_s = WaitCpu_s(*coord);
    const double workers_cpu_s = Reap(pids);
    double sim_cpu_s = 0.0;
    for (int i = 0; i < k; ++i) sim_cpu_s += WorkerSimulateCpu_s(fmt::format("{}.w{}.log", out, i));
    std::ifstream in(out + "/coordinator_summary.json");
    if (!in) {
      fmt::print("workers {:2}        failed (see {}.coordinator.log)\n", k, out);
      continue;
    }
    const auto j = nlohmann::json::parse(in);
    const double rate = j["active_paths_per_s"].get<double>();
    fmt::print(
        "workers {:2} ({})  {:8.1f} paths/s  {:5.2f}x serial  staleness mean {:.1f} max {}  "
        "wall {:.1f} s\n",
        k, vendor, rate, rate / serial.paths_per_s, j["mean_staleness"].get<double>(),
        j["max_staleness_seen"].get<std::uint64_t>(), j["wall_time_s"].get<double>());
    // The cost of distribution, independent of how fast the machine is at the moment:
    // all CPU the processes used beyond simulating paths, over the simulation itself.
    if (sim_cpu_s > 0)
      fmt::print(
          "            cpu: workers {:.1f} s (simulating paths {:.1f} s), coordinator {:.1f} s; "
          "overhead {:.2f} of the simulation\n",
          workers_cpu_s, sim_cpu_s, coord_cpu_s,
          (workers_cpu_s + coord_cpu_s - sim_cpu_s) / sim_cpu_s);
  }
  std::error_code ec;
  std::filesystem::remove_all(tmp, ec);
  return 0;
}

// ---- ingest: synthetic workers with pre-made batches ---------------------------------

int SyntheticWorker(const Args& a) {
  const std::string id = a.get("--id", "syn");
  const auto obs = std::stoull(a.get("--obs-per-path", "300"));
  const auto credit = static_cast<std::uint32_t>(std::stoul(a.get("--credit", "64")));
  // Paths per ObservationBatch sample; by default as the worker batches a lease: as many
  // paths as fit in 2048 observations (32 KB), at least one.
  const auto per_sample = std::max<std::size_t>(
      1,
      std::stoull(a.get("--batch-paths", std::to_string(std::max<std::uint64_t>(1, 2048 / obs)))));
  auto t = MakeTransport(Loopback(a.get("--vendor", "fastdds"), a.get("--run-id", ""),
                                  std::stoi(a.get("--domain", "0")), TransportRole::kWorker, id));
  std::uint64_t cells = 0;
  wire::PathObservations path;  // pre-made: only the ids change from path to path
  wire::ObservationBatch batch;
  batch.run_id = a.get("--run-id", "");
  batch.worker_id = id;
  std::vector<wire::Lease> leases;
  std::vector<wire::RunAnnouncement> anns;
  std::vector<wire::TableChunk> chunks;
  std::vector<wire::Control> ctl;
  bool asked_snapshot = false;
  auto last_request = Clock::now() - 1s;
  std::uint64_t queued = 0;
  for (;;) {
    t->wait(1ms);
    anns.clear();
    t->take(anns);
    for (const auto& an : anns)
      if (!cells) {
        cells = an.table_cells;
        std::mt19937_64 rng(std::hash<std::string>{}(id));
        path.cells.resize(obs);
        path.values.resize(obs);
        for (std::uint64_t i = 0; i < obs; ++i) {
          path.cells[i] = rng() % cells;
          path.values[i] = 1.0e6 + static_cast<double>(i);
        }
        path.path_objective_N2 = 4.0e10;
      }
    chunks.clear();
    t->take(chunks);  // deltas are part of the real load; their content is not needed
    ctl.clear();
    t->take(ctl);
    for (const auto& c : ctl)
      if (c.command == "stop") return 0;
    if (!cells) continue;
    leases.clear();
    t->take(leases);
    for (const auto& l : leases) {
      if (l.worker_id != id) continue;
      batch.lease_id = l.lease_id;
      path.table_version = l.table_version;
      batch.paths.clear();
      for (std::uint64_t p : l.path_ids) {
        path.path_id = p;
        batch.paths.push_back(path);
        if (batch.paths.size() == per_sample) {
          t->publish(batch);
          batch.paths.clear();
        }
      }
      if (!batch.paths.empty()) t->publish(batch);
      queued = 0;
    }
    if (queued == 0 || Clock::now() - last_request > 100ms) {
      wire::WorkRequest r;
      r.run_id = batch.run_id;
      r.worker_id = id;
      r.credit = credit;
      r.needs_snapshot = !asked_snapshot;  // joins the incarnation once
      asked_snapshot = true;
      t->publish(r);
      last_request = Clock::now();
      queued = credit;
    }
  }
}

int Ingest(const Args& a, const std::string& self) {
  const std::string vendor = a.get("--vendor", "fastdds");
  const int workers = std::stoi(a.get("--workers", "2"));
  const auto paths = std::stoull(a.get("--paths", "20000"));
  const std::string obs = a.get("--obs-per-path", "300");
  const std::string run = RunId("ingest-" + vendor);
  const int domain = Domain();
  const Scenario sc = LoadScenario(kCase1);
  TrainConfig tc = DefaultTrainConfig(sc);
  tc.learner.iterations = paths;
  LearningProblem probe(sc, tc.aggregation);
  ValueTable table(TableCells(probe, tc.learner.algorithm), tc.table);
  auto transport =
      MakeTransport(Loopback(vendor, run, domain, TransportRole::kCoordinator, "coord"));
  CoordinatorOptions co;
  co.run_id = run;
  co.mode = CoordinatorMode::kAsync;
  co.max_staleness = 1ull << 62;  // synthetic results are all "fresh": measure ingest only
  co.max_lease_paths = 64;
  co.lease_timeout_ms = 60000;
  co.quiet = true;
  Coordinator coord(sc, tc, table, *transport, co);
  Children pids;
  const std::string per_sample = a.get("--batch-paths", "");
  for (int i = 0; i < workers; ++i) {
    std::vector<std::string> argv = {self,
                                     "synthetic-worker",
                                     "--vendor",
                                     vendor,
                                     "--run-id",
                                     run,
                                     "--domain",
                                     std::to_string(domain),
                                     "--id",
                                     fmt::format("syn{}", i),
                                     "--obs-per-path",
                                     obs};
    if (!per_sample.empty()) argv.insert(argv.end(), {"--batch-paths", per_sample});
    pids.push_back(Spawn(argv, fmt::format("/tmp/{}-syn{}.log", run, i)));
  }
  const CoordinatorSummary s = coord.Run();
  Reap(pids);
  fmt::print(
      "ingest {:8}  {} synthetic workers, {} obs/path: {:.0f} observations/s ({:.0f} paths/s) "
      "over {:.2f} s active; refused {}, deltas {}\n",
      vendor, workers, obs, s.active_observations_per_s, s.active_paths_per_s, s.wall_time_s,
      s.refused.total(), s.deltas_sent);
  return s.completed ? 0 : 1;
}

// ---- snapshot: one table over DDS ------------------------------------------------------

int SnapshotReceiver(const Args& a) {
  auto t = MakeTransport(Loopback(a.get("--vendor", "fastdds"), a.get("--run-id", ""),
                                  std::stoi(a.get("--domain", "0")), TransportRole::kWorker,
                                  "receiver"));
  std::vector<bool> got;
  std::uint64_t have = 0, entries = 0;
  const auto give_up = Clock::now() + 300s;
  std::vector<wire::TableChunk> chunks;
  auto beat = [&](const std::string& state) {
    wire::Heartbeat hb;
    hb.run_id = a.get("--run-id", "");
    hb.sender_id = "receiver";
    hb.role = "worker";
    hb.state = state;
    hb.paths_done = have;
    hb.table_version = entries;
    t->publish(hb);
  };
  auto last_beat = Clock::now() - 1s;
  while (Clock::now() < give_up) {
    t->wait(5ms);
    chunks.clear();
    t->take(chunks);
    for (const auto& c : chunks) {
      if (got.empty()) got.assign(c.chunk_count, false);
      if (c.chunk_index < got.size() && !got[c.chunk_index]) {
        got[c.chunk_index] = true;
        ++have;
        entries += c.cells.size();
      }
    }
    const bool done = !got.empty() && have == got.size();
    if (done || Clock::now() - last_beat > 100ms) {
      beat(done ? "done" : "waiting");
      last_beat = Clock::now();
    }
    if (done) {
      for (int i = 0; i < 20; ++i) {  // heartbeats are best effort: repeat the news
        beat("done");
        std::this_thread::sleep_for(50ms);
      }
      return 0;
    }
  }
  return 1;
}

int Snapshot(const Args& a, const std::string& self) {
  const std::string vendor = a.get("--vendor", "fastdds");
  const auto cells = std::stoull(a.get("--cells", "10000000"));
  const std::string run = RunId("snap-" + vendor);
  const int domain = Domain();
  auto t = MakeTransport(Loopback(vendor, run, domain, TransportRole::kCoordinator, "coord"));
  const auto table_cells = std::stoull(a.get("--table-cells", "0"));
  std::unique_ptr<ValueTable> table;
  if (table_cells > 0) {
    if (table_cells < cells) throw std::runtime_error("--table-cells must be >= --cells");
    TableOptions o;
    o.memory_limit_mb = 16384.0;
    o.dense_max_mb = 16384.0;
    const auto storage = FromString<TableStorage>(a.get("--storage", "auto"));
    if (!storage) throw std::runtime_error("--storage must be auto, dense or hash");
    o.storage = *storage;
    table = std::make_unique<ValueTable>(table_cells, o);
    const std::uint64_t stride = table_cells / cells;  // one visited cell per stride
    std::mt19937_64 rng(5);
    for (std::uint64_t c = 0; c < cells; ++c)
      table->Set(c * stride + rng() % stride, 1.0e6 + static_cast<double>(c),
                 static_cast<std::uint32_t>(c % 97 + 1));
  }
  std::vector<CellEntry> entries(table ? 0 : cells);
  for (std::uint64_t c = 0; c < entries.size(); ++c)
    entries[c] = {c, 1.0e6 + static_cast<double>(c), static_cast<std::uint32_t>(c % 97 + 1)};
  Children rx;
  rx.push_back(Spawn({self, "snapshot-receiver", "--vendor", vendor, "--run-id", run, "--domain",
                      std::to_string(domain)},
                     fmt::format("/tmp/{}-rx.log", run)));
  std::vector<wire::Heartbeat> beats;
  auto wait_state = [&](const std::string& state, std::chrono::seconds timeout,
                        wire::Heartbeat* out) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      t->wait(5ms);
      beats.clear();
      t->take(beats);
      for (const auto& b : beats)
        if (b.sender_id == "receiver" && (state.empty() || b.state == state)) {
          if (out) *out = b;
          return true;
        }
    }
    return false;
  };
  if (!wait_state("", 30s, nullptr)) {
    fmt::print("snapshot {}: receiver not discovered\n", vendor);
    Reap(rx);
    return 1;
  }
  std::this_thread::sleep_for(500ms);  // endpoint discovery of the chunk topic
  const bool paced = a.get("--paced", "1") != "0";
  const auto window = static_cast<std::uint32_t>(
      std::stoul(a.get("--window", std::to_string(PacedSnapshot::kDefaultWindowChunks))));
  const auto t0 = Clock::now();
  double collect_s = 0.0;
  if (table) {
    table->Visited(entries);
    collect_s = Since(t0);
  }
  std::uint64_t windows = 0, timed_out = 0;
  if (paced) {
    // As the coordinator does: windows of `window` chunks, the next one when the
    // previous is acknowledged (polled every 1 ms here; the coordinator polls in its loop).
    PacedSnapshot snap(std::move(entries), 1, window);
    while (!snap.Poll(*t, run, Since(t0))) std::this_thread::sleep_for(1ms);
    windows = snap.windows();
    timed_out = snap.windows_timed_out();
  } else {
    PublishTableChunks(*t, run, entries, true, 0, 1);  // all at once (the old behaviour)
  }
  const double publish_s = Since(t0);
  wire::Heartbeat last;
  const bool ok =
      wait_state("done", std::chrono::seconds(std::stoi(a.get("--timeout-s", "120"))), &last);
  const double total_s = Since(t0);
  const double mb = static_cast<double>(cells) * 20.0 / 1e6;  // payload: cell + value + visits
  const auto chunks = (cells + kTableChunkEntries - 1) / kTableChunkEntries;
  if (ok)
    fmt::print(
        "snapshot {:8} {} cells, {} chunks, {:.0f} MB payload: published in {:.2f} s, "
        "received in {:.2f} s ({:.0f} MB/s); {}{}\n",
        vendor, cells, chunks, mb, publish_s, total_s, mb / total_s,
        table ? fmt::format("table of {} cells ({}, {:.1f} MiB), collected in {:.3f} s; ",
                            table_cells, table->dense() ? "dense" : "sparse",
                            static_cast<double>(table->bytes()) / 1048576.0, collect_s)
              : std::string(),
        paced ? fmt::format("{} windows of {} chunks, {} timed out", windows, window, timed_out)
              : std::string("unpaced"));
  else {
    wait_state("", 2s, &last);
    fmt::print(
        "snapshot {:8} {} cells: INCOMPLETE after {:.0f} s ({} of {} chunks arrived); published "
        "in {:.2f} s, {} windows, {} timed out\n",
        vendor, cells, total_s, last.paths_done, chunks, publish_s, windows, timed_out);
  }
  Reap(rx);
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace hhadp::bench

int main(int argc, char** argv) {
  using namespace hhadp::bench;
  if (argc < 2) {
    std::cerr << "usage: hhadp_bench_distributed scaling|ingest|snapshot [--option value ...]\n";
    return 2;
  }
  const std::string cmd = argv[1];
  const Args a = Parse(argc, argv, 2);
  const std::string self = std::filesystem::canonical("/proc/self/exe").string();
  try {
    if (cmd == "scaling") return Scaling(a, self);
    if (cmd == "scaling-coordinator") return ScalingCoordinator(a);
    if (cmd == "scaling-worker") return ScalingWorker(a);
    if (cmd == "ingest") return Ingest(a, self);
    if (cmd == "snapshot") return Snapshot(a, self);
    if (cmd == "synthetic-worker") return SyntheticWorker(a);
    if (cmd == "snapshot-receiver") return SnapshotReceiver(a);
  } catch (const std::exception& e) {
    std::cerr << "hhadp_bench_distributed: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "unknown subcommand " << cmd << "\n";
  return 2;
}
