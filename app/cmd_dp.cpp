// `hhadp dp`: the exact dynamic program over the aggregated model on a small instance
// (MODEL.md §7, trainer/learning/exact_dp.h), optionally against Algorithm 1 trained on the
// same aggregated MDP: the oracle that shows whether the learner finds the optimum.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli.h"
#include "common/error.h"
#include "common/scenario.h"
#include "trainer/learning/exact_dp.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/train_config.h"

namespace hhadp::cli {

namespace {

struct DpOptions {
  std::string scenario, config, out;
  std::uint64_t adp_iterations = 0;
  std::uint64_t max_states = 2'000'000;
};

CLI::App* AddDpCommand(CLI::App& app, GlobalOptions& g, DpOptions& o) {
  CLI::App* sub = app.add_subcommand(
      "dp", "Exact dynamic program on a small instance (the oracle), optionally vs ADP");
  sub->footer(
      "The training file must aggregate the epoch with width 1 ([aggregation] epoch_width = 1)\n"
      "and discretize the disturbance ([problem] disturbance_levels >= 1).\n"
      "Examples:\n"
      "  hhadp dp --scenario scenarios/small/small.toml --config scenarios/small/small.train.toml\n"
      "  hhadp dp --scenario scenarios/small/small.toml --config scenarios/small/small.train.toml "
      "--adp-iterations 4000 --out dp_small");
  sub->add_option("--scenario", o.scenario, "Scenario TOML (a small instance)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--config", o.config, "Training file (aggregation, learner, problem)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--adp-iterations", o.adp_iterations,
                  "Also train ADP on the aggregated MDP for this many paths and compare (0: no)");
  sub->add_option("--max-states", o.max_states, "Refuse instances with more reachable cells")
      ->check(CLI::PositiveNumber);
  sub->add_option("--out", o.out, "Write dp_summary.json here");
  AddDryRunFlag(sub, g, "the resolved scenario, training file and DP settings as JSON");
  return sub;
}

struct ExactDp {
  std::shared_ptr<AggregatedMdp> mdp;
  AggregatedMdp::Solution solution;
};

// Enumerates the aggregated MDP and solves it; its size, time and V_0(S_0) into j and
// the output.
ExactDp SolveExactDp(const LearningProblem& problem, std::uint64_t max_states,
                     const GlobalOptions& g, nlohmann::ordered_json& j) {
  MdpOptions mo;
  mo.max_states = max_states;
  const auto t0 = std::chrono::steady_clock::now();
  ExactDp dp;
  {
    Progress bar(ProgressFor(g, "dp: enumerate", 0, 5.0));
    mo.progress = [&bar](std::size_t expanded, std::size_t) {
      bar.Update(static_cast<long>(expanded));
    };
    dp.mdp = AggregatedMdp::Build(problem, mo);
    bar.Finish();
  }
  dp.solution = dp.mdp->Solve();
  const double dp_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  j["states"] = dp.mdp->size();
  j["transitions"] = dp.mdp->transitions();
  j["dp_time_s"] = dp_s;
  j["optimal_value_kN2"] = dp.solution.initial_value_N2 * 1e-6;
  std::cout << fmt::format("aggregated MDP         {} states, {} transitions ({:.2f} s)\n",
                           dp.mdp->size(), dp.mdp->transitions(), dp_s);
  std::cout << fmt::format("optimal V_0(S_0)       {:.6g} kN^2\n",
                           dp.solution.initial_value_N2 * 1e-6);
  return dp;
}

// Trains cfg.learner on the aggregated MDP and compares its value and greedy policy with
// the optimum; the figures into j["adp"] and the output.
void CompareAdp(LearningProblem& problem, const TrainConfig& cfg, const ExactDp& exact,
                const GlobalOptions& g, nlohmann::ordered_json& j) {
  const AggregatedMdp::Solution& dp = exact.solution;
  problem.set_mdp(exact.mdp);
  ValueTable table(TableCells(problem, cfg.learner.algorithm), cfg.table);  // bakf: from the file
  Progress bar(ProgressFor(g, "dp: adp", static_cast<long>(cfg.learner.iterations)));
  ProgressCallback cb;
  cb.every = std::max<std::uint64_t>(1, cfg.learner.iterations / 200);
  cb.fn = [&bar](const TrainingProgress& p) {
    bar.Update(static_cast<long>(p.iteration), p.moving_average_N2 * 1e-6);
    return true;
  };
  const TrainingSummary s = Train(problem, cfg.learner, table, cb);
  bar.Finish();
  const double greedy = exact.mdp->EvaluateGreedy(table);
  const double value_gap = s.initial_value_N2 / dp.initial_value_N2 - 1.0;
  const double greedy_gap = greedy / dp.initial_value_N2 - 1.0;
  j["adp"] = {{"algorithm", ToString(cfg.learner.algorithm)},
              {"stepsize", ToString(cfg.learner.stepsize)},
              {"iterations", s.iterations},
              {"wall_time_s", s.wall_time_s},
              {"initial_value_kN2", s.initial_value_N2 * 1e-6},
              {"greedy_cost_kN2", greedy * 1e-6},
              {"value_gap", value_gap},
              {"greedy_gap", greedy_gap}};
  std::cout << fmt::format("{} ({}, {} paths, {:.1f} s)\n", ToString(cfg.learner.algorithm),
                           ToString(cfg.learner.stepsize), s.iterations, s.wall_time_s);
  std::cout << fmt::format("  V̄_0(S_0)             {:.6g} kN^2 ({:+.3f} % vs DP)\n",
                           s.initial_value_N2 * 1e-6, 100.0 * value_gap);
  std::cout << fmt::format("  greedy policy cost   {:.6g} kN^2 ({:+.3f} % vs DP)\n", greedy * 1e-6,
                           100.0 * greedy_gap);
}

int RunDp(const DpOptions& o, const GlobalOptions& g) {
  const Scenario sc = LoadScenario(o.scenario);
  TrainConfig cfg = LoadTrainConfig(o.config, sc);
  if (cfg.disturbance_levels < 1)
    throw InputError(fmt::format("{}: problem.disturbance_levels = {}: the exact DP needs >= 1",
                                 o.config, cfg.disturbance_levels));
  if (o.adp_iterations > 0) cfg.learner.iterations = o.adp_iterations;
  nlohmann::ordered_json j;
  j["command"] = "dp";
  j["scenario"] = {{"path", o.scenario}, {"name", sc.name}, {"hash", ScenarioHash(sc)}};
  j["config"] = FieldsToJson(cfg);
  j["adp_iterations"] = o.adp_iterations;
  j["max_states"] = o.max_states;
  if (g.dry_run) {
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  LearningProblem problem(sc, cfg.aggregation, cfg.lookahead, cfg.controller);
  problem.set_disturbance_levels(cfg.disturbance_levels);
  const ExactDp dp = SolveExactDp(problem, o.max_states, g, j);
  if (o.adp_iterations > 0) CompareAdp(problem, cfg, dp, g, j);
  if (!o.out.empty()) {
    std::filesystem::create_directories(o.out);
    std::ofstream(o.out + "/dp_summary.json") << j.dump(2) << "\n";
    std::cout << "wrote                  " << o.out << "/dp_summary.json\n";
  }
  return kExitOk;
}

}  // namespace

RunFn SetupDp(CLI::App& app, GlobalOptions& g) {
  auto o = std::make_shared<DpOptions>();
  AddDpCommand(app, g, *o);
  return [o, &g]() -> int { return RunDp(*o, g); };
}

}  // namespace hhadp::cli
