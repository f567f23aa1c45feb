#include "trainer/policies/evaluation.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "common/error.h"
#include "common/full_model.h"
#include "common/group_model.h"
#include "common/progress.h"
#include "common/units.h"

namespace hhadp {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  const auto e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

std::string Sanitize(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
    out += ok ? c : '_';
  }
  return out.empty() ? "policy" : out;
}

std::string LabelOf(const std::string& spec) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos) return Sanitize(spec);
  std::filesystem::path arg(spec.substr(colon + 1));
  if (arg.filename().empty()) arg = arg.parent_path();  // "adp:out/" -> "out"
  return Sanitize(spec.substr(0, colon)) + "-" + Sanitize(arg.stem().string());
}

// ---- The one place that picks the train model of an evaluation trip. ----
// The 220-vehicle model (MODEL.md §2) is built once per Evaluate(); policies see its
// group-level view (RunTripFull).
TripSummary RunEvaluationTrip(EvaluationModel model, const GroupModel& group_model,
                              const FullModel* full, Policy& policy, const TripOptions& trip) {
  switch (model) {
    case EvaluationModel::kGroup:
      return RunTrip(group_model, policy, trip);
    case EvaluationModel::kFull:
      return RunTripFull(*full, group_model, policy, trip);
  }
  throw std::logic_error("RunEvaluationTrip: unknown model");
}

EvaluationRun ToRun(const std::string& method, int run, const TripSummary& s) {
  EvaluationRun r;
  r.method = method;
  r.run = run;
  r.path_id = s.path_id;
  r.objective_N2 = s.objective_N2;
  r.rms_coupler_N = s.rms_coupler_N;
  r.peak_coupler_N = s.peak_coupler_N;
  r.dynamic_brake_energy_J = s.dynamic_brake_energy_J;
  r.min_speed_margin_mps = s.min_speed_margin_mps;
  r.speed_violation_epochs = s.speed_violation_epochs;
  r.arrived = s.arrived;
  r.arrival_time_s = s.arrival_time_s;
  r.notch_changes = s.notch_changes;
  r.rule_violations = static_cast<int>(s.violations.size());
  r.fallbacks = s.fallbacks;
  return r;
}

std::ofstream OpenForWrite(const std::string& path) {
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("{}: cannot write", path));
  return out;
}

}  // namespace

