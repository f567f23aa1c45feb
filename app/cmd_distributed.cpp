// `hhadp coordinator`, `hhadp worker`, and the local launcher behind
// `hhadp train --workers N`: the distributed trainer over DDS.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "app/distributed.h"
#include "common/error.h"
#include "common/version.h"
#include "trainer/coordinator.h"
#include "trainer/products.h"
#include "trainer/table_io.h"
#include "trainer/train_config.h"
#include "worker/worker.h"

extern char** environ;

namespace hhadp::cli {
namespace {

std::atomic<Coordinator*> g_coordinator{nullptr};
std::atomic<Worker*> g_worker{nullptr};

void OnSignal(int) {
  if (auto* c = g_coordinator.load()) c->Stop();
  if (auto* w = g_worker.load()) w->Stop();
}

void InstallSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void AddSecurityOptions(CLI::App* sub, DdsArgs& d) {
  const std::string g = "DDS-Security (docs/DEPLOY.md section 3)";
  sub->add_option("--security-dir", d.security_dir,
                  "Enable DDS-Security with the files of deploy/security/make-certs.sh DIR: "
                  "DIR/identity_ca.pem, permissions_ca.pem, governance.p7s, permissions.p7s "
                  "and DIR/NAME/{cert,key}.pem")
      ->check(CLI::ExistingDirectory)
      ->group(g);
  sub->add_option("--security-identity", d.security_identity,
                  "NAME of the identity in --security-dir (default: coordinator for the "
                  "coordinator; for a worker its --worker-id if DIR/<id>/ exists, else worker)")
      ->group(g);
  SecurityOptions& f = d.security_files;
  sub->add_option("--security-identity-ca", f.identity_ca_pem, "Identity CA certificate (PEM)")
      ->check(CLI::ExistingFile)
      ->group(g);
  sub->add_option("--security-permissions-ca", f.permissions_ca_pem,
                  "Permissions CA certificate (PEM)")
      ->check(CLI::ExistingFile)
      ->group(g);
  sub->add_option("--security-cert", f.identity_cert_pem, "This participant's certificate (PEM)")
      ->check(CLI::ExistingFile)
      ->group(g);
  sub->add_option("--security-key", f.identity_key_pem, "This participant's private key (PEM)")
      ->check(CLI::ExistingFile)
      ->group(g);
  sub->add_option("--security-governance", f.governance_p7s, "Signed governance (.p7s)")
      ->check(CLI::ExistingFile)
      ->group(g);
  sub->add_option("--security-permissions", f.permissions_p7s, "Signed permissions (.p7s)")
      ->check(CLI::ExistingFile)
      ->group(g);
}

void AddLogOptions(CLI::App* sub, LogArgs& l) {
  sub->add_option("--log-format", l.format,
                  "text: a live progress line on a terminal, plain lines otherwise; json: every "
                  "log line (progress included) is one JSON object on stderr")
      ->check(CLI::IsMember({"text", "json"}));
}

void AddTransportOptions(CLI::App* sub, DdsArgs& d) {
  sub->add_option("--dds", d.vendor, "DDS vendor")->check(CLI::IsMember({"fastdds", "cyclone"}));
  sub->add_option("--domain", d.domain_id, "DDS domain id")->check(CLI::Range(0, 232));
  sub->add_option("--run-id", d.run_id, "Run id (DDS partition)");
  sub->add_option("--qos", d.qos_file, "QoS profiles XML (default deploy/dds/qos.xml)");
  sub->add_option("--participant-profiles", d.participant_profiles_file,
                  "Fast DDS participant XML");
  sub->add_option("--participant-profile", d.participant_profile,
                  "Fast DDS participant profile name");
  sub->add_option("--cyclone-config", d.cyclone_config_uri, "Cyclone config URI (file://...)");
  AddSecurityOptions(sub, d);
}

std::string DefaultQos() {
  for (const std::string& p : {std::string("deploy/dds/qos.xml"),
                               std::string(HHADP_SOURCE_DIR_STR) + "/deploy/dds/qos.xml"})
    if (std::filesystem::exists(p)) return p;
  return "";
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
      throw InputError(
          fmt::format("--domain {}: secure runs need a domain id <= 230 (the "
                      "permissions of make-certs.sh cover 0-230)",
                      t.domain_id));
    t.security = s;  // TransportOptions::Validate names any file that cannot be read
  }
  return t;
}

namespace {

// The training file with the command-line overrides (defaults < file < flags), as
// the run uses it; `coordinator --dry-run` prints the same.
TrainConfig ResolveTrainConfig(const CoordinatorArgs& a, const Scenario& sc) {
  TrainConfig tc = a.config.empty() ? DefaultTrainConfig(sc) : LoadTrainConfig(a.config, sc);
  if (a.iterations) tc.learner.iterations = a.iterations;
  if (a.seed_set) tc.learner.seed = a.seed;
  if (!a.algorithm.empty())
    tc.learner.algorithm = a.algorithm == "adp" ? Algorithm::kAdp : Algorithm::kQLearning;
  if (a.memory_limit_mb > 0) tc.table.memory_limit_mb = a.memory_limit_mb;
  return tc;
}

CoordinatorOptions ResolveCoordinatorOptions(const CoordinatorArgs& a) {
  CoordinatorOptions co = a.coordinator;
  co.run_id = a.dds.run_id;
  co.log_format = a.log.format;
  co.log_level = a.log.level;
  if (co.checkpoint_dir.empty() && !a.out.empty()) co.checkpoint_dir = a.out + "/checkpoint";
  return co;
}

}  // namespace

int RunCoordinator(const CoordinatorArgs& a) {
  Scenario sc = LoadScenario(a.scenario);
  const TrainConfig tc = ResolveTrainConfig(a, sc);
  CoordinatorOptions co = ResolveCoordinatorOptions(a);
  std::optional<LegalTableKeeper> keeper;  // made once the coordinator's problem exists
  if (a.keep_legal_every > 0)
    co.on_applied = [&keeper](const ValueTable& t, std::uint64_t paths) {
      if (keeper) keeper->Offer(t, paths);
    };
  LearningProblem probe(sc, tc.aggregation, tc.lookahead);
  const std::uint64_t cells = TableCells(probe, tc.learner.algorithm);
  ValueTable table(cells, tc.table);
  auto log = [&](const std::string& level, const std::string& event, const std::string& msg,
                 const nlohmann::json* f = nullptr) {
    DistributedLog(a.log.format, a.log.level, level, "coordinator", event, msg, f);
  };
  {
    const nlohmann::json f = {{"run_id", co.run_id},       {"dds", a.dds.vendor},
                              {"domain", a.dds.domain_id}, {"secure", a.dds.secure()},
                              {"table_cells", cells},      {"table_dense", table.dense()},
                              {"mode", co.mode},           {"paths_total", tc.learner.iterations}};
    log("info", "start",
        fmt::format("run {} on {} domain {}{}: table {} cells ({}, {:.1f} B/entry), "
                    "{} mode, {} iterations",
                    co.run_id, a.dds.vendor, a.dds.domain_id,
                    a.dds.secure() ? " (DDS-Security)" : "", cells,
                    table.dense() ? "dense" : "hash", table.bytes_per_entry(), co.mode,
                    tc.learner.iterations),
        &f);
  }
  auto transport = MakeTransport(
      ToTransportOptions(a.dds, TransportRole::kCoordinator, "coordinator", "coordinator"));
  Coordinator coord(sc, tc, table, *transport, co);
  if (a.keep_legal_every > 0)
    keeper.emplace(coord.problem(), tc.learner.algorithm, a.keep_legal_every,
                   GreedyTrips(sc, a.eval_trips));
  if (a.resume && !coord.Resume())
    throw InputError(fmt::format("--resume: no checkpoint in {}", co.checkpoint_dir));
  g_coordinator.store(&coord);
  InstallSignals();
  const CoordinatorSummary s = coord.Run();
  g_coordinator.store(nullptr);
  const bool json = a.log.format == "json";
  if (json) {
    nlohmann::json j = s.ToJson();
    j["event"] = "summary";
    std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << std::endl;
  } else {
    std::cout << s.Format();
  }
  if (co.crash_after_paths && s.paths_applied >= co.crash_after_paths && !s.completed) {
    // The crash hook emulates a kill: no products, only what the checkpoints hold.
    log("error", "crash_hook", "crash hook fired: exiting without products");
    return kExitRuntime;
  }
  if (!a.out.empty()) {
    nlohmann::json j = s.ToJson();
    j["hhadp_version"] = kVersion;
    j["scenario"] = sc.name;
    j["scenario_hash"] = sc.hash;
    j["mode"] = co.mode;
    j["dds"] = a.dds.vendor;
    j["run_id"] = co.run_id;
    j["iterations"] = tc.learner.iterations;
    j["config"] = FieldsToJson(tc);
    std::filesystem::create_directories(a.out);
    std::ofstream(a.out + "/coordinator_summary.json") << j.dump(2) << "\n";
    // The same products as serial `hhadp train`; the coordinator's figures go into
    // summary.json's "training" object.
    nlohmann::json extra = s.ToJson();
    extra["workers"] = s.workers_seen;
    extra["mode"] = co.mode;
    extra["dds"] = a.dds.vendor;
    ProductOptions po;
    po.csv = a.csv;
    po.plots = !a.no_plots;
    po.eval_trips = a.eval_trips;
    po.scenario_path = a.scenario;
    if (!a.config.empty()) {
      std::ifstream in(a.config);
      std::stringstream text;
      text << in.rdbuf();
      po.config_text = text.str();
    }
    po.iterations = s.paths_applied;
    if (keeper) po.legal_fallback = &*keeper;
    std::ostringstream products_log;
    po.log = json ? static_cast<std::ostream*>(&products_log) : &std::cout;
    WriteTrainingProducts(a.out, sc, tc, coord.problem(), table, s.objective_N2, extra, po);
    if (json) {
      std::istringstream lines(products_log.str());
      for (std::string line; std::getline(lines, line);)
        if (!line.empty()) log("info", "products", line);
    }
    const nlohmann::json f = {{"out", a.out}};
    log("info", "wrote", fmt::format("wrote {} (products, coordinator_summary.json)", a.out), &f);
  }
  return s.completed ? kExitOk : kExitRuntime;
}

int RunWorker(const WorkerArgs& a) {
  WorkerOptions wo = a.worker;
  if (wo.worker_id.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof host - 1);
    wo.worker_id = fmt::format("{}-{}", host, getpid());
  }
  wo.run_id = a.dds.run_id;
  wo.log_format = a.log.format;
  wo.log_level = a.log.level;
  DdsArgs d = a.dds;
  // The certificate: --security-identity, else DIR/<worker id>/ if it exists, else "worker".
  std::string identity = "worker";
  if (!d.security_dir.empty() && std::filesystem::exists(d.security_dir + "/" + wo.worker_id))
    identity = wo.worker_id;
  auto transport =
      MakeTransport(ToTransportOptions(d, TransportRole::kWorker, wo.worker_id, identity));
  Worker worker(*transport, wo);
  g_worker.store(&worker);
  InstallSignals();
  const WorkerSummary s = worker.Run();
  g_worker.store(nullptr);
  if (!wo.quiet) {
    const nlohmann::json f = {{"worker_id", wo.worker_id},
                              {"paths_done", s.paths_done},
                              {"observations_sent", s.observations_sent},
                              {"batches_sent", s.batches_sent},
                              {"leases_received", s.leases_received},
                              {"deltas_applied", s.deltas_applied},
                              {"paths_applied_locally", s.paths_applied_locally},
                              {"snapshots_applied", s.snapshots_applied},
                              {"reconnects", s.reconnects},
                              {"wall_time_s", s.wall_time_s},
                              {"simulate_cpu_s", s.simulate_cpu_s},
                              {"local_apply_cpu_s", s.local_apply_cpu_s},
                              {"thread_cpu_s", s.thread_cpu_s}};
    DistributedLog(a.log.format, a.log.level, "info", "worker " + wo.worker_id, "finished",
                   fmt::format("{} paths, {} observations in {} samples, {} leases, {} deltas, {} "
                               "snapshots, {} reconnects, {:.1f} s",
                               s.paths_done, s.observations_sent, s.batches_sent, s.leases_received,
                               s.deltas_applied, s.snapshots_applied, s.reconnects, s.wall_time_s),
                   &f);
  }
  return kExitOk;
}

