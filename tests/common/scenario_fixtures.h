#pragma once
// Scenarios built in code for tests (no files needed).
#include <string>

#include "common/scenario.h"
#include "common/units.h"

namespace hhadp::test {

inline std::string SourcePath(const std::string& rel) {
  return std::string(HHADP_SOURCE_DIR) + "/" + rel;
}

inline Scenario Case1() {
  return LoadScenario(SourcePath("scenarios/case1.toml"));
}
inline Scenario Case2() {
  return LoadScenario(SourcePath("scenarios/case2.toml"));
}

// A uniform straight line of `length_m` at `grade_permille`, limit `limit_kmh`.
inline Scenario Uniform(double grade_permille, double route_m, double trip_s, double v0_kmh,
                        double limit_kmh = 80.0) {
  Scenario s;
  s.name = "uniform";
  s.trip.route_length_m = route_m;
  s.trip.trip_time_s = trip_s;
  s.trip.initial_speed_kmh = v0_kmh;
  const double cover = route_m + s.train.train_length_m() + 100.0;
  s.track.grade_permille = {{0.0, cover, grade_permille}};
  s.track.speed_limit_mps = {{0.0, cover, kmh_to_mps(limit_kmh)}};
  return s;
}

}  // namespace hhadp::test
