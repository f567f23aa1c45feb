#pragma once
// Unit conversions and physical constants. Everything inside hhadp is SI; these
// helpers are used only at I/O boundaries (scenario files, CSV, console).

namespace hhadp {

inline constexpr double kGravity_mps2 = 9.81;  // MODEL.md §3
inline constexpr double kKmhPerMps = 3.6;

constexpr double kmh_to_mps(double speed_kmh) {
  return speed_kmh / kKmhPerMps;
}
constexpr double mps_to_kmh(double speed_mps) {
  return speed_mps * kKmhPerMps;
}
constexpr double N_to_kN(double force_N) {
  return force_N * 1e-3;
}
constexpr double kN_to_N(double force_kN) {
  return force_kN * 1e3;
}
constexpr double N2_to_kN2(double squared_force_N2) {
  return squared_force_N2 * 1e-6;
}
constexpr double J_to_MWh(double energy_J) {
  return energy_J / 3.6e9;
}
constexpr double kPa_to_Pa(double pressure_kPa) {
  return pressure_kPa * 1e3;
}

}  // namespace hhadp
