// `hhadp coordinator` and `hhadp worker`: the distributed trainer over DDS, for runs
// whose workers join from any host (docs/DISTRIBUTED.md, docs/DEPLOY.md).
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "app/cli.h"
#include "app/stop_signals.h"
#include "app/training.h"
#include "common/progress.h"
#include "worker/worker.h"

namespace hhadp::cli {
namespace {

struct WorkerFlags {
  std::unique_ptr<FieldFlags<WorkerOptions>> worker;
  std::unique_ptr<FieldFlags<DdsArgs>> dds;
};

int RunWorker(WorkerOptions wo, const DdsArgs& d) {
  if (wo.worker_id.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof host - 1);
    wo.worker_id = fmt::format("{}-{}", host, getpid());
  }
  wo.run_id = d.run_id;
  // The certificate: --security-identity, else DIR/<worker id>/ if it exists, else "worker".
  std::string identity = "worker";
  if (!d.security_dir.empty() && std::filesystem::exists(d.security_dir + "/" + wo.worker_id))
    identity = wo.worker_id;
  auto transport =
      MakeTransport(ToTransportOptions(d, TransportRole::kWorker, wo.worker_id, identity));
  Worker worker(*transport, wo);
  InstallStopSignals(nullptr, &worker);
  const WorkerSummary s = worker.Run();
  InstallStopSignals(nullptr, nullptr);
  if (!wo.quiet)
    logging::Event("info", "worker " + wo.worker_id, "finished",
                   fmt::format("{} paths, {} observations in {} samples, {} leases, {} deltas, {} "
                               "snapshots, {} reconnects, {:.1f} s",
                               s.paths_done, s.observations_sent, s.batches_sent, s.leases_received,
                               s.deltas_applied, s.snapshots_applied, s.reconnects, s.wall_time_s),
                   FieldsToJson(s));
  return kExitOk;
}

}  // namespace

RunFn SetupCoordinator(CLI::App& app, GlobalOptions& g) {
  auto f = std::make_shared<TrainingFlags>();
  CLI::App* sub =
      app.add_subcommand("coordinator", "Run the value table of a distributed training run");
  sub->footer(
      "Example: hhadp coordinator --scenario scenarios/case1.toml --run-id r1 --dds fastdds "
      "--mode async --out runs/r1\n  then on any host: hhadp worker --run-id r1 --dds fastdds");
  AddTrainingFlags(sub, *f, Execution::kCoordinator);
  AddDryRunFlag(sub, g, "the resolved run (scenario, training file, coordinator, DDS) as JSON");
  return [f, &g]() {
    const TrainingRequest r = ResolveTrainingRequest(*f, Execution::kCoordinator);
    if (g.dry_run) {
      std::cout << r.ToJson().dump(2) << "\n";
      return kExitOk;
    }
    return RunTraining(r, g);
  };
}

RunFn SetupWorker(CLI::App& app, GlobalOptions& g) {
  auto f = std::make_shared<WorkerFlags>();
  CLI::App* sub =
      app.add_subcommand("worker", "Simulate sample paths for a coordinator found by discovery");
  sub->footer(
      "Without --run-id the worker joins the first run it hears announced.\n"
      "Example: hhadp worker --dds cyclone --run-id r1");
  f->worker = std::make_unique<FieldFlags<WorkerOptions>>(sub, WorkerOptions{}, "Worker");
  f->dds = std::make_unique<FieldFlags<DdsArgs>>(sub, DdsArgs{}, "DDS");
  AddDryRunFlag(sub, g, "the resolved worker and DDS settings as JSON");
  return [f, &g]() {
    WorkerOptions w;
    DdsArgs d;
    f->worker->ApplyTo(&w);
    f->dds->ApplyTo(&d);
    w.quiet = g.quiet;
    d.Validate();
    w.faults = FaultInjectionFromEnvironment("worker");
    if (g.dry_run) {
      nlohmann::ordered_json j;
      j["command"] = "worker";
      j["worker"] = FieldsToJson(w);
      j["dds"] = FieldsToJson(d);
      std::cout << j.dump(2) << "\n";
      return kExitOk;
    }
    return RunWorker(w, d);
  };
}

}  // namespace hhadp::cli
