#pragma once
// Runs whole trips: a policy in closed loop with a train model, the brake-rule
// checker and the seeded disturbance stream; per-epoch records and a summary.
#include <algorithm>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/brake_rules.h"
#include "common/group_model.h"
#include "common/policy.h"

namespace hhadp {

class FullModel;

struct EpochRecord {
  int epoch = 0;
  double time_s = 0.0;                   // at the end of the epoch
  double distance_m = 0.0;               // lead head travelled, end of epoch
  std::vector<double> speed_mps;         // per group, end of epoch
  std::vector<int> notch;                // per group, index in force during the epoch
  std::vector<double> air_brake_N;       // per group, end of epoch
  std::vector<double> rheostatic_N;      // per group
  std::vector<double> coupler_N;         // per coupler of the model, end of epoch
  double cost_N2 = 0.0;                  // C_t of the epoch
  double peak_coupler_N = 0.0;           // max |f| inside the epoch
  double min_speed_margin_mps = 0.0;     // min (limit − v) inside the epoch
  std::vector<double> disturbance_mps2;  // per group
};

struct RuleViolation {
  int epoch = 0;
  int group = -1;
  Rule rule = Rule::kNone;
  std::string detail;
};

struct TripSummary {
  std::string policy;
  std::string model;  // "group" or "full"
  std::uint64_t seed = 0;
  std::uint64_t path_id = 0;
  double objective_N2 = 0.0;   // Σ C_t over the trip (MODEL.md §6)
  double rms_coupler_N = 0.0;  // sqrt(mean over epochs of C_t)
  double peak_coupler_N = 0.0;
  double dynamic_brake_energy_J = 0.0;  // Σ over locomotives of ∫ D ds (trapezoid per epoch)
  double min_speed_margin_mps = 0.0;
  int speed_violation_epochs = 0;  // epochs with the limit exceeded somewhere
  bool arrived = false;
  double arrival_time_s = 0.0;  // interpolated; trip_time_s + ... if late
  int epochs = 0;
  int notch_changes = 0;
  std::vector<double> notch_share;  // fraction of group-epochs per notch
  std::vector<RuleViolation> violations;
  long fallbacks = 0;
  bool stalled = false;
  std::vector<EpochRecord> records;     // filled when requested
  std::vector<SubstepSample> substeps;  // group model, when requested

  bool legal() const { return violations.empty(); }
};

struct TripOptions {
  std::uint64_t seed = 1;
  std::uint64_t path_id = 0;
  bool keep_records = true;
  bool keep_substeps = false;
  // Stop at the first rule the policy breaks (illegal schedule) instead of going on.
  bool stop_on_violation = false;
  // w = 0 throughout (the part of the objective the disturbance does not cause).
  bool no_disturbance = false;
  // Simulate until arrival or this many multiples of T.
  double time_cap_factor = 1.5;
};

// Per-group disturbance of an epoch from the (seed, path) stream, w ~ U[0, w_max]:
// independent every epoch ("steps"), or case.disturbance_profile = "correlated", a
// Gaussian AR(1) with ρ = e^{−Δt/τ} mapped through its CDF (uniform marginal).
// Sequential epochs of one path cost O(1) each (a per-thread cursor).
VecN DrawDisturbance(const Scenario& scenario, int groups, std::uint64_t seed,
                     std::uint64_t path_id, int epoch);

// When the lead reaches `route_m` during the epoch of `step_s` from `before` to `after`
// (after.distance_m >= route_m), interpolated linearly in distance.
inline double ArrivalTime_s(const GroupState& before, const GroupState& after, double route_m,
                            double step_s) {
  const double frac =
      (route_m - before.distance_m) / std::max(1e-9, after.distance_m - before.distance_m);
  return before.time_s + frac * step_s;
}

TripSummary RunTrip(const GroupModel& model, Policy& policy, const TripOptions& options);
TripSummary RunTripFull(const FullModel& full, const GroupModel& group_view_model, Policy& policy,
                        const TripOptions& options);

// One line per field of the summary, human readable (the `simulate` summary).
std::string FormatSummary(const TripSummary& s);
// Writes the per-epoch CSV (columns in docs/FORMATS.md).
void WriteTrajectoryCsv(const std::string& path, const TripSummary& s, const Scenario& scenario);
void WriteSubstepCsv(const std::string& path, const TripSummary& s, int groups);

}  // namespace hhadp
