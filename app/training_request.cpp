// How a training run is asked for: the flags of `train` and `coordinator`, and their
// resolution into a TrainingRequest (defaults < training file < presets < flags).
#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "app/cyclone_loopback.h"
#include "app/training.h"
#include "common/error.h"

namespace hhadp::cli {
namespace {

#if defined(HHADP_WITH_DDS)
constexpr int kDefaultWorkers = 2;
#else
constexpr int kDefaultWorkers = 0;  // no DDS in this build: serial only
#endif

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

// The flags of `f` given on the command line that set options of a distributed run.
std::vector<std::string> DistributedFlagsGiven(const TrainingFlags& f) {
  std::vector<std::string> given = f.coordinator->GivenFlags();
  const auto append = [&given](std::vector<std::string> more) {
    given.insert(given.end(), more.begin(), more.end());
  };
  if (f.worker) append(f.worker->GivenFlags());
  append(f.dds->GivenFlags());
  for (const char* flag : {"--threads", "--worker-restarts"})
    if (f.sub->get_option_no_throw(flag) && f.given(flag)) given.emplace_back(flag);
  return given;
}

// A flag given for another execution or mode than the request's changes nothing the user
// asked for: it is refused in one line rather than ignored.
void RefuseFlagsThatDoNotApply(const TrainingFlags& f, const TrainingRequest& r) {
  const auto refuse = [](const std::string& flag, const std::string& why) {
    throw InputError(fmt::format("{}: {}", flag, why));
  };
  if (r.execution == Execution::kSerial) {
    const std::vector<std::string> given = DistributedFlagsGiven(f);
    if (!given.empty())
      refuse(given.front(),
             "does not apply to serial training (--workers 0); drop it or give --workers N");
    return;
  }
  if (r.worker_threads) {
    for (const std::string& flag : f.dds->GivenFlags())
      if (flag != "--run-id")
        refuse(flag,
               "the workers are threads of this process (--threads), with no DDS; drop it or "
               "--threads");
    if (f.given("--worker-restarts"))
      refuse("--worker-restarts", "worker threads are not restarted (--threads)");
  }
  if (f.worker && f.worker->given("worker_id"))
    refuse("--worker-id", "local workers are named by the run (local-PID-wN, thread-PID-wN)");
  const bool sync = r.coordinator.mode == CoordinatorMode::kSync;
  if (!sync && f.coordinator->given("round_paths"))
    refuse("--round-paths", "applies to sync mode only; this run is async (--mode sync)");
  if (sync && f.coordinator->given("max_staleness"))
    refuse("--max-staleness", "applies to async mode only; this run is sync (--mode async)");
  if (r.products.out.empty())  // a coordinator's
    for (const char* flag : {"--csv", "--no-plots", "--eval-trips"})
      if (f.given(flag)) refuse(flag, "a coordinator without --out writes no products");
}

// The distributed part of the request: defaults < local preset < flags; test faults from
// the environment only.
void ResolveDistributed(const TrainingFlags& f, TrainingRequest& r) {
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
  RefuseFlagsThatDoNotApply(f, r);
  if (r.dds.run_id.empty())
    r.dds.run_id = UniqueRunId(r.execution == Execution::kLocalWorkers ? "local" : "run");
  if (!r.worker_threads) r.dds.Validate();
  r.coordinator.run_id = r.dds.run_id;
  r.worker.run_id = r.dds.run_id;
  if (!r.products.out.empty()) r.coordinator.checkpoint_dir = r.products.out + "/checkpoint";
  r.coordinator.Validate();
  if (r.execution == Execution::kLocalWorkers) {
    WorkerOptions w = r.worker;
    if (w.worker_id.empty()) w.worker_id = "local";
    w.Validate();
  }
  if (r.resume && r.coordinator.checkpoint_dir.empty())
    throw InputError("--resume needs --out (the checkpoint is in OUT/checkpoint)");
}

}  // namespace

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
                  "instead of DDS (one machine; no DDS flag but --run-id applies)");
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
    RefuseFlagsThatDoNotApply(f, r);
    return r;
  }
  ResolveDistributed(f, r);
  return r;
}

}  // namespace hhadp::cli
