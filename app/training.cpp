#include "app/training.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "app/cyclone_loopback.h"
#include "common/child_process.h"
#include "common/error.h"
#include "common/progress.h"
#include "common/version.h"
#include "report/training_products.h"
#include "trainer/learning/table_io.h"
#include "trainer/policies/greedy_check.h"
#include "worker/worker.h"

namespace hhadp::cli {
namespace {

#if defined(HHADP_WITH_DDS)
constexpr int kDefaultWorkers = 2;
#else
constexpr int kDefaultWorkers = 0;  // no DDS in this build: serial only
#endif

std::atomic<Coordinator*> g_coordinator{nullptr};
std::atomic<Worker*> g_worker{nullptr};

void OnStopSignal(int) {
  if (auto* c = g_coordinator.load()) c->Stop();
  if (auto* w = g_worker.load()) w->Stop();
}

std::string DefaultQos() {
  for (const std::string& p : {std::string("deploy/dds/qos.xml"),
                               std::string(HHADP_SOURCE_DIR_STR) + "/deploy/dds/qos.xml"})
    if (std::filesystem::exists(p)) return p;
  return "";
}

std::string HostName() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  std::string h = host;
  for (char& c : h)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') c = '-';
  return h.empty() ? "host" : h;
}

// A run id no other launch has: host, process, start time and a random tag.
std::string UniqueRunId(const std::string& prefix) {
  std::random_device rd;
  return fmt::format("{}-{}-{}-{}-{:04x}", prefix, HostName(), getpid(), std::time(nullptr),
                     rd() & 0xffffu);
}

// The loopback settings of `train --workers N` (everything on this host): Cyclone on
// loopback (deploy/dds/cyclone-loopback.xml, compiled in), deltas every 2 ms so async
// staleness stays low, a credit of at least 8 paths and of 2 ms of simulation (cheap
// paths come 16 to a lease, enough to cover the round trip), results up to 256 paths
// behind accepted, and a 0.5 ms coordinator loop (docs/DISTRIBUTED.md "Staleness (async mode)").
void ApplyLocalPreset(TrainingRequest& r) {
  r.coordinator.mode = CoordinatorMode::kAsync;
  r.coordinator.delta_interval_s = 0.002;
  r.coordinator.max_lease_paths = 16;
  r.coordinator.max_staleness = 256;
  r.coordinator.loop_period_s = 0.0005;
  r.worker.credit = 8;
  r.worker.credit_s = 0.002;
  r.worker.coordinator_timeout_s = 60;
  // Worker threads get the stop through the in-process hub, which loses nothing, and are
  // stopped directly after the run: no stop to repeat.
  if (r.worker_threads) r.coordinator.stop_linger_s = 0;
  if (r.dds.vendor == DdsVendor::kCyclone && std::getenv("CYCLONEDDS_URI") == nullptr)
    r.dds.cyclone_config_uri = kCycloneLoopbackXml;
}

// Every field of `value` as the flags that set it (field_flags.h), for the command line
// of a local worker: the inverse of FieldFlags.
struct ToArgv {
  std::vector<std::string>* out;
  template <class T>
  void Visit(const NameValue<T>& nv) {
    const std::string flag = FlagName(nv.name);
    const T& v = *nv.value;
    if constexpr (std::is_same_v<T, bool>) {
      out->push_back(v ? flag : "--no-" + flag.substr(2));
    } else if constexpr (NamedEnum<T>) {
      out->insert(out->end(), {flag, std::string(ToString(v))});
    } else if constexpr (std::is_arithmetic_v<T>) {
      out->insert(out->end(), {flag, fmt::format("{}", v)});
    } else if (!v.empty()) {
      out->insert(out->end(), {flag, v});
    }
  }
};
template <class S>
void AppendFlags(const S& value, std::vector<std::string>& argv) {
  ToArgv a{&argv};
  Mutable(value).Serialize(&a);
}

// The last non-empty line of a log (a dead worker's last error).
std::string LastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

// The local workers of `train --workers N`, processes or threads.
class LocalPool {
 public:
  virtual ~LocalPool() = default;
  // After the coordinator's Run(): the workers stop on its stop message, or are ended.
  virtual void Finish() = 0;
  virtual bool failed() const = 0;  // no worker left: the coordinator was stopped
  virtual std::string last_error() = 0;
  virtual int restarts() const = 0;
};

// The worker processes of `train --workers N`: started, watched every 100 ms, and
// restarted (with a new worker id) when one dies, up to `restarts` times in all. When
// none is left and no restart remains, the coordinator is stopped and the run fails
// with the last worker's last error.
class LocalWorkers final : public LocalPool {
 public:
  LocalWorkers(const TrainingRequest& r, Coordinator& coordinator)
      : r_(r), coordinator_(coordinator), restarts_left_(r.worker_restarts) {
    logs_ = r.products.out.empty() ? std::filesystem::temp_directory_path().string()
                                   : r.products.out + "/logs";
    std::filesystem::create_directories(logs_);
    for (int i = 0; i < r.workers; ++i) {
      slots_.emplace_back();
      Start(static_cast<std::size_t>(i));
    }
    thread_ = std::thread([this] { Watch(); });
  }
  ~LocalWorkers() override { Finish(); }

