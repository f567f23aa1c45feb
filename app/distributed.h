#pragma once
// Arguments of the distributed-training commands (shared by `train --workers`).
#include <string>

#include "trainer/coordinator.h"
#include "transport/transport.h"
#include "worker/worker.h"

namespace hhadp::cli {

struct DdsArgs {
  std::string vendor = "fastdds";
  int domain_id = 0;
  std::string run_id = "hhadp";
  std::string qos_file;
  std::string participant_profiles_file;
  std::string participant_profile;
  std::string cyclone_config_uri;
  // DDS-Security: a directory made by deploy/security/make-certs.sh and the identity
  // (NAME/cert.pem, NAME/key.pem) in it; explicit files override single paths.
  std::string security_dir;
  std::string security_identity;   // empty: the role's default (see ResolveSecurity)
  SecurityOptions security_files;  // explicit --security-* file flags (empty: from the dir)
  bool secure() const;
};

// Log output of the distributed commands: "text" (a live line on a terminal, plain
// lines otherwise) or "json" (one JSON object per line on stderr).
struct LogArgs {
  std::string format = "text";
  std::string level = "info";
};

struct CoordinatorArgs {
  std::string scenario, config, out;
  std::uint64_t iterations = 0;  // 0: from the config
  std::uint64_t seed = 0;
  bool seed_set = false;
  bool resume = false;
  std::string algorithm;         // empty: from the config ("adp" or "qlearning")
  double memory_limit_mb = 0.0;  // > 0: overrides table.memory_limit_mb
  // Products, as `hhadp train` (trainer/products.h).
  bool csv = false;
  bool no_plots = false;
  int eval_trips = 0;  // 0: 1 without disturbance, 20 with
  // > 0: check the greedy policy every this many paths and export the last table whose
  // trips broke no rule if the final one's do (trainer/products.h LegalTableKeeper).
  std::uint64_t keep_legal_every = 0;
  CoordinatorOptions coordinator;
  DdsArgs dds;
  LogArgs log;
};

struct WorkerArgs {
  WorkerOptions worker;
  DdsArgs dds;
  LogArgs log;
};

// `identity`: the certificate name used when d.security_identity is empty.
TransportOptions ToTransportOptions(const DdsArgs& d, TransportRole role, const std::string& name,
                                    const std::string& identity = "");
int RunCoordinator(const CoordinatorArgs& a);
int RunWorker(const WorkerArgs& a);
// Coordinator in this process plus `workers` worker processes of `self`.
int RunLocalTraining(const std::string& self, const CoordinatorArgs& a, int workers);

}  // namespace hhadp::cli
