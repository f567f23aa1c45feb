// `hhadp train`: serial, in-process training of the ADP (Algorithm 1) or Q-learning
// table, with its products: value table (HDF5 + CSV), greedy policy table,
// convergence curve, summary JSON (docs/LEARNING.md).
#include <unistd.h>

#include <cstdlib>
#include <ctime>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "app/distributed.h"
#include "common/error.h"
#include "common/scenario.h"
#include "trainer/learner.h"
#include "trainer/products.h"
#include "trainer/train_config.h"

namespace hhadp::cli {
namespace {

#if defined(HHADP_WITH_DDS)
constexpr int kDefaultWorkers = 2;
#else
constexpr int kDefaultWorkers = 0;  // no DDS in this build: serial only
#endif

// Cyclone DDS config of `train --workers N`: coordinator and workers all on this host,
// so loopback only, no multicast, unicast discovery to 127.0.0.1 (as
// deploy/dds/cyclone-loopback.xml, inline so that an installed binary needs no file;
// participant indices up to 99 for the 64 workers allowed). Cyclone's default picks the
// first network interface and sends deltas by multicast through the NIC driver: 12 %
// fewer paths/s measured (docs/PERFORMANCE.md). Loopback datagrams may be 64 KB, so
// results and deltas go out whole rather than in 14.7 KB messages. CYCLONEDDS_URI, if
// set, wins.
constexpr const char* kLocalCycloneConfig =
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
    "<NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast><MaxMessageSize>65500B</MaxMessageSize>"
    "<FragmentSize>64000B</FragmentSize></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>99"
    "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
    "<Internal><SocketReceiveBufferSize min=\"4MB\"/><SocketSendBufferSize min=\"1MB\"/>"
    "</Internal></Domain></CycloneDDS>";

}  // namespace

RunFn SetupTrain(CLI::App& app, GlobalOptions& g) {
  struct Opts {
    std::string scenario, config, out, algorithm;
    std::uint64_t iterations = 0, seed = 0;
    double memory_limit_mb = 0.0;
    bool csv = false, no_plots = false;
    int eval_trips = 0;
    std::uint64_t keep_legal_every = 10000;
    int workers = kDefaultWorkers;  // > 0: local coordinator + N worker processes over DDS
    std::string dds = "cyclone", mode = "async", security_dir, log_format = "text";
    int domain = 0;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub =
      app.add_subcommand("train", "Learn a value table (ADP Algorithm 1 or Q-learning)");
  sub->footer(
      "Writes DIR/value_table.h5 (and .csv with --csv), DIR/policy.csv, DIR/convergence.csv,\n"
      "DIR/summary.json, DIR/train.toml (the training file used), DIR/greedy_trajectory.csv\n"
      "and the plots DIR/trajectory.png, couplers.png, convergence.png (+ .svg).\n"
      "By default (--workers 2) a coordinator runs in this process and 2 worker processes\n"
      "simulate the sample paths, over Cyclone DDS on this host (docs/DISTRIBUTED.md);\n"
      "--workers 0 trains serially in this one process (bit-reproducible, no DDS).\n"
      "Examples:\n"
      "  hhadp train --scenario scenarios/case1.toml --out runs/case1\n"
      "  hhadp train --scenario scenarios/case1.toml --workers 0 --out runs/case1-serial\n"
      "  hhadp train --scenario scenarios/case2.toml --config scenarios/train/case2.train.toml "
      "--out runs/case2 --iterations 20000");
  sub->add_option("--scenario", o->scenario, "Scenario TOML file")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--config", o->config, "Training TOML file (default: per-scenario defaults)")
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o->out, "Output directory")->required();
  sub->add_option("--iterations", o->iterations, "Override learner.iterations");
  sub->add_option("--seed", o->seed, "Override learner.seed");
  sub->add_option("--algorithm", o->algorithm, "Override learner.algorithm")
      ->check(CLI::IsMember({"adp", "qlearning"}));
  sub->add_option("--memory-limit-mb", o->memory_limit_mb, "Override table.memory_limit_mb");
  sub->add_flag("--csv", o->csv, "Also write DIR/value_table.csv");
  sub->add_flag("--no-plots", o->no_plots, "Skip the plots (no gnuplot needed)");
  sub->add_option("--eval-trips", o->eval_trips,
                  "Greedy trips for the policy table and the final check (default: 1 without "
                  "disturbance, 20 with)");
  sub->add_option("--keep-legal-every", o->keep_legal_every,
                  "Check the greedy policy every N paths; if the final table's greedy trips "
                  "break a rule, export the last checked table whose trips broke none "
                  "(0: always the final table)");
  sub->add_flag("--dry-run", g.dry_run, "Print the resolved training configuration and exit");
  sub->add_option("--workers", o->workers,
                  fmt::format("Train with a local coordinator and N worker processes over DDS; 0: "
                              "serial, in this process (default {})",
                              kDefaultWorkers))
      ->check(CLI::Range(0, 64));
  sub->add_option("--dds", o->dds, "DDS vendor for --workers (default cyclone)")
      ->check(CLI::IsMember({"fastdds", "cyclone"}));
  sub->add_option("--mode", o->mode, "sync or async, for --workers (default async)")
      ->check(CLI::IsMember({"sync", "async"}));
  sub->add_option("--domain", o->domain, "DDS domain id for --workers")->check(CLI::Range(0, 232));
  sub->add_option("--security-dir", o->security_dir,
                  "With --workers: DDS-Security with the files of deploy/security/make-certs.sh "
                  "DIR coordinator worker (identities coordinator, worker-<i> or worker)")
      ->check(CLI::ExistingDirectory);
  sub->add_option("--log-format", o->log_format,
                  "With --workers: text (live progress line on a terminal) or json (one JSON "
                  "object per log line)")
      ->check(CLI::IsMember({"text", "json"}));
  return [o, sub, &g]() -> int {
    if (o->workers > 0 && !g.dry_run) {
      CoordinatorArgs a;
      a.scenario = o->scenario;
      a.config = o->config;
      a.out = o->out;
      a.iterations = sub->count("--iterations") ? o->iterations : 0;
      a.seed = o->seed;
      a.seed_set = sub->count("--seed") > 0;
      a.algorithm = o->algorithm;
      if (sub->count("--memory-limit-mb")) a.memory_limit_mb = o->memory_limit_mb;
      a.csv = o->csv;
      a.no_plots = o->no_plots;
      a.eval_trips = o->eval_trips;
      a.keep_legal_every = o->keep_legal_every;
      a.coordinator.mode = o->mode;
      // On loopback, fresh tables are cheap: deltas every 2 ms keep the async staleness
      // near 3-5 versions (20 at the coordinator's 20 ms default). On deterministic
      // Case 1 paths simulated on the same table repeat one another, so staleness
      // divides the useful samples (docs/DISTRIBUTED.md "Staleness").
      a.coordinator.delta_interval_s = 0.002;
      // Workers ask for (and get) 4 paths at a time, the coordinator's loop takes the
      // samples of 0.5 ms in one pass, and each worker applies its own paths to its
      // replica at once (the worker's default --local-apply): 2 workers gave 1.6-1.7x the
      // serial paths/s on this 2-core box instead of 1.4x, and converge as serial does;
      // since the lazy look-ahead made a path 40 % cheaper, 1.3-1.5x (docs/PERFORMANCE.md,
      // docs/DISTRIBUTED.md "Local apply").
      a.coordinator.max_lease_paths = 4;
      a.coordinator.loop_period_s = 0.0005;
      a.coordinator.quiet = g.quiet;
      a.log.format = o->log_format;
      a.log.level = g.log_level;
      a.dds.vendor = o->dds;
      a.dds.domain_id = o->domain;
      a.dds.security_dir = o->security_dir;
      if (o->dds == "cyclone" && std::getenv("CYCLONEDDS_URI") == nullptr)
        a.dds.cyclone_config_uri = kLocalCycloneConfig;
      a.dds.run_id = fmt::format("local-{}-{}", getpid(), time(nullptr));
      return RunLocalTraining("/proc/self/exe", a, o->workers);
    }
    const Scenario sc = LoadScenario(o->scenario);
    TrainConfig cfg = o->config.empty() ? DefaultTrainConfig(sc) : LoadTrainConfig(o->config, sc);
    if (sub->count("--iterations")) cfg.learner.iterations = o->iterations;
    if (sub->count("--seed")) cfg.learner.seed = o->seed;
    if (!o->algorithm.empty())
      cfg.learner.algorithm = o->algorithm == "adp" ? Algorithm::kAdp : Algorithm::kQLearning;
    if (sub->count("--memory-limit-mb")) cfg.table.memory_limit_mb = o->memory_limit_mb;
    if (cfg.learner.iterations < 1) throw InputError("train: --iterations must be >= 1");
    if (g.dry_run) {
      std::cout << FieldsToJson(cfg).dump(2) << "\n";
      return kExitOk;
    }
    LearningProblem problem(sc, cfg.aggregation, cfg.lookahead);
    problem.set_disturbance_levels(cfg.disturbance_levels);
    const Algorithm alg = cfg.learner.algorithm;
    const std::uint64_t cells = TableCells(problem, alg);
    // The table size is known (and printed) before any training.
    std::cout << fmt::format("scenario               {} ({})\n", sc.name, sc.hash.substr(0, 12));
    std::cout << fmt::format("aggregation            {}\n", problem.aggregation().Summary());
    if (alg == Algorithm::kQLearning)
      std::cout << fmt::format("Q table                x {} actions = {} cells\n",
                               problem.action_count(), cells);
    ValueTable table(cells, cfg.table);
    std::cout << fmt::format(
        "table                  {} cells, {} storage, {:.1f} bytes per entry{}\n", cells,
        table.dense() ? "dense" : "hash", table.bytes_per_entry(),
        table.dense() ? fmt::format(", {:.1f} MiB", static_cast<double>(table.bytes()) / 1048576.0)
                      : fmt::format(", limit {} MiB", cfg.table.memory_limit_mb));
    std::cout << fmt::format("learner                {} , {} iterations, seed {}\n", ToString(alg),
                             cfg.learner.iterations, cfg.learner.seed);
    std::cout.flush();

    // Live line on a terminal (paths/s, objective moving average, ETA), plain lines
    // every 10 s otherwise; --quiet / --log-level as every long command.
    Progress bar(ProgressFor(g, "train", static_cast<long>(cfg.learner.iterations)));
    std::optional<LegalTableKeeper> keeper;
    if (o->keep_legal_every > 0)
      keeper.emplace(problem, alg, o->keep_legal_every, GreedyTrips(sc, o->eval_trips));
    ProgressCallback progress;
    progress.every = std::max<std::uint64_t>(1, cfg.learner.iterations / 2000);
    progress.fn = [&](const TrainingProgress& p) {
      bar.Update(static_cast<long>(p.iteration), p.objective_N2 * 1e-6);
      if (keeper) keeper->Offer(table, p.iteration);
      return true;
    };
    const TrainingSummary ts = Train(problem, cfg.learner, table, progress);
    bar.Finish();
    std::cout << ts.Format();

    nlohmann::json extra = {{"wall_time_s", ts.wall_time_s},
                            {"paths_per_s", ts.paths_per_s},
                            {"epochs_per_s", ts.epochs_per_s},
                            {"explored_steps", ts.explored_steps},
                            {"forced_violations", ts.forced_violations},
                            {"workers", 0}};
    ProductOptions po;
    po.csv = o->csv;
    po.plots = !o->no_plots;
    po.eval_trips = o->eval_trips;
    po.scenario_path = o->scenario;
    po.iterations = ts.iterations;
    po.log = &std::cout;
    if (keeper) po.legal_fallback = &*keeper;
    WriteTrainingProducts(o->out, sc, cfg, problem, table, ts.objective_N2, extra, po);
    return kExitOk;
  };
}

}  // namespace hhadp::cli
