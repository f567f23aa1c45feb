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

// Where a distributed run's messages go (transport/transport.h), as the command line
// gives it. DDS-Security: a directory made by deploy/security/make-certs.sh and the
// identity in it; the single-file flags override paths from the directory.
struct DdsArgs {
  DdsVendor vendor = TransportOptions{}.vendor;
  int domain_id = 0;
  std::string run_id;  // empty: a unique id per launch (coordinator, local training)
  std::string qos_file;
  std::string participant_profiles_file;
  std::string participant_profile;
  std::string cyclone_config_uri;
  std::string security_dir;
  std::string security_identity;  // empty: the role's default identity
  SecurityOptions security_files;
  bool secure() const;

  template <class A>
  void Serialize(A* a) {
    a->Visit(Doc(MakeNameValue("dds", &vendor), "DDS vendor"));
    a->Visit(Doc(MakeNameValue("domain", &domain_id), "DDS domain id (0-232; secured: 0-230)"));
    a->Visit(Doc(HHADP_NVP(run_id), "Run id, the DDS partition (default: unique per launch)"));
    a->Visit(Doc(MakeNameValue("qos", &qos_file), "QoS profiles XML (default deploy/dds/qos.xml)"));
    a->Visit(Doc(MakeNameValue("participant_profiles", &participant_profiles_file),
                 "Fast DDS participant XML"));
    a->Visit(Doc(HHADP_NVP(participant_profile), "Fast DDS participant profile name"));
    a->Visit(Doc(MakeNameValue("cyclone_config", &cyclone_config_uri),
                 "Cyclone config URI (file://... or inline XML)"));
    a->Visit(Doc(HHADP_NVP(security_dir),
                 "DDS-Security with the files of deploy/security/make-certs.sh DIR"));
    a->Visit(Doc(HHADP_NVP(security_identity),
                 "NAME of the identity in --security-dir (default: the role's)"));
    a->Visit(Doc(MakeNameValue("security_identity_ca", &security_files.identity_ca_pem),
                 "Identity CA certificate (PEM)"));
    a->Visit(Doc(MakeNameValue("security_permissions_ca", &security_files.permissions_ca_pem),
                 "Permissions CA certificate (PEM)"));
    a->Visit(Doc(MakeNameValue("security_cert", &security_files.identity_cert_pem),
                 "This participant's certificate (PEM)"));
    a->Visit(Doc(MakeNameValue("security_key", &security_files.identity_key_pem),
                 "This participant's private key (PEM)"));
    a->Visit(Doc(MakeNameValue("security_governance", &security_files.governance_p7s),
                 "Signed governance (.p7s)"));
    a->Visit(Doc(MakeNameValue("security_permissions", &security_files.permissions_p7s),
                 "Signed permissions (.p7s)"));
  }
};

// The transport options of one participant. `identity`: the certificate name when
// security_identity is empty.
TransportOptions ToTransportOptions(const DdsArgs& d, TransportRole role, const std::string& name,
                                    const std::string& identity);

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

// Ctrl-C / SIGTERM stop the coordinator or worker running in this process.
void InstallStopSignals(Coordinator* coordinator, Worker* worker);

}  // namespace hhadp::cli
