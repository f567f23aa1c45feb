#pragma once
// What a worker needs to reproduce the coordinator's learning problem exactly:
// the resolved scenario, the aggregation and the learner options, carried in the
// run announcement as JSON (the scenario as its resolved TOML).
#include <string>

#include "trainer/aggregation.h"
#include "trainer/learner.h"
#include "trainer/value_table.h"

namespace hhadp {

struct RunConfig {
  AggregationConfig aggregation;
  LearnerOptions learner;
  TableOptions table;
  int disturbance_levels = 0;  // LearningProblem::set_disturbance_levels
};

std::string RunConfigToJson(const RunConfig& config);
// Throws InputError on a malformed or incomplete document.
RunConfig RunConfigFromJson(const std::string& json);

}  // namespace hhadp
