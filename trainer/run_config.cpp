#include "trainer/run_config.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"

namespace hhadp {

using nlohmann::json;

std::string RunConfigToJson(const RunConfig& c) {
  const auto& a = c.aggregation;
  const auto& l = c.learner;
  json j;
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
                      {"per_group_rules", static_cast<int>(a.per_group_rules)}};
  j["learner"] = {{"algorithm", static_cast<int>(l.algorithm)},
                  {"iterations", l.iterations},
                  {"seed", l.seed},
                  {"first_path_id", l.first_path_id},
                  {"resample_every", l.resample_every},
                  {"stepsize", static_cast<int>(l.stepsize)},
                  {"harmonic_a", l.harmonic_a},
                  {"constant_alpha", l.constant_alpha},
                  {"bakf_nu_target", l.bakf_nu_target},
                  {"exploration", static_cast<int>(l.exploration)},
                  {"kappa", l.kappa},
                  {"epsilon", l.epsilon},
                  {"moving_average_window", l.moving_average_window}};
  j["table"] = {{"storage", static_cast<int>(c.table.storage)},
                {"dense_max_mb", c.table.dense_max_mb},
                {"memory_limit_mb", c.table.memory_limit_mb},
                {"bakf", c.table.bakf}};
  j["disturbance_levels"] = c.disturbance_levels;
  return j.dump();
}

RunConfig RunConfigFromJson(const std::string& text) {
  RunConfig c;
  try {
    const json j = json::parse(text);
    const json& a = j.at("aggregation");
    auto& ag = c.aggregation;
    ag.epoch_width = a.at("epoch_width").get<int>();
    ag.distance_width_m = a.at("distance_width_m").get<double>();
    ag.speed_width_kmh = a.at("speed_width_kmh").get<double>();
    ag.speed_min_kmh = a.at("speed_min_kmh").get<double>();
    ag.speed_max_kmh = a.at("speed_max_kmh").get<double>();
    ag.speed_all_groups = a.at("speed_all_groups").get<bool>();
    ag.spread_width_kmh = a.at("spread_width_kmh").get<double>();
    ag.spread_max_kmh = a.at("spread_max_kmh").get<double>();
    ag.coupler_width_kN = a.at("coupler_width_kN").get<double>();
    ag.coupler_max_kN = a.at("coupler_max_kN").get<double>();
    ag.notch = a.at("notch").get<bool>();
    ag.timer_width_s = a.at("timer_width_s").get<double>();
    ag.per_group_rules = static_cast<AggregationConfig::PerGroup>(a.at("per_group_rules").get<int>());
    const json& l = j.at("learner");
    auto& lo = c.learner;
    lo.algorithm = static_cast<Algorithm>(l.at("algorithm").get<int>());
    lo.iterations = l.at("iterations").get<std::uint64_t>();
    lo.seed = l.at("seed").get<std::uint64_t>();
    lo.first_path_id = l.at("first_path_id").get<std::uint64_t>();
    lo.resample_every = l.at("resample_every").get<std::uint64_t>();
    lo.stepsize = static_cast<StepsizeRule>(l.at("stepsize").get<int>());
    lo.harmonic_a = l.at("harmonic_a").get<double>();
    lo.constant_alpha = l.at("constant_alpha").get<double>();
    lo.bakf_nu_target = l.at("bakf_nu_target").get<double>();
    lo.exploration = static_cast<ExplorationRule>(l.at("exploration").get<int>());
    lo.kappa = l.at("kappa").get<double>();
    lo.epsilon = l.at("epsilon").get<double>();
    lo.moving_average_window = l.at("moving_average_window").get<int>();
    const json& t = j.at("table");
    c.table.storage = static_cast<TableStorage>(t.at("storage").get<int>());
    c.table.dense_max_mb = t.at("dense_max_mb").get<double>();
    c.table.memory_limit_mb = t.at("memory_limit_mb").get<double>();
    c.table.bakf = t.at("bakf").get<bool>();
    c.disturbance_levels = j.at("disturbance_levels").get<int>();
  } catch (const json::exception& e) {
    throw InputError(fmt::format("run configuration: {}", e.what()));
  }
  c.aggregation.Validate("run configuration");
  c.learner.Validate();
  return c;
}

}  // namespace hhadp