std::vector<std::string> SplitPolicySpecs(const std::string& list) {
  std::vector<std::string> specs;
  size_t begin = 0;
  while (true) {
    const size_t comma = list.find(',', begin);
    const std::string item = Trim(list.substr(begin, comma - begin));
    if (item.empty()) throw InputError(fmt::format("--policies '{}': empty policy name", list));
    specs.push_back(item);
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
  return specs;
}

std::vector<std::string> PolicyLabels(const std::vector<std::string>& specs) {
  std::vector<std::string> labels;
  for (const auto& spec : specs) {
    const std::string base = LabelOf(spec);
    std::string label = base;
    for (int k = 2; std::find(labels.begin(), labels.end(), label) != labels.end(); ++k)
      label = fmt::format("{}-{}", base, k);
    labels.push_back(label);
  }
  return labels;
}

EvaluationModel ParseEvaluationModel(const std::string& name) {
  if (name == "group") return EvaluationModel::kGroup;
  if (name == "full") return EvaluationModel::kFull;
  throw InputError(fmt::format("--model {}: must be group or full", name));
}

const char* EvaluationModelName(EvaluationModel model) {
  return model == EvaluationModel::kGroup ? "group" : "full";
}

void EvaluationOptions::Validate() const {
  if (runs < 1 || runs > 1000000)
    throw InputError(fmt::format("--runs {}: must be in 1..1000000", runs));
  if (first_path_id < kEvaluationPathBase)
    throw InputError(
        fmt::format("first_path_id = {}: must be >= 2^40 (training ids are below)", first_path_id));
}

MethodStatistics Summarize(const std::string& method, const std::string& spec,
                           const std::vector<EvaluationRun>& runs, double trip_time_s) {
  MethodStatistics m;
  m.method = method;
  m.spec = spec;
  m.runs = static_cast<int>(runs.size());
  if (runs.empty()) return m;
  m.min_objective_N2 = INFINITY;
  m.max_objective_N2 = -INFINITY;
  m.min_speed_margin_mps = INFINITY;
  double sum = 0.0, sum_rms = 0.0, sum_peak = 0.0, sum_arrival = 0.0, sum_changes = 0.0;
  for (const auto& r : runs) {
    sum += r.objective_N2;
    m.min_objective_N2 = std::min(m.min_objective_N2, r.objective_N2);
    m.max_objective_N2 = std::max(m.max_objective_N2, r.objective_N2);
    sum_rms += r.rms_coupler_N;
    sum_peak += r.peak_coupler_N;
    m.mean_dynamic_brake_energy_J += r.dynamic_brake_energy_J / static_cast<double>(runs.size());
    m.max_peak_coupler_N = std::max(m.max_peak_coupler_N, r.peak_coupler_N);
    if (r.speed_violation_epochs > 0) ++m.runs_with_speed_violation;
    m.speed_violation_epochs += r.speed_violation_epochs;
    m.min_speed_margin_mps = std::min(m.min_speed_margin_mps, r.min_speed_margin_mps);
    sum_arrival += r.arrival_time_s;
    m.max_arrival_time_s = std::max(m.max_arrival_time_s, r.arrival_time_s);
    if (!r.arrived || r.arrival_time_s > trip_time_s + 1e-9) ++m.late_runs;
    sum_changes += r.notch_changes;
    m.rule_violations += r.rule_violations;
    m.fallbacks += r.fallbacks;
  }
  const double n = static_cast<double>(runs.size());
  m.mean_objective_N2 = sum / n;
  m.mean_rms_coupler_N = sum_rms / n;
  m.mean_peak_coupler_N = sum_peak / n;
  m.mean_arrival_time_s = sum_arrival / n;
  m.mean_notch_changes = sum_changes / n;
  double squares = 0.0;
  for (const auto& r : runs)
    squares += (r.objective_N2 - m.mean_objective_N2) * (r.objective_N2 - m.mean_objective_N2);
  m.std_objective_N2 = runs.size() > 1 ? std::sqrt(squares / (n - 1.0)) : 0.0;
  return m;
}

void CheckPolicyModel(const Policy& policy, const std::string& spec, EvaluationModel model) {
  if (model == EvaluationModel::kGroup && policy.needs_full_model())
    throw InputError(fmt::format(
        "policy '{}': decides from the full train's state and drives only trips of the full "
        "model (--model full)",
        spec));
}

EvaluationResult Evaluate(const Scenario& scenario, const std::vector<std::string>& specs,
                          const PolicyFactory& factory, const EvaluationOptions& options,
                          Progress* progress) {
  options.Validate();
  if (specs.empty()) throw InputError("evaluate: no policies given");
  // Build every policy first, so a bad spec fails before any trip runs.
  std::vector<std::unique_ptr<Policy>> policies;
  for (const auto& spec : specs) {
    policies.push_back(factory.Make(spec, scenario));
    CheckPolicyModel(*policies.back(), spec, options.model);
  }
  const std::vector<std::string> labels = PolicyLabels(specs);
  const GroupModel group_model(scenario);
  std::unique_ptr<FullModel> full;
  if (options.model == EvaluationModel::kFull) full = std::make_unique<FullModel>(scenario);
  EvaluationResult result;
  result.scenario_name = scenario.name;
  result.options = options;
  long done = 0;
  for (size_t p = 0; p < policies.size(); ++p) {
    if (progress && p > 0) progress->ResetMovingAverage();  // the average is per method
    std::vector<EvaluationRun> runs;
    for (int r = 0; r < options.runs; ++r) {
      TripOptions trip;
      trip.seed = options.seed;
      trip.path_id = options.first_path_id + static_cast<std::uint64_t>(r);
      trip.keep_records = options.keep_first_trajectory && r == 0;
      trip.no_disturbance = options.no_disturbance;
      TripSummary s = RunEvaluationTrip(options.model, group_model, full.get(), *policies[p], trip);
      s.policy = labels[p];
      runs.push_back(ToRun(labels[p], r, s));
      if (trip.keep_records) result.first_trips.push_back(std::move(s));
      if (progress) progress->Update(++done, N2_to_kN2(runs.back().objective_N2));
    }
    result.methods.push_back(Summarize(labels[p], specs[p], runs, scenario.trip.trip_time_s));
    result.runs.insert(result.runs.end(), runs.begin(), runs.end());
  }
  return result;
}

std::string FormatEvaluationMarkdown(const EvaluationResult& res) {
  std::string out = fmt::format(
      "## Monte Carlo evaluation: {} ({} runs per method, {} model, seed {}, path ids "
      "{}..{}){}\n\n",
      res.scenario_name, res.options.runs, EvaluationModelName(res.options.model), res.options.seed,
      res.options.first_path_id,
      res.options.first_path_id + static_cast<std::uint64_t>(res.options.runs) - 1,
      res.options.no_disturbance ? ", without disturbance" : "");
  out +=
      "| method | mean objective (kN²) | max (kN²) | min (kN²) | vs first | RMS coupler (kN) | "
      "peak coupler (kN) | runs over limit | worst margin (km/h) | arrival mean/max (s) | late "
      "runs | notch changes | DB energy (MWh) |\n";
  out += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  const double base = res.methods.empty() ? 0.0 : res.methods.front().mean_objective_N2;
  for (const auto& m : res.methods) {
    const std::string ratio =
        base > 0.0 ? fmt::format("{:+.1f}%", 100.0 * (m.mean_objective_N2 / base - 1.0)) : "-";
    out += fmt::format(
        "| {} | {:.4g} | {:.4g} | {:.4g} | {} | {:.1f} | {:.1f} | {}/{} | {:.2f} | {:.1f} / {:.1f} "
        "| {} | {:.1f} | {:.2f} |\n",
        m.method, N2_to_kN2(m.mean_objective_N2), N2_to_kN2(m.max_objective_N2),
        N2_to_kN2(m.min_objective_N2), ratio, N_to_kN(m.mean_rms_coupler_N),
        N_to_kN(m.max_peak_coupler_N), m.runs_with_speed_violation, m.runs,
        mps_to_kmh(m.min_speed_margin_mps), m.mean_arrival_time_s, m.max_arrival_time_s,
        m.late_runs, m.mean_notch_changes, J_to_MWh(m.mean_dynamic_brake_energy_J));
  }
  out +=
      "\nObjective: Σ C_t over the trip (MODEL.md §6), in kN². Peak coupler: the largest |f| "
      "over all runs. Runs over limit: runs with at least one epoch above a speed limit. "
      "\"vs first\": mean objective relative to the first method. DB energy: the "
      "locomotives' dynamic-brake work per trip (mean).\n";
  return out;
}

void WriteEvaluationCsv(const std::string& path, const EvaluationResult& res) {
  std::ofstream out = OpenForWrite(path);
  out << "method,spec,model,runs,mean_objective_kN2,max_objective_kN2,min_objective_kN2,"
         "std_objective_kN2,mean_rms_coupler_kN,mean_peak_coupler_kN,max_peak_coupler_kN,"
         "runs_with_speed_violation,speed_violation_epochs,min_speed_margin_kmh,"
         "mean_arrival_time_s,max_arrival_time_s,late_runs,mean_notch_changes,rule_violations,"
         "fallbacks,mean_dynamic_brake_MWh\n";
  for (const auto& m : res.methods)
    out << fmt::format(
        "{},{},{},{},{:.6g},{:.6g},{:.6g},{:.6g},{:.4f},{:.4f},{:.4f},{},{},{:.4f},{:.3f},{:.3f},"
        "{},{:.3f},{},{},{:.5f}\n",
        m.method, m.spec, EvaluationModelName(res.options.model), m.runs,
        N2_to_kN2(m.mean_objective_N2), N2_to_kN2(m.max_objective_N2),
        N2_to_kN2(m.min_objective_N2), N2_to_kN2(m.std_objective_N2), N_to_kN(m.mean_rms_coupler_N),
        N_to_kN(m.mean_peak_coupler_N), N_to_kN(m.max_peak_coupler_N), m.runs_with_speed_violation,
        m.speed_violation_epochs, mps_to_kmh(m.min_speed_margin_mps), m.mean_arrival_time_s,
        m.max_arrival_time_s, m.late_runs, m.mean_notch_changes, m.rule_violations, m.fallbacks,
        J_to_MWh(m.mean_dynamic_brake_energy_J));
}

void WriteRunsCsv(const std::string& path, const EvaluationResult& res) {
  std::ofstream out = OpenForWrite(path);
  out << "method,run,seed,path_id,objective_kN2,rms_coupler_kN,peak_coupler_kN,"
         "min_speed_margin_kmh,speed_violation_epochs,arrived,arrival_time_s,notch_changes,"
         "rule_violations,fallbacks,dynamic_brake_MWh\n";
  for (const auto& r : res.runs)
    out << fmt::format("{},{},{},{},{:.6g},{:.4f},{:.4f},{:.4f},{},{},{:.3f},{},{},{},{:.5f}\n",
                       r.method, r.run, res.options.seed, r.path_id, N2_to_kN2(r.objective_N2),
                       N_to_kN(r.rms_coupler_N), N_to_kN(r.peak_coupler_N),
                       mps_to_kmh(r.min_speed_margin_mps), r.speed_violation_epochs,
                       r.arrived ? 1 : 0, r.arrival_time_s, r.notch_changes, r.rule_violations,
                       r.fallbacks, J_to_MWh(r.dynamic_brake_energy_J));
}

}  // namespace hhadp
