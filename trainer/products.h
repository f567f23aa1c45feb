#pragma once
// The products of a training run (docs/LEARNING.md "Training products"), written the
// same way by the serial `hhadp train` and the distributed coordinator:
//
//   value_table.h5        the learned table (HDF5, self-describing; trainer/table_io.h);
//                         with ProductOptions::legal_fallback possibly a checked earlier
//                         one, the final table then in value_table_final.h5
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
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/scenario.h"
#include "trainer/learning_problem.h"
#include "trainer/train_config.h"
#include "trainer/value_table.h"

namespace hhadp {

class LegalTableKeeper;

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
  // Policy selection: when the final table's greedy trips break a rule and this keeper
  // holds a table whose trips broke none, that table is exported instead (the final one
  // goes to value_table_final.h5, and summary.json "exported_table" says so).
  const LegalTableKeeper* legal_fallback = nullptr;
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
// The greedy trips the products run: `eval_trips` if > 0, else 1 without disturbance and
// 20 with.
int GreedyTrips(const Scenario& scenario, int eval_trips);
// No rule broken, no epoch over a speed limit, in any trip.
bool BreaksNoRule(const GreedyCheck& check);

// Keeps a copy of the latest table, checked every `every_paths` applied paths, whose
// greedy trips broke no rule. Learning on a deterministic route alternates between
// legal and penalized stretches long after it first finds legal trips
// (docs/DISTRIBUTED.md), so a budget can end in a penalized one; the products then
// export the kept table (ProductOptions::legal_fallback). A check is `trips` greedy
// trips (GreedyTrips) and a table copy: about a millisecond per trip plus the table's
// size in memory.
class LegalTableKeeper {
 public:
  LegalTableKeeper(const LearningProblem& problem, Algorithm algorithm, std::uint64_t every_paths,
                   int trips);
  // Called with the table after `paths_applied` paths; checks when a check is due.
  void Offer(const ValueTable& table, std::uint64_t paths_applied);
  bool has() const { return kept_.has_value(); }
  const ValueTable& table() const { return *kept_; }
  std::uint64_t paths() const { return kept_paths_; }  // paths applied to the kept table
  const GreedyCheck& check() const { return kept_check_; }
  int checks() const { return checks_; }

 private:
  const LearningProblem& problem_;
  Algorithm algorithm_;
  std::uint64_t every_paths_;
  int trips_;
  std::uint64_t next_check_;
  int checks_ = 0;
  std::optional<ValueTable> kept_;
  std::uint64_t kept_paths_ = 0;
  GreedyCheck kept_check_;
};

}  // namespace hhadp
