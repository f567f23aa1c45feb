#pragma once
// The products of a training run (docs/LEARNING.md "Training products"), written the
// same way whatever executed the run (serial, local workers, a coordinator):
//
//   value_table.h5        the final table (HDF5, self-describing; trainer/learning/table_io.h)
//   value_table.csv       the same as CSV (ProductOptions::csv)
//   policy.csv            greedy action per pre-decision cell met in the greedy trips
//   convergence.csv       iteration,objective_kN2,moving_average_kN2 (one row per path)
//   greedy_checks.csv one row per convergence test (trainer/policies/convergence.h)
//   greedy_trajectory.csv greedy trip 0 on the group model (docs/FORMATS.md columns)
//   train.toml            the resolved training configuration (flags included)
//   summary.json          scenario (name, hash, path, trip time, notches), aggregation,
//                         config, iterations, hhadp version, training figures
//                         (summary_extra merged in), greedy-trip results, the
//                         convergence test's verdict
//   trajectory.png/.svg, couplers.png/.svg, convergence.png/.svg  (report::MakePlot;
//                         a missing gnuplot is a warning, never a failure)
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/scenario.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/train_config.h"
#include "trainer/learning/value_table.h"
#include "trainer/policies/convergence.h"
#include "trainer/policies/greedy_check.h"

namespace hhadp {

struct ProductOptions {
  bool csv = false;           // also write value_table.csv
  bool plots = true;          // trajectory, couplers and convergence plots (gnuplot)
  std::string scenario_path;  // recorded in summary.json
  // Iterations recorded in the table file and summary; 0: objective_N2_per_path.size().
  std::uint64_t iterations = 0;
  int moving_average_window = 0;  // 0: config.learner.moving_average_window
  std::ostream* log = nullptr;    // one-line results ("greedy trips ...", "wrote ..."); null: none
  // The run's convergence tests (summary.json "convergence", greedy_checks.csv and
  // the greedy points of the convergence plot); null: none.
  const ConvergenceMonitor* convergence = nullptr;
};

// Writes every product above into `dir` (created if needed). `table` must have been
// learned for `problem` with config.learner.algorithm; `greedy` is its greedy trips
// (RunGreedy with the first trip's records kept; policy.csv, greedy_trajectory.csv and
// summary.json "greedy"). `summary_extra` (an object or null) is merged into
// summary.json's "training" object (wall time, paths/s, workers, ...). Throws
// InputError when a file cannot be written; plots only warn (to log).
void WriteTrainingProducts(const std::string& dir, const Scenario& scenario,
                           const TrainConfig& config, const LearningProblem& problem,
                           const ValueTable& table, const GreedyRun& greedy,
                           const std::vector<double>& objective_N2_per_path,
                           const nlohmann::json& summary_extra, const ProductOptions& options);

// convergence.csv alone (iteration from 1, objective and trailing moving average in kN²).
void WriteConvergenceCsv(const std::string& path, const std::vector<double>& objective_N2_per_path,
                         int moving_average_window);

}  // namespace hhadp
