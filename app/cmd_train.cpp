// `hhadp train`: serial, in-process training of the ADP (Algorithm 1) or Q-learning
// table, with its products: value table (HDF5 + CSV), greedy policy table,
// convergence curve, summary JSON (docs/LEARNING.md).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "app/distributed.h"

#include <unistd.h>

#include <ctime>
#include "common/error.h"
#include "common/scenario.h"
#include "common/simulator.h"
#include "common/units.h"
#include "common/version.h"
#include "trainer/learner.h"
#include "trainer/rule_policies.h"
#include "trainer/table_io.h"
#include "trainer/table_policy.h"
#include "trainer/train_config.h"

namespace hhadp::cli {

RunFn SetupTrain(CLI::App& app, GlobalOptions& g) {
  struct Opts {
    std::string scenario, config, out, algorithm;
    std::uint64_t iterations = 0, seed = 0;
    double memory_limit_mb = 0.0;
    bool csv = false;
    int eval_trips = 0;
    int workers = 0;  // > 0: local coordinator + this many worker processes over DDS
    std::string dds = "fastdds", mode = "async";
    int domain = 0;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub =
      app.add_subcommand("train", "Learn a value table (ADP Algorithm 1 or Q-learning)");
  sub->footer(
      "Writes DIR/value_table.h5 (and .csv with --csv), DIR/policy.csv, DIR/convergence.csv,\n"
      "DIR/summary.json and DIR/train.toml (the training file used).\n"
      "Examples:\n"
      "  hhadp train --scenario scenarios/case1.toml --out runs/case1\n"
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
  sub->add_option("--eval-trips", o->eval_trips,
                  "Greedy trips for the policy table and the final check (default: 1 without "
                  "disturbance, 20 with)");
  sub->add_flag("--dry-run", g.dry_run, "Print the resolved training configuration and exit");
  sub->add_option("--workers", o->workers,
                  "Train with a local coordinator and N worker processes over DDS (0: serial)")
      ->check(CLI::Range(0, 64));
  sub->add_option("--dds", o->dds, "DDS vendor for --workers")
      ->check(CLI::IsMember({"fastdds", "cyclone"}));
  sub->add_option("--mode", o->mode, "sync or async, for --workers")
      ->check(CLI::IsMember({"sync", "async"}));
  sub->add_option("--domain", o->domain, "DDS domain id for --workers")->check(CLI::Range(0, 232));
  return [o, sub, &g]() -> int {
    if (o->workers > 0 && !g.dry_run) {
      CoordinatorArgs a;
      a.scenario = o->scenario;
      a.config = o->config;
      a.out = o->out;
      a.iterations = sub->count("--iterations") ? o->iterations : 0;
      a.seed = o->seed;
      a.seed_set = sub->count("--seed") > 0;
      a.coordinator.mode = o->mode;
      a.coordinator.quiet = g.quiet;
      a.dds.vendor = o->dds;
      a.dds.domain_id = o->domain;
      a.dds.run_id = fmt::format("local-{}-{}", getpid(), time(nullptr));
      return RunLocalTraining("/proc/self/exe", a, o->workers);
    }
    namespace fs = std::filesystem;
    const Scenario sc = LoadScenario(o->scenario);
    std::string config_text;
    if (!o->config.empty()) {
      std::ifstream in(o->config);
      std::stringstream ss;
      ss << in.rdbuf();
      config_text = ss.str();
    }
    TrainConfig cfg =
        o->config.empty() ? DefaultTrainConfig(sc) : ParseTrainConfig(config_text, o->config, sc);
    if (sub->count("--iterations")) cfg.learner.iterations = o->iterations;
    if (sub->count("--seed")) cfg.learner.seed = o->seed;
    if (!o->algorithm.empty())
      cfg.learner.algorithm = o->algorithm == "adp" ? Algorithm::kAdp : Algorithm::kQLearning;
    if (sub->count("--memory-limit-mb")) cfg.table.memory_limit_mb = o->memory_limit_mb;
    if (cfg.learner.iterations < 1) throw InputError("train: --iterations must be >= 1");
    if (g.dry_run) {
      std::cout << ToJson(cfg).dump(2) << "\n";
      return kExitOk;
    }
    LearningProblem problem(sc, cfg.aggregation);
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
    std::cout << fmt::format("learner                {} , {} iterations, seed {}\n",
                             AlgorithmName(alg), cfg.learner.iterations, cfg.learner.seed);
    std::cout.flush();
    fs::create_directories(o->out);
    const fs::path dir(o->out);

    ProgressCallback progress;
    progress.every = std::max<std::uint64_t>(1, cfg.learner.iterations / 20);
    progress.fn = [&](const TrainingProgress& p) {
      if (!g.quiet)
        std::cout << fmt::format(
                         "  iteration {:>8}  objective {:>12.6g} kN^2  moving avg {:>12.6g} kN^2  "
                         "{:>6.1f} s  {} cells\n",
                         p.iteration, p.objective_N2 * 1e-6, p.moving_average_N2 * 1e-6,
                         p.elapsed_s, p.cells_touched)
                  << std::flush;
      return true;
    };
    const TrainingSummary ts = Train(problem, cfg.learner, table, progress);
    std::cout << ts.Format();

    // Products: value table, convergence curve.
    const TableFile file = MakeTableFile(problem, alg, table, ts.iterations);
    WriteTableFile((dir / "value_table.h5").string(), file);
    if (o->csv) WriteTableFile((dir / "value_table.csv").string(), file);
    {
      std::ofstream cc(dir / "convergence.csv");
      cc << "iteration,objective_kN2,moving_average_kN2\n";
      for (size_t i = 0; i < ts.objective_N2.size(); ++i)
        cc << fmt::format("{},{:.8g},{:.8g}\n", i + 1, ts.objective_N2[i] * 1e-6,
                          ts.moving_average_N2[i] * 1e-6);
    }
    {
      std::ofstream tc(dir / "train.toml");
      tc << config_text;
    }

    // Greedy trips with the learned table: the policy table and a final check.
    const bool stochastic = sc.trip.disturbance_max_mps2 > 0.0;
    const int trips = o->eval_trips > 0 ? o->eval_trips : (stochastic ? 20 : 1);
    struct Recorder : Policy {
      TablePolicy& inner;
      const LearningProblem& problem;
      std::map<std::uint64_t, std::map<int, long>> seen;  // pre-decision cell -> action -> n
      Recorder(TablePolicy& p, const LearningProblem& pr) : inner(p), problem(pr) {}
      std::string name() const override { return inner.name(); }
      void Reset() override { inner.Reset(); }
      long fallbacks() const override { return inner.fallbacks(); }
      NotchAction Decide(const DecisionContext& ctx) override {
        const NotchAction a = inner.Decide(ctx);
        ++seen[problem.aggregation().Index(ctx.state, ctx.rule_state, ctx.epoch)]
              [problem.ActionCode(a)];
        return a;
      }
    };
    TablePolicy greedy(problem, table, alg,
                       std::make_unique<RulePolicy>(RuleKind::kLcs, RulePolicyOptions{}));
    Recorder rec(greedy, problem);
    double obj_sum = 0.0, obj_max = 0.0, obj_min = INFINITY, arrival_max = 0.0;
    long violations = 0, fallbacks = 0;
    std::vector<double> share(sc.brake.notches_kPa.size(), 0.0);
    for (int r = 0; r < trips; ++r) {
      TripOptions topt;
      topt.seed = sc.trip.seed;
      topt.path_id = static_cast<std::uint64_t>(r);
      topt.keep_records = r == 0;
      const TripSummary s = RunTrip(problem.model(), rec, topt);
      if (r == 0) WriteTrajectoryCsv((dir / "greedy_trajectory.csv").string(), s, sc);
      obj_sum += s.objective_N2;
      obj_max = std::max(obj_max, s.objective_N2);
      obj_min = std::min(obj_min, s.objective_N2);
      arrival_max = std::max(arrival_max, s.arrival_time_s);
      violations += static_cast<long>(s.violations.size());
      fallbacks += s.fallbacks;
      for (size_t k = 0; k < share.size(); ++k) share[k] += s.notch_share[k] / trips;
    }
    {
      std::ofstream pc(dir / "policy.csv");
      const auto& axes = problem.aggregation().axes();
      pc << "# greedy policy over pre-decision cells met in " << trips << " greedy trips\n";
      pc << "cell,decisions";
      for (const auto& a : axes) pc << "," << a.name() << "_" << a.unit();
      for (int gi = 1; gi <= sc.train.groups(); ++gi) pc << ",notch_kPa_g" << gi;
      pc << "\n";
      std::vector<std::vector<double>> edges;
      for (const auto& a : axes) edges.push_back(a.edges_export(sc));
      const int notches = static_cast<int>(sc.brake.notches_kPa.size());
      for (const auto& [cell, actions] : rec.seen) {
        int best = 0;
        long best_n = -1, total = 0;
        for (const auto& [code, n] : actions) {
          total += n;
          if (n > best_n) {
            best_n = n;
            best = code;
          }
        }
        pc << cell << "," << total;
        const auto bins = problem.aggregation().Decompose(cell);
        for (size_t i = 0; i < axes.size(); ++i) pc << "," << edges[i][bins[i]];
        int code = best;
        for (int gi = 0; gi < sc.train.groups(); ++gi) {
          const int k = sc.rules.same_notch_all_groups ? best : code % notches;
          code /= notches;
          pc << "," << sc.brake.notches_kPa[static_cast<size_t>(k)];
        }
        pc << "\n";
      }
    }
    std::cout << fmt::format(
        "greedy trips           {}: objective mean {:.6g} / max {:.6g} / min {:.6g} kN^2, rule "
        "violations {}, latest arrival {:.1f} s, fallbacks {}\n",
        trips, obj_sum / trips * 1e-6, obj_max * 1e-6, obj_min * 1e-6, violations, arrival_max,
        fallbacks);
    std::string shares;
    for (size_t k = 0; k < share.size(); ++k)
      shares +=
          fmt::format("{}{} kPa {:.1f}%", k ? ", " : "", sc.brake.notches_kPa[k], 100.0 * share[k]);
    std::cout << fmt::format("greedy notch shares    {}\n", shares);

    nlohmann::json j;
    j["hhadp_version"] = kVersion;
    j["scenario"] = {{"name", sc.name}, {"hash", sc.hash}, {"path", o->scenario}};
    j["aggregation"] = problem.aggregation().Describe(sc);
    j["config"] = ToJson(cfg);
    j["options"] = ToJson(cfg.learner);
    j["iterations"] = ts.iterations;
    j["training"] = {{"wall_time_s", ts.wall_time_s},
                     {"paths_per_s", ts.paths_per_s},
                     {"epochs_per_s", ts.epochs_per_s},
                     {"explored_steps", ts.explored_steps},
                     {"forced_violations", ts.forced_violations},
                     {"cells_touched", ts.cells_touched},
                     {"table_cells", ts.table_cells},
                     {"table_bytes", ts.table_bytes},
                     {"bytes_per_entry", ts.bytes_per_entry},
                     {"storage", ts.dense ? "dense" : "hash"},
                     {"table_version", ts.version},
                     {"initial_value_kN2", ts.initial_value_N2 * 1e-6},
                     {"final_objective_kN2", ts.objective_N2.back() * 1e-6},
                     {"final_moving_average_kN2", ts.moving_average_N2.back() * 1e-6}};
    j["greedy"] = {{"trips", trips},
                   {"objective_mean_kN2", obj_sum / trips * 1e-6},
                   {"objective_max_kN2", obj_max * 1e-6},
                   {"objective_min_kN2", obj_min * 1e-6},
                   {"rule_violations", violations},
                   {"latest_arrival_s", arrival_max},
                   {"fallbacks", fallbacks},
                   {"notch_share", share}};
    std::ofstream(dir / "summary.json") << j.dump(2) << "\n";
    std::cout << fmt::format(
        "wrote                  {}/{{value_table.h5,policy.csv,convergence.csv,"
        "summary.json,greedy_trajectory.csv}}\n",
        o->out);
    return kExitOk;
  };
}

}  // namespace hhadp::cli