  // No more restarts; the workers stop on the coordinator's stop message, or are ended
  // after 10 s.
  void Finish() override {
    done_.store(true);
    if (thread_.joinable()) thread_.join();
    for (auto& s : slots_)
      if (s.proc) s.proc->WaitOrKill(std::chrono::seconds(10));
  }
  bool failed() const override { return failed_.load(); }
  std::string last_error() override {
    std::lock_guard lock(mutex_);
    return last_error_;
  }
  int restarts() const override { return r_.worker_restarts - restarts_left_; }

 private:
  struct Slot {
    std::unique_ptr<ChildProcess> proc;
    std::string id, log;
    int incarnation = 0;
  };

  void Start(std::size_t i) {
    Slot& s = slots_[i];
    s.id = s.incarnation == 0 ? fmt::format("local-{}-w{}", getpid(), i + 1)
                              : fmt::format("local-{}-w{}-r{}", getpid(), i + 1, s.incarnation);
    s.log = fmt::format("{}/worker-{}.log", logs_, i + 1);
    WorkerOptions wo = r_.worker;
    wo.worker_id = s.id;
    DdsArgs d = r_.dds;
    // Worker i uses DIR/worker-<i>/ if make-certs made it, else the shared DIR/worker/.
    if (!d.security_dir.empty() && d.security_identity.empty()) {
      const std::string own = fmt::format("worker-{}", i + 1);
      d.security_identity =
          std::filesystem::exists(d.security_dir + "/" + own) ? own : std::string("worker");
    }
    std::vector<std::string> argv = {"/proc/self/exe", "--log-format",
                                     std::string(ToString(logging::Format())), "worker"};
    AppendFlags(wo, argv);
    AppendFlags(d, argv);
    ChildProcess::Options po;
    po.log_path = s.log;
    po.append_log = s.incarnation > 0;
    s.proc = std::make_unique<ChildProcess>(std::move(argv), po);
  }

  void Watch() {
    while (!done_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      int alive = 0;
      for (std::size_t i = 0; i < slots_.size() && !done_.load(); ++i) {
        Slot& s = slots_[i];
        if (s.proc->running()) {
          ++alive;
          continue;
        }
        const int code = s.proc->exit_code().value_or(-1);
        if (code == 0 || s.incarnation < 0) continue;  // stopped by the coordinator
        const std::string last = LastLine(s.proc->log());
        {
          std::lock_guard lock(mutex_);
          last_error_ = fmt::format("worker {} exited with code {}: {}", s.id, code, last);
        }
        if (restarts_left_ > 0) {
          --restarts_left_;
          logging::Event(
              "warn", "train", "worker_restart",
              fmt::format("{}; restarting it ({} restart(s) left)", last_error(), restarts_left_),
              {{"worker_id", s.id}, {"exit_code", code}, {"log", s.log}});
          ++s.incarnation;
          Start(i);
          ++alive;
        } else {
          logging::Event("error", "train", "worker_lost",
                         fmt::format("{}; no restart left", last_error()),
                         {{"worker_id", s.id}, {"exit_code", code}, {"log", s.log}});
          s.incarnation = -1;  // counted once
        }
      }
      if (alive == 0 && !done_.load()) {
        failed_.store(true);
        coordinator_.Stop();
        return;
      }
    }
  }

