#pragma once
// Scenario: train, brakes, rules, track and case settings (MODEL.md §2–§6).
// Plain structs with the defaults of MODEL.md; a TOML file overrides any field.
// Validation lives in Validate()/LoadScenario and throws InputError naming the key.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/name_value.h"
#include "common/track.h"
#include "common/units.h"

namespace hhadp {

// Locomotives (one per group) a scenario may have: the group model's state arrays.
inline constexpr int kMaxGroups = 8;

// MODEL.md §9: the paper holds every locomotive's dynamic brake at its maximum ("max");
// "controlled" makes each locomotive's level an input of every decision.
enum class DynamicBrakeMode { kMax, kControlled };
inline constexpr EnumNameTable<DynamicBrakeMode, 2> kDynamicBrakeModeNames{
    {{DynamicBrakeMode::kMax, "max"}, {DynamicBrakeMode::kControlled, "controlled"}}};
constexpr const auto& EnumNames(DynamicBrakeMode) {
  return kDynamicBrakeModeNames;
}

// How the group model joins its rigid groups (MODEL.md §9): "paper", one coupler of
// the scenario's k and d; "equivalent", the couplers between two group centres in
// series (k/(W+1), d/(W+1)), so that its slow modes match the full train's.
enum class GroupCoupling { kPaper, kEquivalent };
inline constexpr EnumNameTable<GroupCoupling, 2> kGroupCouplingNames{
    {{GroupCoupling::kPaper, "paper"}, {GroupCoupling::kEquivalent, "equivalent"}}};
constexpr const auto& EnumNames(GroupCoupling) {
  return kGroupCouplingNames;
}

// MODEL.md §2 and Table 1 of the paper (with the 100 t loaded wagon, §1).
struct TrainParams {
  int locomotives = 4;  // one per group, at the front of its group
  int wagons_per_group = 54;
  double locomotive_mass_kg = 184e3;
  double wagon_mass_kg = 100e3;
  double locomotive_length_m = 20.0;
  double wagon_length_m = 12.0;
  double coupler_gap_m = 1.0;
  double coupler_stiffness_N_per_m = 1e8;
  double coupler_damping_Ns_per_m = 1e6;
  // Davis M^R = m (c0 + c1 v + c2 v^2), v in m/s (Eq 3).
  double davis_c0_N_per_kg = 7.6658e-3;
  double davis_c1_Ns_per_m_kg = 1.08e-4;
  double davis_c2_Ns2_per_m2_kg = 2.06e-5;
  double rheostatic_brake_max_N = 323e3;  // F_max per locomotive (the paper's Table 1)
  DynamicBrakeMode dynamic_brake = DynamicBrakeMode::kMax;
  // envelope(v) = min(F_max, P_max / v); 0 = no power limit (MODEL.md §9).
  double dynamic_brake_power_max_W = 0.0;
  // The force follows its command at most this fast (controlled mode).
  double dynamic_brake_rate_N_per_s = 50e3;
  GroupCoupling group_coupling = GroupCoupling::kPaper;

  // The dynamic-brake force a locomotive can develop at `speed_mps`.
  double dynamic_brake_envelope_N(double speed_mps) const;
  // Couplers the group model's inter-group coupler stands for (1 or W + 1).
  double group_coupler_series() const;

  int groups() const { return locomotives; }
  int vehicles() const { return locomotives * (1 + wagons_per_group); }
  double group_mass_kg() const { return locomotive_mass_kg + wagons_per_group * wagon_mass_kg; }
  double total_mass_kg() const { return locomotives * group_mass_kg(); }
  double group_length_m() const;  // vehicles of one group plus the gaps inside it
  double train_length_m() const;  // all vehicles and all coupler gaps

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(locomotives));
    a->Visit(HHADP_NVP(wagons_per_group));
    a->Visit(HHADP_NVP(locomotive_mass_kg));
    a->Visit(HHADP_NVP(wagon_mass_kg));
    a->Visit(HHADP_NVP(locomotive_length_m));
    a->Visit(HHADP_NVP(wagon_length_m));
    a->Visit(HHADP_NVP(coupler_gap_m));
    a->Visit(HHADP_NVP(coupler_stiffness_N_per_m));
    a->Visit(HHADP_NVP(coupler_damping_Ns_per_m));
    a->Visit(HHADP_NVP(davis_c0_N_per_kg));
    a->Visit(HHADP_NVP(davis_c1_Ns_per_m_kg));
    a->Visit(HHADP_NVP(davis_c2_Ns2_per_m2_kg));
    a->Visit(HHADP_NVP(rheostatic_brake_max_N));
    a->Visit(HHADP_NVP(dynamic_brake));
    a->Visit(HHADP_NVP(dynamic_brake_power_max_W));
    a->Visit(HHADP_NVP(dynamic_brake_rate_N_per_s));
    a->Visit(HHADP_NVP(group_coupling));
  }
};

