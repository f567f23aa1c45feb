#pragma once
// External forces on one mass point (a group or a vehicle), MODEL.md §3, SI units.
// Shared by the group model, the full model and the reference integrator so that
// they differ only in how they integrate.
#include <algorithm>

#include "common/scenario.h"
#include "common/track.h"
#include "common/units.h"

namespace hhadp {

// Per-mass constants of the force law.
struct MassProperties {
  double mass_kg = 0.0;
  double braked_mass_kg = 0.0;  // mass under air brake (wagons; locomotives if enabled)
  double rheostatic_N = 0.0;    // maximum rheostatic brake of the locomotives in this mass
  double head_offset_m = 0.0;   // distance from the train's head to this mass's head
  double length_m = 0.0;        // track length the mass occupies
};

// Davis running resistance M^R = m (c0 + c1 v + c2 v^2), Eq (3). v ≥ 0 assumed (descent).
inline double DavisForce_N(const TrainParams& p, double mass_kg, double speed_mps) {
  const double v = std::max(0.0, speed_mps);
  return mass_kg *
         (p.davis_c0_N_per_kg + v * (p.davis_c1_Ns_per_m_kg + v * p.davis_c2_Ns2_per_m2_kg));
}

// Grade and curve resistance over the span [tail, head], Eq (4)–(5): m g (grade/1000 + 700/R/1000).
inline double LineForce_N(const Track& track, double mass_kg, double tail_m, double head_m) {
  return mass_kg * kGravity_mps2 * track.mean_line_resistance_N_per_kN(tail_m, head_m) * 1e-3;
}

// Air brake B = φ_h(v)·ϑ_h·β·m·g with β the service coefficient currently developed.
inline double AirBrakeForce_N(const BrakeParams& b, double braked_mass_kg, double speed_mps,
                              double developed_coefficient) {
  return b.friction_coefficient(speed_mps) * b.braking_ratio * developed_coefficient *
         braked_mass_kg * kGravity_mps2;
}

// The dynamic brake's target under command `command_N`: clipped to [0, envelope(v)].
inline double DynamicBrakeTarget_N(const TrainParams& p, double command_N, double speed_mps) {
  return std::clamp(command_N, 0.0, p.dynamic_brake_envelope_N(speed_mps));
}
// Dynamic-brake force `tau_s` into a step that starts at `from_N`, moving towards
// `target_N` (DynamicBrakeTarget_N) at most at train.dynamic_brake_rate_N_per_s.
inline double DynamicBrakeRampTo_N(const TrainParams& p, double from_N, double target_N,
                                   double tau_s) {
  const double reach = p.dynamic_brake_rate_N_per_s * tau_s;
  return from_N + std::clamp(target_N - from_N, -reach, reach);
}
// The same from the command (MODEL.md §9): its target at speed v, reached at that rate.
inline double DynamicBrakeRamp_N(const TrainParams& p, double from_N, double command_N,
                                 double speed_mps, double tau_s) {
  return DynamicBrakeRampTo_N(p, from_N, DynamicBrakeTarget_N(p, command_N, speed_mps), tau_s);
}

// Net external force (positive forward) on a mass, Eq (1)/(7) without coupler terms,
// with `dynamic_brake_N` the locomotives' dynamic brake acting on it.
inline double ExternalForce_N(const TrainParams& p, const BrakeParams& b, const Track& track,
                              const MassProperties& m, double speed_mps, double tail_m,
                              double head_m, double developed_coefficient, double disturbance_mps2,
                              double dynamic_brake_N) {
  return -dynamic_brake_N - DavisForce_N(p, m.mass_kg, speed_mps) -
         LineForce_N(track, m.mass_kg, tail_m, head_m) -
         AirBrakeForce_N(b, m.braked_mass_kg, speed_mps, developed_coefficient) +
         m.mass_kg * disturbance_mps2;
}

}  // namespace hhadp