int RunLocalTraining(const std::string& self, const CoordinatorArgs& a, int workers) {
  std::vector<pid_t> children;
  for (int i = 0; i < workers; ++i) {
    std::vector<std::string> args = {self,
                                     "--quiet",
                                     "worker",
                                     "--dds",
                                     a.dds.vendor,
                                     "--domain",
                                     std::to_string(a.dds.domain_id),
                                     "--run-id",
                                     a.dds.run_id,
                                     "--worker-id",
                                     fmt::format("local-{}-w{}", getpid(), i + 1),
                                     "--coordinator-timeout-s",
                                     "60"};
    // Ask for two leases' worth: one lease is worked while the next waits in the queue,
    // and each lease's results then carry the request for the one after (worker/worker.cpp
    // RequestWork): one sample per lease each way, and no idling for a round trip.
    args.insert(args.end(), {"--credit", std::to_string(2 * a.coordinator.max_lease_paths)});
    if (!a.dds.qos_file.empty()) args.insert(args.end(), {"--qos", a.dds.qos_file});
    if (!a.dds.participant_profiles_file.empty())
      args.insert(args.end(), {"--participant-profiles", a.dds.participant_profiles_file,
                               "--participant-profile", a.dds.participant_profile});
    if (!a.dds.cyclone_config_uri.empty())
      args.insert(args.end(), {"--cyclone-config", a.dds.cyclone_config_uri});
    if (a.log.format != "text") args.insert(args.end(), {"--log-format", a.log.format});
    // Security (`train --security-dir DIR`): worker i uses DIR/worker-<i>/ if make-certs
    // made it, else the shared identity DIR/worker/.
    if (!a.dds.security_dir.empty()) {
      std::string id = fmt::format("worker-{}", i + 1);
      if (!std::filesystem::exists(a.dds.security_dir + "/" + id)) id = "worker";
      args.insert(args.end(), {"--security-dir", a.dds.security_dir, "--security-identity", id});
    }
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    pid_t pid = 0;
    if (posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("cannot start worker process " + self);
    children.push_back(pid);
  }
  int rc = kExitRuntime;
  try {
    rc = RunCoordinator(a);
  } catch (...) {
    for (pid_t p : children) kill(p, SIGTERM);
    for (pid_t p : children) waitpid(p, nullptr, 0);
    throw;
  }
  // Workers stop on the coordinator's stop message; give them a moment, then insist.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  for (pid_t p : children) {
    int status = 0;
    while (waitpid(p, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        kill(p, SIGTERM);
        waitpid(p, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  return rc;
}

namespace {

nlohmann::ordered_json DdsJson(const DdsArgs& d) {
  return {{"vendor", d.vendor},
          {"domain", d.domain_id},
          {"run_id", d.run_id},
          {"qos", d.qos_file},
          {"participant_profiles", d.participant_profiles_file},
          {"participant_profile", d.participant_profile},
          {"cyclone_config", d.cyclone_config_uri},
          {"security_dir", d.security_dir},
          {"security_identity", d.security_identity}};
}

}  // namespace

RunFn SetupCoordinator(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<CoordinatorArgs>();
  CLI::App* sub =
      app.add_subcommand("coordinator", "Run the value table of a distributed training run");
  sub->footer(
      "Example: hhadp coordinator --scenario scenarios/case1.toml --run-id r1 --dds fastdds "
      "--mode async --out runs/r1\n  then on any host: hhadp worker --run-id r1 --dds fastdds");
  sub->add_option("--scenario", a->scenario, "Scenario TOML")->required()->check(CLI::ExistingFile);
  sub->add_option("--config", a->config, "Training config TOML")->check(CLI::ExistingFile);
  sub->add_option("--out", a->out, "Output directory (table, convergence, summary, checkpoint)");
  sub->add_option("--iterations", a->iterations, "Sample paths to apply");
  sub->add_option("--seed", a->seed, "Run seed")->each([a](const std::string&) {
    a->seed_set = true;
  });
  sub->add_option("--mode", a->coordinator.mode, "sync (bit-reproducible) or async")
      ->check(CLI::IsMember({"sync", "async"}));
  sub->add_option("--round-paths", a->coordinator.round_paths, "Sync: paths per round");
  sub->add_option("--max-staleness", a->coordinator.max_staleness, "Async: versions");
  sub->add_option("--lease-timeout-ms", a->coordinator.lease_timeout_ms, "Lease deadline");
  sub->add_option("--checkpoint-every-s", a->coordinator.checkpoint_every_s, "Checkpoint period");
  sub->add_option("--checkpoint-every-paths", a->coordinator.checkpoint_every_paths,
                  "Checkpoint period (paths)");
  sub->add_option("--max-lease-paths", a->coordinator.max_lease_paths,
                  "Paths per lease at most, whatever credit a worker asks");
  sub->add_option("--worker-timeout-s", a->coordinator.worker_timeout_s,
                  "A worker unheard for this long is lost; its paths are re-issued");
  sub->add_option("--delta-interval-s", a->coordinator.delta_interval_s,
                  "Async: period of table deltas to the workers");
  sub->add_option("--loop-period-s", a->coordinator.loop_period_s,
                  "Async: least time between passes of the coordinator loop (0: one pass per "
                  "arriving sample)");
  sub->add_option("--progress-every-s", a->coordinator.progress_every_s,
                  "Period of the progress line");
  sub->add_option("--crash-after-paths", a->coordinator.crash_after_paths,
                  "Test hook: stop as if killed (no final checkpoint) after N applied paths")
      ->group("Testing");
  sub->add_flag("--resume", a->resume, "Continue from the checkpoint in OUT/checkpoint");
  sub->add_flag("--csv", a->csv, "Also write OUT/value_table.csv");
  sub->add_flag("--no-plots", a->no_plots, "Skip the plots (no gnuplot needed)");
  sub->add_option("--eval-trips", a->eval_trips,
                  "Greedy trips for the policy table (default: 1 without disturbance, 20 with)");
  sub->add_option("--keep-legal-every", a->keep_legal_every,
                  "Check the greedy policy every N paths and export the last table whose trips "
                  "broke no rule if the final one's do (0: off, the default here)");
  AddTransportOptions(sub, a->dds);
  AddLogOptions(sub, a->log);
  AddDryRunFlag(sub, g, "the resolved run (scenario, training file, coordinator, DDS) as JSON");
  return [a, &g]() {
    a->coordinator.quiet = g.quiet;
    a->log.level = g.log_level;
    if (g.dry_run) {
      const Scenario sc = LoadScenario(a->scenario);
      const TrainConfig tc = ResolveTrainConfig(*a, sc);
      const CoordinatorOptions c = ResolveCoordinatorOptions(*a);
      c.Validate();
      nlohmann::ordered_json j;
      j["command"] = "coordinator";
      j["scenario"] = {{"path", a->scenario}, {"name", sc.name}, {"hash", sc.hash}};
      j["training"] = FieldsToJson(tc);
      j["coordinator"] = {{"mode", c.mode},
                          {"round_paths", c.round_paths},
                          {"max_staleness", c.max_staleness},
                          {"lease_timeout_ms", c.lease_timeout_ms},
                          {"max_lease_paths", c.max_lease_paths},
                          {"worker_timeout_s", c.worker_timeout_s},
                          {"delta_interval_s", c.delta_interval_s},
                          {"loop_period_s", c.loop_period_s},
                          {"checkpoint_every_s", c.checkpoint_every_s},
                          {"checkpoint_every_paths", c.checkpoint_every_paths},
                          {"checkpoint_dir", c.checkpoint_dir},
                          {"resume", a->resume},
                          {"out", a->out}};
      j["dds"] = DdsJson(a->dds);
      j["log"] = {{"format", a->log.format}, {"level", a->log.level}};
      std::cout << j.dump(2) << "\n";
      return kExitOk;
    }
    return RunCoordinator(*a);
  };
}

RunFn SetupWorker(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<WorkerArgs>();
  CLI::App* sub =
      app.add_subcommand("worker", "Simulate sample paths for a coordinator found by discovery");
  sub->footer("Example: hhadp worker --dds cyclone --run-id r1");
  sub->add_option("--worker-id", a->worker.worker_id, "Unique id (default host-pid)");
  sub->add_option("--credit", a->worker.credit, "Paths asked for at a time");
  sub->add_option("--coordinator-timeout-s", a->worker.coordinator_timeout_s,
                  "Exit if no coordinator is heard for this long (0: wait forever)");
  sub->add_option("--heartbeat-s", a->worker.heartbeat_s, "Heartbeat period");
  sub->add_option("--batch-paths", a->worker.max_batch_paths,
                  "Send a lease's results in samples of at most N paths (1: each path at once)");
  sub->add_flag("--local-apply,!--no-local-apply", a->worker.local_apply,
                "Async runs: apply each path's own observations to the replica at once, so "
                "consecutive paths of this worker see each other (default on; sync ignores it)");
  AddTransportOptions(sub, a->dds);
  AddLogOptions(sub, a->log);
  AddDryRunFlag(sub, g, "the resolved worker and DDS settings as JSON");
  return [a, &g]() {
    a->worker.quiet = a->worker.quiet || g.quiet;
    a->log.level = g.log_level;
    if (g.dry_run) {
      const auto& w = a->worker;
      nlohmann::ordered_json j;
      j["command"] = "worker";
      j["worker"] = {{"worker_id", w.worker_id.empty() ? "(host-pid)" : w.worker_id},
                     {"credit", w.credit},
                     {"heartbeat_s", w.heartbeat_s},
                     {"coordinator_timeout_s", w.coordinator_timeout_s},
                     {"local_apply", w.local_apply},
                     {"batch_paths", w.max_batch_paths}};
      j["dds"] = DdsJson(a->dds);
      j["log"] = {{"format", a->log.format}, {"level", a->log.level}};
      std::cout << j.dump(2) << "\n";
      return kExitOk;
    }
    return RunWorker(*a);
  };
}

}  // namespace hhadp::cli
