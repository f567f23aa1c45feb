#pragma once
// The products of a training run (docs/LEARNING.md "Training products"), written the
// same way by the serial `hhadp train` and the distributed coordinator:
//
//   value_table.h5        the learned table (HDF5, self-describing; trainer/table_io.h)
//   value_table.csv       the same as CSV (ProductOptions::csv)
//   policy.csv            greedy action per pre-decision cell met in the greedy trips
//   convergence.csv       iteration,objective_kN2,moving_average_kN2 (one row per path)
//   greedy_trajectory.csv greedy trip 0 on the group model (docs/FORMATS.md columns)
//   train.toml            the training file used (TrainConfigToToml when none given)
//   summary.json          scenario (name, hash, path), aggregation, config, options,
//                         iterations, hhadp version, training figures (summary_extra
//                         merged in), greedy-trip results
//   trajectory.png/.svg, couplers.png/.svg, convergence.png/.svg  (report::MakePlot;
//                         a missing gnuplot is a warning, never a failure)
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/scenario.h"
#include "trainer/learning_problem.h"
#include "trainer/train_config.h"
#include "trainer/value_table.h"

namespace hhadp {

struct ProductOptions {
  bool csv = false;           // also write value_table.csv
  bool plots = true;          // trajectory, couplers and convergence plots (gnuplot)
  int eval_trips = 0;         // greedy trips; 0: 1 without disturbance, 20 with
  std::string scenario_path;  // recorded in summary.json
  std::string config_text;    // written to train.toml; empty: TrainConfigToToml(config)
  // Iterations recorded in the table file and summary; 0: objective_N2_per_path.size().
  std::uint64_t iterations = 0;
  int moving_average_window = 0;  // 0: config.learner.moving_average_window
  std::ostream* log = nullptr;    // one-line results ("greedy trips ...", "wrote ..."); null: none
};

// What the greedy trips with the learned table did (also in summary.json "greedy").
struct GreedyCheck {
  int trips = 0;
  double objective_mean_N2 = 0.0;
  double objective_max_N2 = 0.0;
  double objective_min_N2 = 0.0;
  long rule_violations = 0;  // any rule, speed limit and lateness included
  int speed_violation_epochs = 0;
  double latest_arrival_s = 0.0;
  long fallbacks = 0;
  std::vector<double> notch_share;  // per notch of the scenario, mean over trips
};

// Writes every product above into `dir` (created if needed). `table` must have been
// learned for `problem` with config.learner.algorithm. `summary_extra` (an object or
// null) is merged into summary.json's "training" object (wall time, paths/s, workers,
// ...). Throws InputError when a file cannot be written; plots only warn (to log).
GreedyCheck WriteTrainingProducts(const std::string& dir, const Scenario& scenario,
                                  const TrainConfig& config, const LearningProblem& problem,
                                  const ValueTable& table,
                                  const std::vector<double>& objective_N2_per_path,
                                  const nlohmann::json& summary_extra,
                                  const ProductOptions& options);

// convergence.csv alone (iteration from 1, objective and trailing moving average in kN²).
void WriteConvergenceCsv(const std::string& path, const std::vector<double>& objective_N2_per_path,
                         int moving_average_window);

// Greedy trips of a table policy on the group model (no files).
GreedyCheck RunGreedyTrips(const LearningProblem& problem, const ValueTable& table,
                           Algorithm algorithm, int trips);

}  // namespace hhadp
