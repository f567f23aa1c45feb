// A training run (app/training.h): serial in this process, or a coordinator with its local
// workers (app/local_workers.h) or with workers anywhere; then its products. How a run is
// asked for: app/training_request.cpp.
#include "app/training.h"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include <fmt/format.h>

#include "app/local_workers.h"
#include "app/stop_signals.h"
#include "common/error.h"
#include "common/progress.h"
#include "common/version.h"
#include "report/training_products.h"
#include "trainer/learning/table_io.h"
#include "trainer/policies/greedy_check.h"
#include "worker/worker.h"

namespace hhadp::cli {
namespace {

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
  // The greedy trips of the final table: policy.csv, the greedy trajectory and the check.
  const GreedyRun greedy = RunGreedy(problem, table, r.config.learner.algorithm,
                                     GreedyTrips(r.scenario, r.products.eval_trips), true);
  ProductOptions po;
  po.csv = r.products.csv;
  po.plots = r.products.plots;
  po.scenario_path = r.scenario_path;
  po.iterations = iterations;
  po.convergence = monitor;
  ProductLog log(r.execution == Execution::kSerial ? "train" : "coordinator");
  po.log = log.stream();
  WriteTrainingProducts(r.products.out, r.scenario, r.config, problem, table, greedy, objective_N2,
                        extra, po);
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

// The coordinator's transport: the in-process hub of its worker threads (made into
// `hub`) with --threads, else DDS.
std::unique_ptr<Transport> CoordinatorTransport(const TrainingRequest& r,
                                                std::shared_ptr<InProcHub>* hub) {
  if (r.execution == Execution::kLocalWorkers && r.worker_threads) {
    *hub = MakeInProcHub();
    return MakeInProcTransport(*hub,
                               InProcOptions(r.coordinator.run_id, TransportRole::kCoordinator));
  }
  return MakeTransport(
      ToTransportOptions(r.dds, TransportRole::kCoordinator, "coordinator", "coordinator"));
}

void LogCoordinatorStart(const TrainingRequest& r, const Transport& transport,
                         const ValueTable& table) {
  const CoordinatorOptions& co = r.coordinator;
  // "Secure" is what the participant is, not what the flags asked for: a library that
  // cannot secure it refuses to make it (transport_internal::RequireSecuritySupport).
  const bool secured = transport.secured();
  const std::string name = transport.vendor();
  const nlohmann::ordered_json fields = {
      {"run_id", co.run_id},          {"dds", name},
      {"domain", r.dds.domain_id},    {"secure", secured},
      {"table_cells", table.cells()}, {"table_dense", table.dense()},
      {"mode", ToString(co.mode)},    {"paths_total", r.config.learner.iterations},
      {"workers", r.workers}};
  logging::Event(
      "info", "coordinator", "start",
      fmt::format("run {} on {} domain {}{}: table {} cells ({}, {:.1f} B/entry), {} "
                  "mode, {} iterations",
                  co.run_id, name, r.dds.domain_id, secured ? " (DDS-Security)" : "", table.cells(),
                  table.dense() ? "dense" : "hash", table.bytes_per_entry(), ToString(co.mode),
                  r.config.learner.iterations),
      fields);
}

// The coordinator's summary on stdout: one JSON event with --log-format json, else lines.
void PrintSummary(const CoordinatorSummary& s) {
  if (logging::Format() == LogFormat::kJson) {
    nlohmann::ordered_json j = s.ToJson();
    j["event"] = "summary";
    std::cout << j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace)
              << std::endl;
  } else {
    std::cout << s.Format();
  }
}

// What a distributed run writes to --out: coordinator_summary.json, and the products of
// every training run with the coordinator's figures in summary.json's "training" object.
void WriteDistributedProducts(const TrainingRequest& r, const Coordinator& coord,
                              const ValueTable& table, const CoordinatorSummary& s,
                              const std::string& transport_name, const LocalPool* local,
                              const ConvergenceMonitor& monitor) {
  nlohmann::ordered_json j = s.ToJson();
  j["hhadp_version"] = kVersion;
  j["scenario"] = r.scenario.name;
  j["scenario_hash"] = r.scenario.hash;
  j["execution"] = ToString(r.execution);
  j["mode"] = ToString(r.coordinator.mode);
  j["dds"] = transport_name;
  j["run_id"] = r.coordinator.run_id;
  j["iterations"] = r.config.learner.iterations;
  j["config"] = FieldsToJson(r.config);
  if (local) j["worker_restarts"] = local->restarts();
  std::filesystem::create_directories(r.products.out);
  std::ofstream(r.products.out + "/coordinator_summary.json") << j.dump(2) << "\n";
  nlohmann::json extra = s.ToJson();
  extra["execution"] = ToString(r.execution);
  extra["workers"] = s.workers_seen;
  extra["mode"] = ToString(r.coordinator.mode);
  extra["dds"] = transport_name;
  WriteProducts(r, coord.problem(), table, s.objective_N2, s.paths_applied, extra, &monitor);
  logging::Event("info", "coordinator", "wrote",
                 fmt::format("wrote {} (products, coordinator_summary.json)", r.products.out),
                 {{"out", r.products.out}});
}

// The exit code of a run that has ended, with the line that says why it did not complete.
int DistributedExitCode(const CoordinatorSummary& s, LocalPool* local) {
  if (s.completed) return kExitOk;
  if (local && local->failed())
    logging::Event("error", "train", "no_workers",
                   fmt::format("training stopped: no worker left ({})", local->last_error()));
  else if (!s.stop_reason.empty())
    logging::Event("error", "coordinator", "incomplete",
                   fmt::format("training stopped before its last path: {}", s.stop_reason));
  return kExitRuntime;
}

int RunDistributed(const TrainingRequest& r) {
  const LearningProblem probe(r.scenario, r.config);
  ValueTable table(TableCells(probe, r.config.learner.algorithm), r.config.table);
  std::shared_ptr<InProcHub> hub;  // --threads: the coordinator's and its workers'
  const std::unique_ptr<Transport> transport = CoordinatorTransport(r, &hub);
  LogCoordinatorStart(r, *transport, table);
  CoordinatorOptions opts = r.coordinator;
  std::optional<ConvergenceMonitor> monitor;  // made once the coordinator's problem exists
  opts.on_applied = [&monitor](const ValueTable& t, std::uint64_t paths) {
    return monitor ? monitor->Offer(t, paths) : true;
  };
  opts.status = [&monitor] { return monitor ? monitor->Status() : std::string(); };
  Coordinator coord(r.scenario, r.config, table, *transport, opts);
  monitor.emplace(coord.problem(), r.config.learner.algorithm, r.config.convergence,
                  r.config.learner.iterations);
  if (r.resume && !coord.Resume())
    throw InputError(fmt::format("--resume: no checkpoint in {}", opts.checkpoint_dir));
  InstallStopSignals(&coord, nullptr);
  std::unique_ptr<LocalPool> local;
  if (r.execution == Execution::kLocalWorkers) local = StartLocalWorkers(r, coord, hub);
  const CoordinatorSummary s = coord.Run();
  InstallStopSignals(nullptr, nullptr);
  if (local) local->Finish();
  if (s.rival_coordinator) {
    logging::Event("error", "coordinator", "rival_coordinator", s.stop_reason);
    return kExitInput;
  }
  monitor->Offer(table, s.paths_applied, true);
  PrintSummary(s);
  const std::uint64_t crash_after = r.coordinator.faults.crash_after_paths;
  if (crash_after && s.paths_applied >= crash_after && !s.completed) {
    // The crash fault emulates a kill: no products, only what the checkpoints hold.
    logging::Event("error", "coordinator", "crash_hook",
                   "crash hook fired: exiting without products");
    return kExitRuntime;
  }
  if (!r.products.out.empty())
    WriteDistributedProducts(r, coord, table, s, transport->vendor(), local.get(), *monitor);
  return DistributedExitCode(s, local.get());
}

}  // namespace

int RunTraining(const TrainingRequest& r, const GlobalOptions& g) {
  if (r.execution == Execution::kSerial) return RunSerial(r, g);
  TrainingRequest copy = r;
  copy.coordinator.quiet = g.quiet;
  return RunDistributed(copy);
}

}  // namespace hhadp::cli