  const TrainingRequest& r_;
  Coordinator& coordinator_;
  int restarts_left_;
  std::string logs_;
  std::vector<Slot> slots_;
  std::atomic<bool> done_{false}, failed_{false};
  std::mutex mutex_;
  std::string last_error_;
  std::thread thread_;
};

// The workers of `train --workers N --threads`: threads of this process, each a Worker
// on its own in-process transport of `hub`, the coordinator's. A worker that throws, or
// gives up on the coordinator (coordinator_timeout_s), ends its thread; when the last one
// ends so, not told to stop by the coordinator, the coordinator is stopped and the run
// fails with the reason. No restarts: a thread's failure is this process's.
class LocalThreads final : public LocalPool {
 public:
  LocalThreads(const TrainingRequest& r, const std::shared_ptr<InProcHub>& hub,
               Coordinator& coordinator)
      : coordinator_(coordinator), alive_(r.workers) {
    for (int i = 0; i < r.workers; ++i) {
      transports_.push_back(
          MakeInProcTransport(hub, InProcOptions(r.coordinator.run_id, TransportRole::kWorker)));
      WorkerOptions wo = r.worker;
      wo.worker_id = fmt::format("thread-{}-w{}", getpid(), i + 1);
      wo.quiet = true;
      workers_.push_back(std::make_unique<Worker>(*transports_.back(), wo));
    }
    for (auto& w : workers_) threads_.emplace_back([this, w = w.get()] { RunOne(*w); });
  }
  ~LocalThreads() override { Finish(); }

  void Finish() override {
    finishing_.store(true);
    for (auto& w : workers_) w->Stop();
    for (auto& t : threads_)
      if (t.joinable()) t.join();
  }
  bool failed() const override { return failed_.load(); }
  std::string last_error() override {
    std::lock_guard lock(mutex_);
    return last_error_;
  }
  int restarts() const override { return 0; }

 private:
  void RunOne(Worker& w) {
    std::string error;
    try {
      const bool told_to_stop = w.Run().stopped_by_coordinator;
      if (!told_to_stop)
        error = "a worker gave up on the coordinator, unheard for coordinator_timeout_s";
    } catch (const std::exception& e) {
      error = e.what();
    } catch (...) {
      error = "an unknown exception";
    }
    const bool lost = !error.empty() && !finishing_.load();
    if (lost) {
      std::lock_guard lock(mutex_);
      last_error_ = error;
      logging::Event("error", "train", "worker_lost", fmt::format("worker thread: {}", error));
    }
    // The last thread ended without the coordinator's stop: nobody is left to work.
    if (--alive_ == 0 && lost) {
      failed_.store(true);
      coordinator_.Stop();
    }
  }

  Coordinator& coordinator_;
  std::atomic<int> alive_;
  std::atomic<bool> finishing_{false}, failed_{false};
  std::vector<std::unique_ptr<Transport>> transports_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::string last_error_;
};

// Lines the products print: to stdout, or as log events with --log-format json.
class ProductLog {
 public:
  explicit ProductLog(std::string source) : source_(std::move(source)) {}
  std::ostream* stream() { return json() ? &buffer_ : &std::cout; }
  void Flush() {
    if (!json()) return;
    std::istringstream lines(buffer_.str());
    for (std::string line; std::getline(lines, line);)
      if (!line.empty()) logging::Event("info", source_, "products", line);
  }