// MODEL.md §3, air brake B = φ_h(v)·ϑ_h·β_c(Δp)·m·g and its timing.
struct BrakeParams {
  // Notches available to the driver, as pipe-pressure reductions; 0 = release.
  std::vector<double> notches_kPa = {0.0, 50.0, 70.0};
  // β_c: service coefficient by reduction (kPa) at 600 kPa pipe pressure.
  std::vector<double> service_reductions_kPa = {50, 60, 70, 80, 90, 100};
  std::vector<double> service_coefficients = {0.19, 0.26, 0.32, 0.37, 0.42, 0.46};
  double braking_ratio = 0.28;  // ϑ_h, converted braking ratio of a loaded C80
  // φ_h(v) = a (v_kmh + b) / (c v_kmh + d): composite shoe friction coefficient.
  double friction_a = 0.322;
  double friction_b_kmh = 150.0;
  double friction_c = 2.0;
  double friction_d_kmh = 150.0;
  double pipe_pressure_kPa = 600.0;
  double pipe_propagation_speed_mps = 250.0;
  double radio_delay_s = 1.5;  // extra wait of each remote group (distributed power link)
  double apply_time_constant_s = 6.0;
  double release_time_constant_s = 15.0;
  bool ecp = false;                   // electronically controlled: every delay 0
  bool locomotive_air_brake = false;  // independent brake bailed off by default

  // β_c for a notch; 0 for release. Linear between table entries.
  double service_coefficient(double reduction_kPa) const;
  // φ_h(v) of MODEL.md §3.
  double friction_coefficient(double speed_mps) const {
    const double v_kmh = std::max(0.0, mps_to_kmh(speed_mps));
    return friction_a * (v_kmh + friction_b_kmh) / (friction_c * v_kmh + friction_d_kmh);
  }
  int release_notch() const { return 0; }  // notches_kPa[0] is release (validated)

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(notches_kPa));
    a->Visit(HHADP_NVP(service_reductions_kPa));
    a->Visit(HHADP_NVP(service_coefficients));
    a->Visit(HHADP_NVP(braking_ratio));
    a->Visit(HHADP_NVP(friction_a));
    a->Visit(HHADP_NVP(friction_b_kmh));
    a->Visit(HHADP_NVP(friction_c));
    a->Visit(HHADP_NVP(friction_d_kmh));
    a->Visit(HHADP_NVP(pipe_pressure_kPa));
    a->Visit(HHADP_NVP(pipe_propagation_speed_mps));
    a->Visit(HHADP_NVP(radio_delay_s));
    a->Visit(HHADP_NVP(apply_time_constant_s));
    a->Visit(HHADP_NVP(release_time_constant_s));
    a->Visit(HHADP_NVP(ecp));
    a->Visit(HHADP_NVP(locomotive_air_brake));
  }
};

// Air-brake rules of MODEL.md §6 (paper Eq 12–15).
struct RuleParams {
  double air_filled_time_s = 130.0;  // σ, Eq (13)
  double min_hold_s = 60.0;          // τ, Eq (14)
  bool graduated_release = false;    // Eq (15) forbids it when false
  double min_release_speed_kmh = 35.0;
  bool same_notch_all_groups = false;  // Case 1 may tie all groups to one notch

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(air_filled_time_s));
    a->Visit(HHADP_NVP(min_hold_s));
    a->Visit(HHADP_NVP(graduated_release));
    a->Visit(HHADP_NVP(min_release_speed_kmh));
    a->Visit(HHADP_NVP(same_notch_all_groups));
  }
};

// C_t (MODEL.md §6, §9): the inter-group couplers (the paper), or all couplers, the
// group model adding the quasi-static forces inside each rigid group.
enum class Objective { kInterGroup, kAllCouplers };
inline constexpr EnumNameTable<Objective, 2> kObjectiveNames{
    {{Objective::kInterGroup, "inter_group"}, {Objective::kAllCouplers, "all_couplers"}}};
constexpr const auto& EnumNames(Objective) {
  return kObjectiveNames;
}

// Time profile of the disturbance: a new U[0, w_max] draw per group every epoch (the
// paper), or a correlated signal with the same uniform marginal and correlation time
// disturbance_correlation_time_s (a Gaussian AR(1) mapped through its CDF).
enum class DisturbanceProfile { kSteps, kCorrelated };
inline constexpr EnumNameTable<DisturbanceProfile, 2> kDisturbanceProfileNames{
    {{DisturbanceProfile::kSteps, "steps"}, {DisturbanceProfile::kCorrelated, "correlated"}}};
constexpr const auto& EnumNames(DisturbanceProfile) {
  return kDisturbanceProfileNames;
}

