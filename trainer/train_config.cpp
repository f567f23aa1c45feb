#include "trainer/train_config.h"

#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/toml_reader.h"

namespace hhadp {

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

TrainConfig ParseTrainConfig(const std::string& text, const std::string& where,
                             const Scenario& sc) {
  const toml::table root = ParseTomlText(text, where);
  TrainConfig c = DefaultTrainConfig(sc);
  for (const auto& [k, v] : root) {
    const std::string name(k.str());
    if (name != "aggregation" && name != "learner" && name != "table" && name != "problem")
      throw InputError(fmt::format(
          "{}: unknown table '{}' (expected aggregation, learner, table, problem)", where, name));
    if (!v.is_table()) throw InputError(fmt::format("{}: '{}' must be a table", where, name));
  }
  {
    StrictTomlTable r(root["aggregation"].as_table(), "aggregation", where);
    auto& a = c.aggregation;
    r.integer("epoch_width", a.epoch_width, 0);
    r.number("distance_width_m", a.distance_width_m);
    r.number("speed_width_kmh", a.speed_width_kmh);
    r.number("speed_min_kmh", a.speed_min_kmh);
    r.number("speed_max_kmh", a.speed_max_kmh);
    r.boolean("speed_all_groups", a.speed_all_groups);
    r.number("spread_width_kmh", a.spread_width_kmh);
    r.number("spread_max_kmh", a.spread_max_kmh);
    r.number("coupler_width_kN", a.coupler_width_kN);
    r.number("coupler_max_kN", a.coupler_max_kN);
    r.boolean("notch", a.notch);
    r.number("timer_width_s", a.timer_width_s);
    r.number("slack_width_s", a.slack_width_s);
    r.number("slack_min_s", a.slack_min_s);
    r.number("slack_max_s", a.slack_max_s);
    const int pg = r.choice("per_group_rules", {"auto", "yes", "no"});
    if (pg >= 0) a.per_group_rules = static_cast<AggregationConfig::PerGroup>(pg);
    r.boolean("tie_groups", a.tie_groups);
    r.finish();
    a.Validate(where);
  }
  {
    StrictTomlTable r(root["learner"].as_table(), "learner", where);
    auto& l = c.learner;
    const int alg = r.choice("algorithm", {"adp", "qlearning"});
    if (alg >= 0) l.algorithm = static_cast<Algorithm>(alg);
    r.integer("iterations", l.iterations, 1);
    r.integer("seed", l.seed, 0);
    r.integer("first_path_id", l.first_path_id, 0);
    r.integer("resample_every", l.resample_every, 1);
    const int st = r.choice("stepsize", {"harmonic", "one_over_n", "constant", "bakf"});
    if (st >= 0) l.stepsize = static_cast<StepsizeRule>(st);
    r.number("harmonic_a", l.harmonic_a);
    r.number("constant_alpha", l.constant_alpha);
    r.number("bakf_nu_target", l.bakf_nu_target);
    const int ex = r.choice("exploration", {"visit_decay", "epsilon_greedy", "none"});
    if (ex >= 0) l.exploration = static_cast<ExplorationRule>(ex);
    r.number("kappa", l.kappa);
    r.number("epsilon", l.epsilon);
    const int iv = r.choice("initial_value", {"zero", "heuristic"});
    if (iv >= 0) l.initial_value = static_cast<InitialValueRule>(iv);
    const int gd = r.choice("guide", {"none", "lcs"});
    if (gd >= 0) l.guide = static_cast<GuideRule>(gd);
    r.integer("guided_paths", l.guided_paths, 0);
    r.boolean("visited_first", l.visited_first);
    r.integer("moving_average_window", l.moving_average_window, 1);
    r.finish();
    try {
      l.Validate();
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", where, e.what()));
    }
  }
  {
    StrictTomlTable r(root["table"].as_table(), "table", where);
    const int st = r.choice("storage", {"auto", "dense", "hash"});
    if (st >= 0) c.table.storage = static_cast<TableStorage>(st);
    r.number("dense_max_mb", c.table.dense_max_mb);
    r.number("memory_limit_mb", c.table.memory_limit_mb);
    r.finish();
    if (!(c.table.memory_limit_mb > 0))
      throw InputError(fmt::format("{}: table.memory_limit_mb = {}: must be > 0", where,
                                   c.table.memory_limit_mb));
  }
  {
    StrictTomlTable r(root["problem"].as_table(), "problem", where);
    r.integer("disturbance_levels", c.disturbance_levels, 0);
    r.boolean("lookahead", c.lookahead.enabled);
    r.number("lookahead_step_s", c.lookahead.step_s);
    r.number("lookahead_disturbance_fraction", c.lookahead.disturbance_fraction);
    r.number("lookahead_speed_margin_kmh", c.lookahead.speed_margin_kmh);
    r.number("lookahead_release_margin_kmh", c.lookahead.release_margin_kmh);
    r.finish();
    try {
      c.lookahead.Validate();
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", where, e.what()));
    }
    if (c.disturbance_levels > 16)
      throw InputError(fmt::format("{}: problem.disturbance_levels = {}: must be <= 16", where,
                                   c.disturbance_levels));
  }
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

nlohmann::json ToJson(const LearnerOptions& l) {
  nlohmann::json j;
  j["algorithm"] = AlgorithmName(l.algorithm);
  j["iterations"] = l.iterations;
  j["seed"] = l.seed;
  j["first_path_id"] = l.first_path_id;
  j["resample_every"] = l.resample_every;
  j["stepsize"] = StepsizeName(l.stepsize);
  j["harmonic_a"] = l.harmonic_a;
  j["constant_alpha"] = l.constant_alpha;
  j["bakf_nu_target"] = l.bakf_nu_target;
  j["exploration"] = ExplorationName(l.exploration);
  j["kappa"] = l.kappa;
  j["epsilon"] = l.epsilon;
  j["initial_value"] = InitialValueName(l.initial_value);
  j["guide"] = GuideName(l.guide);
  j["guided_paths"] = l.guided_paths;
  j["visited_first"] = l.visited_first;
  j["moving_average_window"] = l.moving_average_window;
  return j;
}

nlohmann::json ToJson(const TrainConfig& c) {
  nlohmann::json j;
  const auto& a = c.aggregation;
  static const char* kPerGroup[] = {"auto", "yes", "no"};
  j["aggregation"] = {{"epoch_width", a.epoch_width},
                      {"distance_width_m", a.distance_width_m},
                      {"speed_width_kmh", a.speed_width_kmh},
                      {"speed_min_kmh", a.speed_min_kmh},
                      {"speed_max_kmh", a.speed_max_kmh},
                      {"speed_all_groups", a.speed_all_groups},
                      {"spread_width_kmh", a.spread_width_kmh},
                      {"spread_max_kmh", a.spread_max_kmh},
                      {"coupler_width_kN", a.coupler_width_kN},
                      {"coupler_max_kN", a.coupler_max_kN},
                      {"notch", a.notch},
                      {"timer_width_s", a.timer_width_s},
                      {"slack_width_s", a.slack_width_s},
                      {"slack_min_s", a.slack_min_s},
                      {"slack_max_s", a.slack_max_s},
                      {"per_group_rules", kPerGroup[static_cast<int>(a.per_group_rules)]},
                      {"tie_groups", a.tie_groups}};
  j["learner"] = ToJson(c.learner);
  j["table"] = {{"storage", StorageName(c.table.storage)},
                {"dense_max_mb", c.table.dense_max_mb},
                {"memory_limit_mb", c.table.memory_limit_mb}};
  j["problem"] = {{"disturbance_levels", c.disturbance_levels},
                  {"lookahead", c.lookahead.enabled},
                  {"lookahead_step_s", c.lookahead.step_s},
                  {"lookahead_disturbance_fraction", c.lookahead.disturbance_fraction},
                  {"lookahead_speed_margin_kmh", c.lookahead.speed_margin_kmh},
                  {"lookahead_release_margin_kmh", c.lookahead.release_margin_kmh}};
  return j;
}

std::string TrainConfigToToml(const TrainConfig& config) {
  // ToJson uses the TOML file's sections, keys and choice names, and a JSON scalar
  // (number with round-trip precision, string, boolean) is also a TOML value.
  std::string out;
  const nlohmann::json doc = ToJson(config);  // items() must not outlive it
  for (const auto& [section, keys] : doc.items()) {
    out += "[" + section + "]\n";
    for (const auto& [key, value] : keys.items()) out += key + " = " + value.dump() + "\n";
  }
  return out;
}

}  // namespace hhadp