 private:
  static bool json() { return logging::Format() == LogFormat::kJson; }
  std::string source_;
  std::ostringstream buffer_;
};

void WriteProducts(const TrainingRequest& r, const LearningProblem& problem,
                   const ValueTable& table, const std::vector<double>& objective_N2,
                   std::uint64_t iterations, const nlohmann::json& extra,
                   const ConvergenceMonitor* monitor) {
  if (r.products.out.empty()) return;
  ProductOptions po;
  po.csv = r.products.csv;
  po.plots = r.products.plots;
  po.eval_trips = r.products.eval_trips;
  po.scenario_path = r.scenario_path;
  po.iterations = iterations;
  po.convergence = monitor;
  ProductLog log(r.execution == Execution::kSerial ? "train" : "coordinator");
  po.log = log.stream();
  WriteTrainingProducts(r.products.out, r.scenario, r.config, problem, table, objective_N2, extra,
                        po);
  log.Flush();
}

int RunSerial(const TrainingRequest& r, const GlobalOptions& g) {
  const LearningProblem problem(r.scenario, r.config);
  const Algorithm alg = r.config.learner.algorithm;
  const std::uint64_t cells = TableCells(problem, alg);
  const Scenario& sc = r.scenario;
  // The table size is known (and printed) before any training.
  std::cout << fmt::format("scenario               {} ({})\n", sc.name, sc.hash.substr(0, 12));
  std::cout << fmt::format("aggregation            {}\n", problem.aggregation().Summary());
  if (alg == Algorithm::kQLearning)
    std::cout << fmt::format("Q table                x {} actions = {} cells\n",
                             problem.action_count(), cells);
  ValueTable table(cells, r.config.table);
  std::cout << fmt::format(
      "table                  {} cells, {} storage, {:.1f} bytes per entry{}\n", cells,
      table.dense() ? "dense" : "hash", table.bytes_per_entry(),
      table.dense() ? fmt::format(", {:.1f} MiB", static_cast<double>(table.bytes()) / 1048576.0)
                    : fmt::format(", limit {} MiB", r.config.table.memory_limit_mb));
  std::cout << fmt::format("learner                {}, {} iterations, seed {}\n", ToString(alg),
                           r.config.learner.iterations, r.config.learner.seed);
  std::cout.flush();

  Progress bar(ProgressFor(g, "train", static_cast<long>(r.config.learner.iterations)));
  ConvergenceMonitor monitor(problem, alg, r.config.convergence, r.config.learner.iterations);
  ProgressCallback progress;
  progress.every = std::max<std::uint64_t>(1, r.config.learner.iterations / 2000);
  const auto show_convergence = [&] {
    bar.SetDetail(monitor.Status(), {{"converged", monitor.converged()},
                                     {"converged_at_path", monitor.converged_at_path()}});
  };
  progress.fn = [&](const TrainingProgress& p) {
    const bool go_on = monitor.Offer(table, p.iteration);
    show_convergence();
    bar.Update(static_cast<long>(p.iteration), p.objective_N2 * 1e-6);
    return go_on;
  };
  const TrainingSummary ts = Train(problem, r.config.learner, table, progress);
  monitor.Offer(table, ts.iterations, true);
  show_convergence();
  bar.Finish();
  std::cout << ts.Format();
  const nlohmann::json extra = {{"wall_time_s", ts.wall_time_s},
                                {"paths_per_s", ts.paths_per_s},
                                {"epochs_per_s", ts.epochs_per_s},
                                {"explored_steps", ts.explored_steps},
                                {"forced_violations", ts.forced_violations},
                                {"decision_memo_lookups", ts.memo_lookups},
                                {"decision_memo_hits", ts.memo_hits},
                                {"decision_memo_bytes", ts.memo_bytes},
                                {"execution", "serial"},
                                {"workers", 0}};
  WriteProducts(r, problem, table, ts.objective_N2, ts.iterations, extra, &monitor);
  return kExitOk;
}

int RunDistributed(const TrainingRequest& r) {
  const LearningProblem probe(r.scenario, r.config);
  const std::uint64_t cells = TableCells(probe, r.config.learner.algorithm);
  ValueTable table(cells, r.config.table);
  const CoordinatorOptions& co = r.coordinator;
  // --threads: the coordinator and its worker threads meet on an in-process hub.
  const bool threads = r.execution == Execution::kLocalWorkers && r.worker_threads;
  std::shared_ptr<InProcHub> hub;
  std::unique_ptr<Transport> transport;
  if (threads) {
    hub = MakeInProcHub();
    transport = MakeInProcTransport(hub, InProcOptions(co.run_id, TransportRole::kCoordinator));
  } else {
    transport = MakeTransport(
        ToTransportOptions(r.dds, TransportRole::kCoordinator, "coordinator", "coordinator"));
  }
  const std::string transport_name = transport->vendor();
  // "Secure" is what the participant is, not what the flags asked for: a library that
  // cannot secure it refuses to make it (transport_internal::RequireSecuritySupport).
  const bool secured = transport->secured();
  const nlohmann::ordered_json start_fields = {
      {"run_id", co.run_id},       {"dds", transport_name},
      {"domain", r.dds.domain_id}, {"secure", secured},
      {"table_cells", cells},      {"table_dense", table.dense()},
      {"mode", ToString(co.mode)}, {"paths_total", r.config.learner.iterations},
      {"workers", r.workers}};
  logging::Event(
      "info", "coordinator", "start",
      fmt::format("run {} on {} domain {}{}: table {} cells ({}, {:.1f} B/entry), {} "
                  "mode, {} iterations",
                  co.run_id, transport_name, r.dds.domain_id, secured ? " (DDS-Security)" : "",
                  cells, table.dense() ? "dense" : "hash", table.bytes_per_entry(),
                  ToString(co.mode), r.config.learner.iterations),
      start_fields);
  CoordinatorOptions opts = co;
  std::optional<ConvergenceMonitor> monitor;  // made once the coordinator's problem exists
  opts.on_applied = [&monitor](const ValueTable& t, std::uint64_t paths) {
    return monitor ? monitor->Offer(t, paths) : true;
  };
  opts.status = [&monitor] { return monitor ? monitor->Status() : std::string(); };
  Coordinator coord(r.scenario, r.config, table, *transport, opts);
  monitor.emplace(coord.problem(), r.config.learner.algorithm, r.config.convergence,
                  r.config.learner.iterations);
  if (r.resume && !coord.Resume())
    throw InputError(fmt::format("--resume: no checkpoint in {}", co.checkpoint_dir));
  InstallStopSignals(&coord, nullptr);
  std::unique_ptr<LocalPool> local;
  if (threads)
    local = std::make_unique<LocalThreads>(r, hub, coord);
  else if (r.execution == Execution::kLocalWorkers)
    local = std::make_unique<LocalWorkers>(r, coord);
  const CoordinatorSummary s = coord.Run();
  InstallStopSignals(nullptr, nullptr);
  if (local) local->Finish();
  if (s.rival_coordinator) {
    logging::Event("error", "coordinator", "rival_coordinator", s.stop_reason);
    return kExitInput;
  }
  monitor->Offer(table, s.paths_applied, true);

  const bool json = logging::Format() == LogFormat::kJson;
  if (json) {
    nlohmann::ordered_json j = s.ToJson();
    j["event"] = "summary";
    std::cout << j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace)
              << std::endl;
  } else {
    std::cout << s.Format();
  }
  if (co.faults.crash_after_paths && s.paths_applied >= co.faults.crash_after_paths &&
      !s.completed) {
    // The crash hook emulates a kill: no products, only what the checkpoints hold.
    logging::Event("error", "coordinator", "crash_hook",
                   "crash hook fired: exiting without products");
    return kExitRuntime;
  }
  if (!r.products.out.empty()) {
    nlohmann::ordered_json j = s.ToJson();
    j["hhadp_version"] = kVersion;
    j["scenario"] = r.scenario.name;
    j["scenario_hash"] = r.scenario.hash;
    j["execution"] = ToString(r.execution);
    j["mode"] = ToString(co.mode);
    j["dds"] = transport_name;
    j["run_id"] = co.run_id;
    j["iterations"] = r.config.learner.iterations;
    j["config"] = FieldsToJson(r.config);
    if (local) j["worker_restarts"] = local->restarts();
    std::filesystem::create_directories(r.products.out);
    std::ofstream(r.products.out + "/coordinator_summary.json") << j.dump(2) << "\n";
    // The same products as serial training; the coordinator's figures go into
    // summary.json's "training" object.
    nlohmann::json extra = s.ToJson();
    extra["execution"] = ToString(r.execution);
    extra["workers"] = s.workers_seen;
    extra["mode"] = ToString(co.mode);
    extra["dds"] = transport_name;
    WriteProducts(r, coord.problem(), table, s.objective_N2, s.paths_applied, extra, &*monitor);
    logging::Event("info", "coordinator", "wrote",
                   fmt::format("wrote {} (products, coordinator_summary.json)", r.products.out),
                   {{"out", r.products.out}});
  }
  if (s.completed) return kExitOk;
  if (local && local->failed())
    logging::Event("error", "train", "no_workers",
                   fmt::format("training stopped: no worker left ({})", local->last_error()));
  else if (!s.stop_reason.empty())
    logging::Event("error", "coordinator", "incomplete",
                   fmt::format("training stopped before its last path: {}", s.stop_reason));
  return kExitRuntime;
}

}  // namespace

