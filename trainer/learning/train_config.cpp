#include "trainer/learning/train_config.h"

#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "common/error.h"
#include "common/toml_archive.h"

namespace hhadp {

void ConvergenceOptions::Validate() const {
  auto fail = [](const char* key, auto value, const char* why) {
    throw InputError(fmt::format("convergence.{} = {}: {}", key, value, why));
  };
  if (convergence_trips < 0 || convergence_trips > 100000)
    fail("convergence_trips", convergence_trips, "must be in [0, 100000]");
  if (convergence_window < 1 || convergence_window > 1000)
    fail("convergence_window", convergence_window, "must be in [1, 1000]");
  if (!(cost_tolerance >= 0.0 && cost_tolerance <= 1.0))
    fail("cost_tolerance", cost_tolerance, "must be in [0, 1]");
  if (!(policy_tolerance >= 0.0 && policy_tolerance <= 1.0))
    fail("policy_tolerance", policy_tolerance, "must be in [0, 1]");
}

TrainConfig DefaultTrainConfig(const Scenario& sc) {
  TrainConfig c;
  AggregationConfig& a = c.aggregation;
  a.epoch_width = 0;
  a.distance_width_m = 100.0;
  a.notch = true;
  if (sc.rules.same_notch_all_groups || sc.train.groups() == 1) {
    // One decision for the train: fine bins are affordable (about 1.4e6 cells, dense).
    // The time slack carries the progress along the route (Case 1: one grade, one
    // limit); set distance_width_m for a route whose grade or limits change.
    a.distance_width_m = 0.0;
    a.slack_width_s = 2.0;
    a.slack_min_s = -20.0;
    a.slack_max_s = 120.0;
    a.speed_width_kmh = 0.5;
    a.speed_min_kmh = std::max(0.0, sc.rules.min_release_speed_kmh);
    a.speed_max_kmh = 85.0;
    a.timer_width_s = 2.0;
  } else {
    // Per-group notches and timers: coarse bins and a sparse table.
    a.speed_width_kmh = 1.0;
    a.speed_min_kmh = std::max(0.0, sc.rules.min_release_speed_kmh);
    a.speed_max_kmh = 85.0;
    a.timer_width_s = 10.0;
    c.table.storage = TableStorage::kAuto;
  }
  c.learner.resample_every = 1;
  // Departure from Algorithm 1 step 1 (V̄⁰ = 0), docs/LEARNING.md "Initial values".
  c.learner.initial_value = InitialValueRule::kHeuristic;
  return c;
}

void TrainConfig::Validate(const std::string& where) const {
  auto prefixed = [&where](auto&& check) {
    try {
      check();
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", where, e.what()));
    }
  };
  aggregation.Validate(where);
  prefixed([this] { learner.Validate(); });
  prefixed([this] { convergence.Validate(); });
  if (!(table.memory_limit_mb > 0))
    throw InputError(
        fmt::format("{}: table.memory_limit_mb = {}: must be > 0", where, table.memory_limit_mb));
  prefixed([this] { lookahead.Validate(); });
  prefixed([this] { controller.Validate(); });
  if (disturbance_levels < 0 || disturbance_levels > 16)
    throw InputError(fmt::format("{}: problem.disturbance_levels = {}: must be in 0..16", where,
                                 disturbance_levels));
}

TrainConfig ParseTrainConfig(const std::string& text, const std::string& where,
                             const Scenario& sc) {
  TrainConfig c = DefaultTrainConfig(sc);
  FieldsFromToml(text, where, &c);
  c.Validate(where);
  c.table.bakf = c.learner.stepsize == StepsizeRule::kBakf;
  return c;
}

TrainConfig LoadTrainConfig(const std::string& path, const Scenario& sc) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot open training file", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseTrainConfig(ss.str(), path, sc);
}

std::string TrainConfigToToml(const TrainConfig& config) {
  return FieldsToToml(config);
}

}  // namespace hhadp
