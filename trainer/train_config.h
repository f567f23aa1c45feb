#pragma once
// A training file (TOML, e.g. scenarios/train/case1.train.toml): the aggregation,
// the learner options, the table storage and the disturbance model. Every key is
// optional; missing keys keep DefaultTrainConfig(scenario). Unknown keys and bad
// values are InputErrors naming the file, key and value. Keys: docs/LEARNING.md.
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "common/scenario.h"
#include "trainer/aggregation.h"
#include "trainer/learner.h"
#include "trainer/lookahead.h"
#include "trainer/value_table.h"

namespace hhadp {

struct TrainConfig {
  AggregationConfig aggregation;
  LearnerOptions learner;
  TableOptions table;
  int disturbance_levels = 0;  // 0: continuous U[0, w_max] (MODEL.md §3)
  LookaheadOptions lookahead;  // rule look-ahead guard (trainer/lookahead.h)
};

// Defaults per scenario: groups tied to one notch (Case 1) aggregate
// distance × lead speed × notch × timer; per-group notches (Case 2) add every
// group's notch and timer, coarser bins, and a hash table.
TrainConfig DefaultTrainConfig(const Scenario& scenario);
TrainConfig ParseTrainConfig(const std::string& toml_text, const std::string& where,
                             const Scenario& scenario);
TrainConfig LoadTrainConfig(const std::string& path, const Scenario& scenario);
nlohmann::json ToJson(const TrainConfig& config);
// The configuration as a training TOML file that ParseTrainConfig reads back exactly
// (what a coordinator sends its workers in the run announcement).
std::string TrainConfigToToml(const TrainConfig& config);
nlohmann::json ToJson(const LearnerOptions& options);

}  // namespace hhadp
