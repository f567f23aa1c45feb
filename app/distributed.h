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
};

struct CoordinatorArgs {
  std::string scenario, config, out;
  std::uint64_t iterations = 0;  // 0: from the config
  std::uint64_t seed = 0;
  bool seed_set = false;
  bool resume = false;
  // Products, as `hhadp train` (trainer/products.h).
  bool csv = false;
  bool no_plots = false;
  int eval_trips = 0;  // 0: 1 without disturbance, 20 with
  CoordinatorOptions coordinator;
  DdsArgs dds;
};

struct WorkerArgs {
  WorkerOptions worker;
  DdsArgs dds;
};

TransportOptions ToTransportOptions(const DdsArgs& d, TransportRole role, const std::string& name);
int RunCoordinator(const CoordinatorArgs& a);
int RunWorker(const WorkerArgs& a);
// Coordinator in this process plus `workers` worker processes of `self`.
int RunLocalTraining(const std::string& self, const CoordinatorArgs& a, int workers);

}  // namespace hhadp::cli
