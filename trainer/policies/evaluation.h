#pragma once
// Monte Carlo evaluation of policies (MODEL.md §8, paper Table 2): every method
// drives the same disturbance paths, drawn from ids disjoint from training's.
//
// Seed scheme: a trip's disturbance is a pure function of (seed, path id, epoch,
// group) (common/random.h). Training draws path ids from [0, 2^40); evaluation run
// r uses path id kEvaluationPathBase + r, so no evaluation path is ever a training
// path, and every method sees the same paths in the same order.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/policy.h"
#include "common/scenario.h"
#include "common/simulator.h"
#include "trainer/policies/policy_factory.h"

namespace hhadp {

class Progress;

inline constexpr std::uint64_t kEvaluationPathBase = std::uint64_t{1} << 40;

// "lcs, ics,schedule:a.csv" -> {"lcs","ics","schedule:a.csv"}; empty items are an
// InputError. Specs holding a comma cannot be listed this way.
std::vector<std::string> SplitPolicySpecs(const std::string& list);
// A label for tables and file names: "lcs", "schedule:runs/a.csv" -> "schedule-a";
// made unique within `specs` by appending -2, -3, ...
std::vector<std::string> PolicyLabels(const std::vector<std::string>& specs);

enum class EvaluationModel { kGroup, kFull };
EvaluationModel ParseEvaluationModel(const std::string& name);  // "group"|"full"
const char* EvaluationModelName(EvaluationModel model);

struct EvaluationOptions {
  int runs = 100;
  std::uint64_t seed = 1;  // disturbance seed (the scenario's case.seed by default in the CLI)
  std::uint64_t first_path_id = kEvaluationPathBase;
  EvaluationModel model = EvaluationModel::kGroup;
  bool keep_first_trajectory = true;  // per-epoch records of run 0 of each method
  bool no_disturbance = false;        // every trip with w = 0 (TripOptions::no_disturbance)
  void Validate() const;              // throws InputError naming the bad field
};

// One trip of one method (a row of runs.csv). Forces in N, speeds in m/s.
struct EvaluationRun {
  std::string method;
  int run = 0;
  std::uint64_t path_id = 0;
  double objective_N2 = 0.0;
  double rms_coupler_N = 0.0;
  double peak_coupler_N = 0.0;
  double dynamic_brake_energy_J = 0.0;
  double min_speed_margin_mps = 0.0;
  int speed_violation_epochs = 0;
  bool arrived = false;
  double arrival_time_s = 0.0;
  int notch_changes = 0;
  int rule_violations = 0;  // any rule, speed limit and lateness included
  long fallbacks = 0;
};

// Aggregates of one method over its runs (a row of evaluation.csv).
struct MethodStatistics {
  std::string method;
  std::string spec;
  int runs = 0;
  double mean_objective_N2 = 0.0;
  double max_objective_N2 = 0.0;
  double min_objective_N2 = 0.0;
  double std_objective_N2 = 0.0;  // sample standard deviation
  double mean_rms_coupler_N = 0.0;
  double mean_peak_coupler_N = 0.0;
  double max_peak_coupler_N = 0.0;
  double mean_dynamic_brake_energy_J = 0.0;
  int runs_with_speed_violation = 0;
  long speed_violation_epochs = 0;
  double min_speed_margin_mps = 0.0;  // worst over all runs
  double mean_arrival_time_s = 0.0;
  double max_arrival_time_s = 0.0;
  int late_runs = 0;  // not arrived within T
  double mean_notch_changes = 0.0;
  long rule_violations = 0;
  long fallbacks = 0;
};

struct EvaluationResult {
  std::string scenario_name;
  EvaluationOptions options;
  std::vector<MethodStatistics> methods;  // in the order the specs were given
  std::vector<EvaluationRun> runs;        // method-major, run-minor
  std::vector<TripSummary> first_trips;   // run 0 of each method, with records (if kept)
};

// Mean/max/min/... of `runs` of one method.
MethodStatistics Summarize(const std::string& method, const std::string& spec,
                           const std::vector<EvaluationRun>& runs, double trip_time_s);

// InputError naming `spec` when `policy` cannot drive trips of `model` (a policy that
// needs the full train's state, on the group model).
void CheckPolicyModel(const Policy& policy, const std::string& spec, EvaluationModel model);

// Runs every spec on options.runs disturbance paths. `progress` (may be null) is
// updated after every trip with its objective in kN².
EvaluationResult Evaluate(const Scenario& scenario, const std::vector<std::string>& specs,
                          const PolicyFactory& factory, const EvaluationOptions& options,
                          Progress* progress = nullptr);

// Table 2 style Markdown (mean, max, min objective in kN², RMS and peak coupler
// force in kN, violations, arrival, notch changes) plus ratios to the first method.
std::string FormatEvaluationMarkdown(const EvaluationResult& result);
// evaluation.csv and runs.csv (columns in docs/FORMATS.md).
void WriteEvaluationCsv(const std::string& path, const EvaluationResult& result);
void WriteRunsCsv(const std::string& path, const EvaluationResult& result);

}  // namespace hhadp
