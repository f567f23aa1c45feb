// `hhadp train`: learn a value table (ADP Algorithm 1 or Q-learning), serially in this
// process or with a local coordinator and N worker processes, and write its products
// (docs/LEARNING.md, docs/DISTRIBUTED.md). Setup and run: app/training.h.
#include <iostream>

#include "app/cli.h"
#include "app/training.h"

namespace hhadp::cli {

RunFn SetupTrain(CLI::App& app, GlobalOptions& g) {
  auto f = std::make_shared<TrainingFlags>();
  CLI::App* sub =
      app.add_subcommand("train", "Learn a value table (ADP Algorithm 1 or Q-learning)");
  sub->footer(
      "Writes DIR/value_table.h5 (and .csv with --csv), DIR/policy.csv, DIR/convergence.csv,\n"
      "DIR/summary.json, DIR/train.toml (the resolved training configuration),\n"
      "DIR/greedy_trajectory.csv and the plots DIR/trajectory.png, couplers.png,\n"
      "convergence.png (+ .svg).\n"
      "By default (--workers 2) a coordinator runs in this process and 2 worker processes\n"
      "simulate the sample paths, over Cyclone DDS on this host (docs/DISTRIBUTED.md); their\n"
      "logs go to DIR/logs/. --workers 0 trains serially in this one process\n"
      "(bit-reproducible, no DDS). --dry-run prints the whole resolved run.\n"
      "Examples:\n"
      "  hhadp train --scenario scenarios/case1.toml --out runs/case1\n"
      "  hhadp train --scenario scenarios/case1.toml --workers 0 --out runs/case1-serial\n"
      "  hhadp train --scenario scenarios/case2.toml --config scenarios/train/case2.train.toml "
      "--out runs/case2 --iterations 20000");
  AddTrainingFlags(sub, *f, Execution::kLocalWorkers);
  AddDryRunFlag(sub, g, "the resolved run (scenario, training, products, coordinator, workers)");
  return [f, &g]() -> int {
    const TrainingRequest r = ResolveTrainingRequest(*f, Execution::kLocalWorkers);
    if (g.dry_run) {
      std::cout << r.ToJson().dump(2) << "\n";
      return kExitOk;
    }
    return RunTraining(r, g);
  };
}

}  // namespace hhadp::cli
