#include "common/scenario.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "common/error.h"
#include "common/toml_archive.h"
#include "common/units.h"

namespace hhadp {

double TrainParams::group_length_m() const {
  return locomotive_length_m + wagons_per_group * wagon_length_m + wagons_per_group * coupler_gap_m;
}

double TrainParams::train_length_m() const {
  return locomotives * group_length_m() + (locomotives - 1) * coupler_gap_m;
}

double TrainParams::dynamic_brake_envelope_N(double speed_mps) const {
  if (dynamic_brake_power_max_W <= 0.0 || speed_mps <= 0.0) return rheostatic_brake_max_N;
  return std::min(rheostatic_brake_max_N, dynamic_brake_power_max_W / speed_mps);
}

double TrainParams::group_coupler_series() const {
  return group_coupling == GroupCoupling::kEquivalent ? wagons_per_group + 1.0 : 1.0;
}

double BrakeParams::service_coefficient(double reduction_kPa) const {
  if (reduction_kPa <= 0.0) return 0.0;
  const auto& x = service_reductions_kPa;
  const auto& y = service_coefficients;
  if (reduction_kPa <= x.front()) return y.front();
  if (reduction_kPa >= x.back()) return y.back();
  const auto it = std::upper_bound(x.begin(), x.end(), reduction_kPa);
  const size_t k = static_cast<size_t>(it - x.begin());
  const double s = (reduction_kPa - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + s * (y[k] - y[k - 1]);
}

int Scenario::epochs() const {
  return static_cast<int>(std::floor(trip.trip_time_s / trip.decision_step_s + 1e-9));
}

namespace {

// ---- validation helpers: "<where>: <key> = <value>: <why>" ----
constexpr double kMaxRouteLength_m = 1e6;
constexpr double kMaxEpochs = 1e6;

[[noreturn]] void Bad(const std::string& where, const std::string& key, double value,
                      const std::string& why) {
  throw InputError(fmt::format("{}: {} = {}: {}", where, key, value, why));
}
void Positive(const std::string& w, const std::string& key, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) Bad(w, key, v, "must be a finite number > 0");
}
void NonNegative(const std::string& w, const std::string& key, double v) {
  if (!(v >= 0.0) || !std::isfinite(v)) Bad(w, key, v, "must be a finite number >= 0");
}

void ValidateTrain(const std::string& w, const TrainParams& t) {
  if (t.locomotives < 1 || t.locomotives > kMaxGroups)
    Bad(w, "train.locomotives", t.locomotives, fmt::format("must be between 1 and {}", kMaxGroups));
  if (t.wagons_per_group < 0 || t.wagons_per_group > 1000)
    Bad(w, "train.wagons_per_group", t.wagons_per_group, "must be between 0 and 1000");
  Positive(w, "train.locomotive_mass_kg", t.locomotive_mass_kg);
  Positive(w, "train.wagon_mass_kg", t.wagon_mass_kg);
  Positive(w, "train.locomotive_length_m", t.locomotive_length_m);
  Positive(w, "train.wagon_length_m", t.wagon_length_m);
  NonNegative(w, "train.coupler_gap_m", t.coupler_gap_m);
  Positive(w, "train.coupler_stiffness_N_per_m", t.coupler_stiffness_N_per_m);
  NonNegative(w, "train.coupler_damping_Ns_per_m", t.coupler_damping_Ns_per_m);
  NonNegative(w, "train.davis_c0_N_per_kg", t.davis_c0_N_per_kg);
  NonNegative(w, "train.davis_c1_Ns_per_m_kg", t.davis_c1_Ns_per_m_kg);
  NonNegative(w, "train.davis_c2_Ns2_per_m2_kg", t.davis_c2_Ns2_per_m2_kg);
  NonNegative(w, "train.rheostatic_brake_max_N", t.rheostatic_brake_max_N);
  NonNegative(w, "train.dynamic_brake_power_max_W", t.dynamic_brake_power_max_W);
  Positive(w, "train.dynamic_brake_rate_N_per_s", t.dynamic_brake_rate_N_per_s);
}

// The service table (reduction -> coefficient) and the notches, which must be in it.
void ValidateBrakeTable(const std::string& w, const BrakeParams& b) {
  if (b.service_reductions_kPa.empty() ||
      b.service_reductions_kPa.size() != b.service_coefficients.size())
    Bad(w, "brake.service_coefficients (length)",
        static_cast<double>(b.service_coefficients.size()),
        fmt::format("must be non-empty and as long as brake.service_reductions_kPa ({})",
                    b.service_reductions_kPa.size()));
  for (size_t i = 0; i < b.service_reductions_kPa.size(); ++i) {
    Positive(w, fmt::format("brake.service_reductions_kPa[{}]", i), b.service_reductions_kPa[i]);
    if (i > 0 && b.service_reductions_kPa[i] <= b.service_reductions_kPa[i - 1])
      Bad(w, fmt::format("brake.service_reductions_kPa[{}]", i), b.service_reductions_kPa[i],
          "must be strictly increasing");
    const double c = b.service_coefficients[i];
    if (!(c > 0.0 && c <= 1.0))
      Bad(w, fmt::format("brake.service_coefficients[{}]", i), c, "must be in (0, 1]");
  }
  if (b.notches_kPa.size() < 2)
    Bad(w, "brake.notches_kPa (length)", static_cast<double>(b.notches_kPa.size()),
        "needs release (0) and at least one brake notch");
  if (b.notches_kPa.size() > 8)
    Bad(w, "brake.notches_kPa (length)", static_cast<double>(b.notches_kPa.size()),
        "at most 8 notches are supported");
  if (b.notches_kPa[0] != 0.0)
    Bad(w, "brake.notches_kPa[0]", b.notches_kPa[0], "must be 0 (release)");
  for (size_t i = 1; i < b.notches_kPa.size(); ++i) {
    const double n = b.notches_kPa[i];
    const std::string key = fmt::format("brake.notches_kPa[{}]", i);
    if (n <= b.notches_kPa[i - 1]) Bad(w, key, n, "notches must be strictly increasing");
    const auto& tab = b.service_reductions_kPa;
    if (std::find(tab.begin(), tab.end(), n) == tab.end())
      Bad(w, key, n,
          fmt::format("unknown notch: no service coefficient for this reduction (table has {})",
                      fmt::join(tab, ", ")));
  }
}

void ValidateBrake(const std::string& w, const BrakeParams& b) {
  ValidateBrakeTable(w, b);
  Positive(w, "brake.braking_ratio", b.braking_ratio);
  Positive(w, "brake.friction_a", b.friction_a);
  NonNegative(w, "brake.friction_b_kmh", b.friction_b_kmh);
  NonNegative(w, "brake.friction_c", b.friction_c);
  Positive(w, "brake.friction_d_kmh", b.friction_d_kmh);
  Positive(w, "brake.pipe_pressure_kPa", b.pipe_pressure_kPa);
  Positive(w, "brake.pipe_propagation_speed_mps", b.pipe_propagation_speed_mps);
  NonNegative(w, "brake.radio_delay_s", b.radio_delay_s);
  Positive(w, "brake.apply_time_constant_s", b.apply_time_constant_s);
  Positive(w, "brake.release_time_constant_s", b.release_time_constant_s);
}

void ValidateRules(const std::string& w, const RuleParams& rules) {
  NonNegative(w, "rules.air_filled_time_s", rules.air_filled_time_s);
  NonNegative(w, "rules.min_hold_s", rules.min_hold_s);
  NonNegative(w, "rules.min_release_speed_kmh", rules.min_release_speed_kmh);
}

void ValidateCase(const std::string& w, const CaseParams& c) {
  Positive(w, "case.route_length_m", c.route_length_m);
  if (c.route_length_m > kMaxRouteLength_m)
    Bad(w, "case.route_length_m", c.route_length_m,
        fmt::format("must be at most {} m (a descent, not a continent)", kMaxRouteLength_m));
  Positive(w, "case.trip_time_s", c.trip_time_s);
  Positive(w, "case.decision_step_s", c.decision_step_s);
  if (c.trip_time_s / c.decision_step_s > kMaxEpochs)
    Bad(w, "case.trip_time_s", c.trip_time_s,
        fmt::format("more than {} decision epochs of case.decision_step_s = {} s", kMaxEpochs,
                    c.decision_step_s));
  NonNegative(w, "case.initial_speed_kmh", c.initial_speed_kmh);
  NonNegative(w, "case.disturbance_max_mps2", c.disturbance_max_mps2);
  NonNegative(w, "case.violation_penalty_N2", c.violation_penalty_N2);
  Positive(w, "case.disturbance_correlation_time_s", c.disturbance_correlation_time_s);
}

void ValidateBaselines(const std::string& w, const BaselineParams& baselines, int locomotives) {
  auto fraction = [&](const char* key, double v) {
    if (!(v >= 0.0 && v <= 1.0)) Bad(w, key, v, "must be a fraction of F_max in [0, 1]");
  };
  fraction("baselines.fence_base_fraction", baselines.fence_base_fraction);
  fraction("baselines.const_db_fraction", baselines.const_db_fraction);
  NonNegative(w, "baselines.sync_db_margin_kmh", baselines.sync_db_margin_kmh);
  if (baselines.fence_mode_damping_Ns_per_m.size() + 1 > static_cast<size_t>(locomotives))
    throw InputError(fmt::format(
        "{}: baselines.fence_mode_damping_Ns_per_m: {} gains for {} locomotives: at most one "
        "per mode of the group chain, locomotives - 1",
        w, baselines.fence_mode_damping_Ns_per_m.size(), locomotives));
  for (double c : baselines.fence_mode_damping_Ns_per_m)
    NonNegative(w, "baselines.fence_mode_damping_Ns_per_m", c);
}

// The time steps nest: full-model steps divide the decision step, which fits in the trip.
void ValidateSteps(const std::string& w, const CaseParams& trip, const SimulationParams& sim) {
  if (trip.trip_time_s < trip.decision_step_s)
    Bad(w, "case.trip_time_s", trip.trip_time_s, "must be at least one decision step");
  if (sim.group_substeps < 1 || sim.group_substeps > 64)
    Bad(w, "simulation.group_substeps", sim.group_substeps, "must be between 1 and 64");
  Positive(w, "simulation.full_model_step_s", sim.full_model_step_s);
  if (sim.full_model_step_s > trip.decision_step_s)
    Bad(w, "simulation.full_model_step_s", sim.full_model_step_s,
        "must not exceed case.decision_step_s");
  const double ratio = trip.decision_step_s / sim.full_model_step_s;
  if (std::abs(ratio - std::round(ratio)) > 1e-9 * ratio)
    Bad(w, "simulation.full_model_step_s", sim.full_model_step_s,
        "must divide case.decision_step_s into a whole number of steps");
}

void ValidateTrack(const std::string& w, const TrackTables& track, double cover_m) {
  ValidateTrackTable(track.grade_permille, w + ": track.grade", true, cover_m, false);
  ValidateTrackTable(track.speed_limit_mps, w + ": track.speed_limit", true, cover_m, true);
  ValidateTrackTable(track.curve_radius_m, w + ": track.curve", false, 0.0, true);
  for (size_t i = 0; i < track.grade_permille.size(); ++i)
    if (std::abs(track.grade_permille[i].value) > 100.0)
      Bad(w, fmt::format("track.grade[{}].grade_permille", i), track.grade_permille[i].value,
          "must be within ±100 ‰");
}

// The trip can be driven: the initial speed within the limits where the train stands,
// the trip time at least the route at the speed limits.
void ValidateFeasible(const std::string& w, const Scenario& sc) {
  // Speed limit must admit the initial speed everywhere the train stands at t = 0.
  const Track tr(sc.track);
  const double v0_limit = tr.min_speed_limit_mps(0.0, sc.train.train_length_m());
  if (kmh_to_mps(sc.trip.initial_speed_kmh) > v0_limit + 1e-9)
    Bad(w, "case.initial_speed_kmh", sc.trip.initial_speed_kmh,
        fmt::format("exceeds the speed limit {} km/h where the train stands at t = 0",
                    mps_to_kmh(v0_limit)));
  // T too short: even at the speed limit everywhere (head of train), the route takes longer.
  const double head0_m = sc.train.train_length_m();
  double min_time_s = 0.0;
  for (const auto& s : sc.track.speed_limit_mps) {
    const double a = std::max(s.from_m, head0_m);
    const double e = std::min(s.to_m, head0_m + sc.trip.route_length_m);
    if (e > a) min_time_s += (e - a) / s.value;
  }
  if (sc.trip.trip_time_s < min_time_s)
    Bad(w, "case.trip_time_s", sc.trip.trip_time_s,
        fmt::format("too short: the route takes at least {:.1f} s even at the speed limit",
                    min_time_s));
}

}  // namespace

void Scenario::Validate(const std::string& w) const {
  ValidateTrain(w, train);
  ValidateBrake(w, brake);
  ValidateRules(w, rules);
  ValidateCase(w, trip);
  ValidateBaselines(w, baselines, train.locomotives);
  ValidateSteps(w, trip, sim);
  ValidateTrack(w, track, trip.route_length_m + train.train_length_m());
  ValidateFeasible(w, *this);
}

Scenario ParseScenario(const std::string& toml_text, const std::string& where) {
  Scenario s;
  FieldsFromToml(toml_text, where, &s);
  s.Validate(where);
  s.hash = ScenarioHash(s);
  return s;
}

Scenario LoadScenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open scenario file", path));
  std::ostringstream text;
  text << in.rdbuf();
  Scenario s = ParseScenario(text.str(), path);
  s.source_path = path;
  if (s.name.empty()) {
    const auto slash = path.find_last_of('/');
    std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
    s.name = base.substr(0, base.find_last_of('.'));
  }
  return s;
}

std::string ScenarioToToml(const Scenario& s) {
  return FieldsToToml(s);
}

std::string ScenarioHash(const Scenario& scenario) {
  // The seed is a run setting, not part of what a learned table depends on.
  Scenario copy = scenario;
  copy.trip.seed = 0;
  copy.baselines = {};  // settings of the rules, not of the model
  copy.name.clear();
  copy.description.clear();
  const std::string text = ScenarioToToml(copy);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(text.data(), text.size(), digest, &len, EVP_sha256(), nullptr);
  std::string hex;
  for (unsigned int i = 0; i < len; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

}  // namespace hhadp