bool DdsArgs::secure() const {
  const SecurityOptions& f = security_files;
  return !security_dir.empty() || !f.identity_ca_pem.empty() || !f.permissions_ca_pem.empty() ||
         !f.identity_cert_pem.empty() || !f.identity_key_pem.empty() || !f.governance_p7s.empty() ||
         !f.permissions_p7s.empty();
}

TransportOptions ToTransportOptions(const DdsArgs& d, TransportRole role, const std::string& name,
                                    const std::string& identity) {
  TransportOptions t;
  t.vendor = d.vendor;
  t.domain_id = d.domain_id;
  t.run_id = d.run_id;
  t.qos_profiles_file = d.qos_file.empty() ? DefaultQos() : d.qos_file;
  t.participant_profiles_file = d.participant_profiles_file;
  t.participant_profile = d.participant_profile;
  t.cyclone_config_uri = d.cyclone_config_uri;
  t.participant_name = name;
  t.role = role;
  if (d.secure()) {
    std::string id = d.security_identity.empty() ? identity : d.security_identity;
    if (id.empty()) id = name;
    SecurityOptions s;
    if (!d.security_dir.empty()) s = SecurityFromCertDir(d.security_dir, id);
    s.enabled = true;
    const SecurityOptions& f = d.security_files;
    auto over = [](std::string& dst, const std::string& src) {
      if (!src.empty()) dst = src;
    };
    over(s.identity_ca_pem, f.identity_ca_pem);
    over(s.permissions_ca_pem, f.permissions_ca_pem);
    over(s.identity_cert_pem, f.identity_cert_pem);
    over(s.identity_key_pem, f.identity_key_pem);
    over(s.governance_p7s, f.governance_p7s);
    over(s.permissions_p7s, f.permissions_p7s);
    if (t.domain_id > 230)
      throw InputError(fmt::format(
          "--domain {}: secure runs need a domain id <= 230 (the permissions of make-certs.sh "
          "cover 0-230)",
          t.domain_id));
    t.security = s;  // TransportOptions::Validate names any file that cannot be read
  }
  return t;
}