struct CaseParams {
  double route_length_m = 0.0;
  double initial_speed_kmh = 0.0;
  double trip_time_s = 0.0;
  double decision_step_s = 2.0;
  double disturbance_max_mps2 = 0.0;  // w ~ U[0, w_max] per group per epoch
  DisturbanceProfile disturbance_profile = DisturbanceProfile::kSteps;
  double disturbance_correlation_time_s = 20.0;  // correlated profile only
  Objective objective = Objective::kInterGroup;
  std::uint64_t seed = 1;
  // Penalty cost (N²) per epoch for a forced rule break (speed limit, lateness):
  // only used when no feasible action avoids it (MODEL.md §6).
  double violation_penalty_N2 = 1e12;

  template <class A>
  void Serialize(A* a) {
    a->Visit(MakeNameValue("route_length_m", &route_length_m, true));
    a->Visit(MakeNameValue("initial_speed_kmh", &initial_speed_kmh, true));
    a->Visit(MakeNameValue("trip_time_s", &trip_time_s, true));
    a->Visit(HHADP_NVP(decision_step_s));
    a->Visit(HHADP_NVP(disturbance_max_mps2));
    a->Visit(HHADP_NVP(disturbance_profile));
    a->Visit(HHADP_NVP(disturbance_correlation_time_s));
    a->Visit(HHADP_NVP(objective));
    a->Visit(HHADP_NVP(seed));
    a->Visit(HHADP_NVP(violation_penalty_N2));
  }
};

// Settings of the dynamic-brake rules (common/rule_policies.h, MODEL.md §9), tuned
// per scenario (docs/RESULTS.md "Distributed power" has how).
struct BaselineParams {
  // lcs_fence: D_i = clip(b + L_i − mean L), b = this fraction of F_max.
  double fence_base_fraction = 1.0;
  // lcs_const_db: every locomotive at this fraction of F_max.
  double const_db_fraction = 1.0;
  // lcs_sync_db: the lead holds this far under the lowest limit ahead of the train.
  double sync_db_margin_kmh = 3.0;
  // lcs_fence_damped: lcs_fence plus a damper on the group chain's slowest modes, one
  // gain (N per m/s of the mode's velocity) per mode, slowest first (FenceFrame).
  std::vector<double> fence_mode_damping_Ns_per_m;

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(fence_base_fraction));
    a->Visit(HHADP_NVP(const_db_fraction));
    a->Visit(HHADP_NVP(sync_db_margin_kmh));
    a->Visit(HHADP_NVP(fence_mode_damping_Ns_per_m));
  }
};

struct SimulationParams {
  int group_substeps = 4;            // sub-steps of the group model per decision step
  double full_model_step_s = 0.05;   // implicit step of the 220-vehicle model
  bool initial_equilibrium = false;  // false: couplers unstressed at t = 0, as the paper

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(group_substeps));
    a->Visit(HHADP_NVP(full_model_step_s));
    a->Visit(HHADP_NVP(initial_equilibrium));
  }
};

struct Scenario {
  std::string name;
  std::string description;
  std::string source_path;  // empty when built in code
  std::string hash;         // SHA-256-like digest of the resolved scenario (hex)
  TrainParams train;
  BrakeParams brake;
  RuleParams rules;
  CaseParams trip;
  SimulationParams sim;
  BaselineParams baselines;
  TrackTables track;

  int epochs() const;  // N = T / Δt
  // Throws InputError "<where>: <key> = <value>: <why>" on the first bad field.
  void Validate(const std::string& where) const;

  // The file's tables and keys (common/name_value.h); source_path and hash are not keys.
  template <class A>
  void Serialize(A* a) {
    a->Section("scenario", [this](auto* s) {
      s->Visit(HHADP_NVP(name));
      s->Visit(HHADP_NVP(description));
    });
    a->Visit(MakeNameValue("train", &train));
    a->Visit(MakeNameValue("brake", &brake));
    a->Visit(MakeNameValue("rules", &rules));
    a->Visit(MakeNameValue("case", &trip, true));
    a->Visit(MakeNameValue("simulation", &sim));
    a->Visit(MakeNameValue("baselines", &baselines));
    a->Section(
        "track",
        [this](auto* t) {
          t->VisitSections("grade", &track.grade_permille, "grade_permille", 1.0, true);
          t->VisitSections("speed_limit", &track.speed_limit_mps, "speed_limit_kmh", kKmhPerMps,
                           true);
          t->VisitSections("curve", &track.curve_radius_m, "radius_m", 1.0, false);
        },
        true);
  }
};

// Reads and validates a TOML scenario. Throws InputError with file, key and value.
Scenario LoadScenario(const std::string& path);
// Parses TOML text (`where` names it in errors).
Scenario ParseScenario(const std::string& toml_text, const std::string& where);
// The resolved scenario as TOML (every field, defaults included): what --dry-run prints
// and what the hash is computed over.
std::string ScenarioToToml(const Scenario& scenario);
// Hex digest of ScenarioToToml (stable across runs and machines).
std::string ScenarioHash(const Scenario& scenario);

}  // namespace hhadp
