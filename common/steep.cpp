#include "common/steep.h"

#include <algorithm>

#include "common/forces.h"
#include "common/track.h"

namespace hhadp {

std::vector<SteepSection> SteepSections(const Scenario& sc) {
  const Track track(sc.track);
  std::vector<double> cuts = track.profile_breaks_m();
  for (const auto& s : sc.track.speed_limit_mps) {
    cuts.push_back(s.from_m);
    cuts.push_back(s.to_m);
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  const auto& tp = sc.train;
  const double mass = tp.total_mass_kg();
  const double rheostatic = tp.locomotives * tp.rheostatic_brake_max_N;
  std::vector<SteepSection> out;
  for (size_t k = 0; k + 1 < cuts.size(); ++k) {
    if (cuts[k] >= track.length_m()) break;
    const double mid = 0.5 * (cuts[k] + cuts[k + 1]);
    SteepSection s;
    s.from_m = cuts[k];
    s.to_m = cuts[k + 1];
    s.grade_permille = track.grade_permille_at(mid);
    s.curve_radius_m = track.curve_radius_m_at(mid);
    s.speed_limit_mps = track.speed_limit_mps_at(mid);
    const double line = LineForce_N(track, mass, mid, mid);  // whole train on this section
    const double force = -rheostatic - DavisForce_N(tp, mass, s.speed_limit_mps) - line;
    s.acceleration_mps2 = force / mass;
    s.steep = s.acceleration_mps2 > 0.0;
    out.push_back(s);
  }
  return out;
}

}  // namespace hhadp