nlohmann::ordered_json TrainingRequest::ToJson() const {
  nlohmann::ordered_json j;
  j["execution"] = ToString(execution);
  j["scenario"] = {{"path", scenario_path}, {"name", scenario.name}, {"hash", scenario.hash}};
  j["config_path"] = config_path;
  j["training"] = FieldsToJson(config);
  j["products"] = FieldsToJson(products);
  if (execution != Execution::kSerial) {
    j["coordinator"] = FieldsToJson(coordinator);
    j["coordinator"]["run_id"] = coordinator.run_id;
    j["coordinator"]["checkpoint_dir"] = coordinator.checkpoint_dir;
    j["resume"] = resume;
    j["dds"] = FieldsToJson(dds);
  }
  if (execution == Execution::kLocalWorkers) {
    j["workers"] = workers;
    j["worker_threads"] = worker_threads;
    j["worker_restarts"] = worker_restarts;
    j["worker"] = FieldsToJson(worker);
  }
  return j;
}

void AddTrainingFlags(CLI::App* sub, TrainingFlags& f, Execution execution) {
  f.sub = sub;
  sub->add_option("--scenario", f.scenario, "Scenario TOML file")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--config", f.config, "Training TOML file (default: per-scenario defaults)")
      ->check(CLI::ExistingFile);
  auto* out = sub->add_option("--out", f.out, "Output directory (table, products, checkpoints)");
  if (execution != Execution::kCoordinator) out->required();
  sub->add_option("--iterations", f.iterations, "Override learner.iterations")
      ->check(CLI::PositiveNumber);
  sub->add_option("--seed", f.seed, "Override learner.seed");
  sub->add_option("--algorithm", f.algorithm, "Override learner.algorithm")
      ->check(CLI::IsMember(EnumNameList<Algorithm>()));
  sub->add_option("--memory-limit-mb", f.memory_limit_mb, "Override table.memory_limit_mb")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--csv", f.csv, "Also write DIR/value_table.csv");
  sub->add_flag("--no-plots", f.no_plots, "Skip the plots (no gnuplot needed)");
  sub->add_option("--eval-trips", f.eval_trips,
                  "Greedy trips for the policy table and the final check (default: 1 without "
                  "disturbance, 20 with)")
      ->check(CLI::NonNegativeNumber);
  f.convergence = std::make_unique<FieldFlags<ConvergenceOptions>>(sub, ConvergenceOptions{},
                                                                   "Convergence test");
  if (execution == Execution::kLocalWorkers) {
    f.workers = kDefaultWorkers;
    sub->add_option("--workers", f.workers,
                    fmt::format("Train with a local coordinator and N worker processes over DDS; "
                                "0: serial, in this process (default {})",
                                kDefaultWorkers))
        ->check(CLI::Range(0, 64));
    sub->add_flag("--threads", f.threads,
                  "Run the N workers as threads of this process, over an in-process transport "
                  "instead of DDS (one machine; no DDS flag applies)");
    sub->add_option("--worker-restarts", f.worker_restarts,
                    "Restarts of dead local workers, in all, before the run gives up (default 3)")
        ->check(CLI::Range(0, 1000));
    f.worker = std::make_unique<FieldFlags<WorkerOptions>>(sub, WorkerOptions{}, "Local workers");
  } else {
    sub->add_flag("--resume", f.resume, "Continue from the checkpoint in OUT/checkpoint");
  }
  f.coordinator =
      std::make_unique<FieldFlags<CoordinatorOptions>>(sub, CoordinatorOptions{}, "Coordinator");
  f.dds = std::make_unique<FieldFlags<DdsArgs>>(sub, DdsArgs{}, "DDS");
}

