#pragma once
// The one way a training run is set up and run, whatever command asks for it:
//
//   flags (TrainingFlags, added to `train` and `coordinator`)
//     -> ResolveTrainingRequest: defaults < training file < presets < flags
//     -> TrainingRequest (printed whole by --dry-run)
//     -> RunTraining: serial in this process, a coordinator here with N local worker
//        processes, or a coordinator over DDS for workers anywhere; then the products
//        (report/training_products.h), the same for every execution.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "app/dds_args.h"
#include "app/field_flags.h"
#include "common/enum_names.h"
#include "common/name_value.h"
#include "common/scenario.h"
#include "trainer/distributed/coordinator.h"
#include "trainer/learning/train_config.h"
#include "transport/transport.h"
#include "worker/worker.h"

namespace hhadp::cli {

enum class Execution {
  kSerial,        // `train --workers 0`: Algorithm 1 in this process, bit-reproducible
  kLocalWorkers,  // `train --workers N`: a coordinator here, N worker processes of this binary
  kCoordinator,   // `coordinator`: the table of a run whose workers join from anywhere
};
inline constexpr EnumNameTable<Execution, 3> kExecutionNames{
    {{Execution::kSerial, "serial"},
     {Execution::kLocalWorkers, "local_workers"},
     {Execution::kCoordinator, "coordinator"}}};
constexpr const auto& EnumNames(Execution) {
  return kExecutionNames;
}

// What a run writes besides the table (report/training_products.h).
struct ProductSettings {
  std::string out;  // empty: no products (a coordinator run for its checkpoints only)
  bool csv = false;
  bool plots = true;
  int eval_trips = 0;  // greedy trips of the check; 0: 1 without disturbance, 20 with

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(out));
    a->Visit(HHADP_NVP(csv));
    a->Visit(HHADP_NVP(plots));
    a->Visit(HHADP_NVP(eval_trips));
  }
};

// Everything a training run needs, resolved.
struct TrainingRequest {
  Execution execution = Execution::kSerial;
  std::string scenario_path;
  std::string config_path;  // empty: DefaultTrainConfig(scenario)
  Scenario scenario;
  TrainConfig config;
  ProductSettings products;
  // Distributed executions.
  CoordinatorOptions coordinator;
  WorkerOptions worker;         // of the local workers
  int workers = 0;              // local workers
  bool worker_threads = false;  // local workers as threads over an in-process transport
  int worker_restarts = 3;      // local worker processes: restarts of a dead one, in all
  DdsArgs dds;
  bool resume = false;

  // The whole request: what --dry-run prints.
  nlohmann::ordered_json ToJson() const;
};

// The flags of `train` and `coordinator`, and what the user gave.
struct TrainingFlags {
  std::string scenario, config, out;
  std::uint64_t iterations = 0, seed = 0;
  std::string algorithm;
  double memory_limit_mb = 0.0;
  bool csv = false, no_plots = false, resume = false;
  int eval_trips = 0;
  int workers = 0;
  bool threads = false;
  int worker_restarts = 3;
  CLI::App* sub = nullptr;
  std::unique_ptr<FieldFlags<ConvergenceOptions>> convergence;
  std::unique_ptr<FieldFlags<CoordinatorOptions>> coordinator;
  std::unique_ptr<FieldFlags<WorkerOptions>> worker;
  std::unique_ptr<FieldFlags<DdsArgs>> dds;
  bool given(const std::string& flag) const { return sub->count(flag) > 0; }
};

// Adds the flags of a training command to `sub`. `execution` decides which: `train`
// (serial or local workers) gets --workers; `coordinator` gets --resume and the
// checkpoint flags.
void AddTrainingFlags(CLI::App* sub, TrainingFlags& flags, Execution execution);

// The request the flags describe. `train` passes kLocalWorkers (kSerial is chosen by
// --workers 0). Throws InputError naming the bad value.
TrainingRequest ResolveTrainingRequest(const TrainingFlags& flags, Execution execution);

// Runs the request and writes its products. Returns the process exit code.
int RunTraining(const TrainingRequest& request, const GlobalOptions& global);

}  // namespace hhadp::cli
