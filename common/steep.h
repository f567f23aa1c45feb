#pragma once
// Definition 1 of the paper (MODEL.md §3): a section is a steep downhill for a train
// if, with maximum rheostatic brake and no air brake, the train accelerates there
// at the section's speed limit.
#include <vector>

#include "common/scenario.h"

namespace hhadp {

struct SteepSection {
  double from_m = 0.0;
  double to_m = 0.0;
  double grade_permille = 0.0;
  double curve_radius_m = 0.0;  // 0 = tangent
  double speed_limit_mps = 0.0;
  double acceleration_mps2 = 0.0;  // whole train on this section, at its speed limit
  bool steep = false;
};

// Sections where grade, curve and limit are all constant, over the track table.
std::vector<SteepSection> SteepSections(const Scenario& scenario);

}  // namespace hhadp