TrainingRequest ResolveTrainingRequest(const TrainingFlags& f, Execution execution) {
  TrainingRequest r;
  r.execution =
      execution == Execution::kLocalWorkers && f.workers == 0 ? Execution::kSerial : execution;
  r.scenario_path = f.scenario;
  r.config_path = f.config;
  r.scenario = LoadScenario(f.scenario);
  // Training configuration: defaults < file < flags.
  r.config =
      f.config.empty() ? DefaultTrainConfig(r.scenario) : LoadTrainConfig(f.config, r.scenario);
  if (f.given("--iterations")) r.config.learner.iterations = f.iterations;
  if (f.given("--seed")) r.config.learner.seed = f.seed;
  if (f.given("--algorithm")) r.config.learner.algorithm = *FromString<Algorithm>(f.algorithm);
  if (f.given("--memory-limit-mb")) r.config.table.memory_limit_mb = f.memory_limit_mb;
  f.convergence->ApplyTo(&r.config.convergence);
  r.config.Validate("training configuration");
  // Products.
  r.products.out = f.out;
  r.products.csv = f.csv;
  r.products.plots = !f.no_plots;
  r.products.eval_trips = f.eval_trips;
  if (r.execution == Execution::kSerial) {
    if (f.threads) throw InputError("--threads: needs --workers N with N >= 1");
    return r;
  }
  // Distributed: defaults < local preset < flags; test faults from the environment only.
  r.coordinator.faults = r.worker.faults = FaultInjectionFromEnvironment("coordinator");
  r.workers = f.workers;
  r.worker_threads = f.threads;
  r.worker_restarts = f.worker_restarts;
  r.resume = f.resume;
  f.dds->ApplyTo(&r.dds);
  if (r.execution == Execution::kLocalWorkers) ApplyLocalPreset(r);
  f.coordinator->ApplyTo(&r.coordinator);
  f.dds->ApplyTo(&r.dds);
  if (f.worker) f.worker->ApplyTo(&r.worker);
  if (r.dds.run_id.empty())
    r.dds.run_id = UniqueRunId(r.execution == Execution::kLocalWorkers ? "local" : "run");
  if (r.dds.domain_id < 0 || r.dds.domain_id > 232)
    throw InputError(fmt::format("--domain {}: must be in [0, 232]", r.dds.domain_id));
  r.coordinator.run_id = r.dds.run_id;
  r.worker.run_id = r.dds.run_id;
  if (!r.products.out.empty()) r.coordinator.checkpoint_dir = r.products.out + "/checkpoint";
  r.coordinator.Validate();
  if (r.execution == Execution::kLocalWorkers) {
    WorkerOptions w = r.worker;
    if (w.worker_id.empty()) w.worker_id = "local";
    w.Validate();
  }
  if (r.worker_threads && r.dds.secure())
    throw InputError(
        "--threads: the workers are threads of this process, with no DDS to "
        "secure; drop the --security-* flags or --threads");
  if (r.resume && r.coordinator.checkpoint_dir.empty())
    throw InputError("--resume needs --out (the checkpoint is in OUT/checkpoint)");
  return r;
}

int RunTraining(const TrainingRequest& r, const GlobalOptions& g) {
  if (r.execution == Execution::kSerial) return RunSerial(r, g);
  TrainingRequest copy = r;
  copy.coordinator.quiet = g.quiet;
  return RunDistributed(copy);
}

void InstallStopSignals(Coordinator* coordinator, Worker* worker) {
  g_coordinator.store(coordinator);
  g_worker.store(worker);
  struct sigaction sa {};
  sa.sa_handler = coordinator || worker ? OnStopSignal : SIG_DFL;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace hhadp::cli
