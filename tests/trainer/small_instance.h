#pragma once
// A small instance for the exact-DP oracle and fast learner tests: 2 groups, a
// 3 km route over two grades, short rule timers, coarse bins.
#include <string>

#include <fmt/format.h>

#include "common/scenario.h"
#include "trainer/learning/aggregation.h"

namespace hhadp::testing {

inline Scenario SmallScenario(double w_max_mps2, bool tied = false) {
  const std::string text = fmt::format(R"(
[scenario]
name = "small"
[train]
locomotives = 2
wagons_per_group = 54
[case]
route_length_m = 3000.0
initial_speed_kmh = 70.0
trip_time_s = 260.0
decision_step_s = 2.0
disturbance_max_mps2 = {}
seed = 3
[rules]
air_filled_time_s = 30.0
min_hold_s = 16.0
min_release_speed_kmh = 35.0
same_notch_all_groups = {}
[[track.grade]]
from_m = 0.0
to_m = 2000.0
grade_permille = -12.0
[[track.grade]]
from_m = 2000.0
to_m = 5000.0
grade_permille = -9.0
[[track.speed_limit]]
from_m = 0.0
to_m = 5000.0
speed_limit_kmh = 80.0
)",
                                       w_max_mps2, tied ? "true" : "false");
  return ParseScenario(text, "small.toml");
}

// Epoch (width 1, as the exact DP needs) x lead speed x notch and timer per group.
inline AggregationConfig SmallAggregation() {
  AggregationConfig a;
  a.epoch_width = 1;
  a.distance_width_m = 0.0;
  a.speed_width_kmh = 2.0;
  a.speed_min_kmh = 60.0;
  a.speed_max_kmh = 84.0;
  a.notch = true;
  a.timer_width_s = 8.0;
  return a;
}

}  // namespace hhadp::testing
