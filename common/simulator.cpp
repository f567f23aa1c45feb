#include "common/simulator.h"

#include <cmath>
#include <fstream>

#include "common/error.h"
#include "common/random.h"
#include "common/trip_runner.h"

namespace hhadp {

namespace {

// Where one path's correlated signal stands: its latent Gaussian per group at `epoch`.
struct CorrelatedCursor {
  std::uint64_t seed = 0, path = 0;
  int groups = 0;
  double rho = -1.0;
  int epoch = -1;
  std::array<double, kMaxGroups> x{};
};

double StandardNormal(const RandomStream& stream, int epoch, int g) {
  const auto e = static_cast<std::uint64_t>(epoch);
  const double u1 = 1.0 - stream.Uniform(e, 512 + 2 * static_cast<std::uint64_t>(g));
  const double u2 = stream.Uniform(e, 513 + 2 * static_cast<std::uint64_t>(g));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

VecN CorrelatedDisturbance(const Scenario& scenario, int groups, std::uint64_t seed,
                           std::uint64_t path_id, int epoch) {
  thread_local CorrelatedCursor cur;
  const double rho =
      std::exp(-scenario.trip.decision_step_s / scenario.trip.disturbance_correlation_time_s);
  const RandomStream stream(seed, path_id, Stream::kDisturbance);
  const bool same = cur.seed == seed && cur.path == path_id && cur.groups == groups &&
                    cur.rho == rho && cur.epoch >= 0 && cur.epoch <= epoch;
  if (!same) {
    cur = CorrelatedCursor{seed, path_id, groups, rho, 0, {}};
    for (int g = 0; g < groups; ++g) cur.x[g] = StandardNormal(stream, 0, g);
  }
  const double innovation = std::sqrt(1.0 - rho * rho);
  while (cur.epoch < epoch) {
    ++cur.epoch;
    for (int g = 0; g < groups; ++g)
      cur.x[g] = rho * cur.x[g] + innovation * StandardNormal(stream, cur.epoch, g);
  }
  VecN w(groups);
  for (int g = 0; g < groups; ++g)
    w(g) = scenario.trip.disturbance_max_mps2 * 0.5 * std::erfc(-cur.x[g] / std::sqrt(2.0));
  return w;
}

}  // namespace

VecN DrawDisturbance(const Scenario& scenario, int groups, std::uint64_t seed,
                     std::uint64_t path_id, int epoch) {
  VecN w = VecN::Zero(groups);
  const double w_max = scenario.trip.disturbance_max_mps2;
  if (w_max <= 0.0) return w;
  if (scenario.trip.disturbance_profile == DisturbanceProfile::kCorrelated)
    return CorrelatedDisturbance(scenario, groups, seed, path_id, epoch);
  const RandomStream stream(seed, path_id, Stream::kDisturbance);
  for (int g = 0; g < groups; ++g)
    w(g) = w_max * stream.Uniform(static_cast<std::uint64_t>(epoch), static_cast<std::uint64_t>(g));
  return w;
}

namespace {

class GroupSim {
 public:
  explicit GroupSim(const GroupModel& m) : m_(m) {}
  using State = GroupState;
  const char* name() const { return "group"; }
  GroupState Initial() const { return m_.InitialState(); }
  StepOutcome Step(const GroupState& s, const NotchAction& a, const VecN& w, GroupState& next,
                   TripSummary* sub) const {
    return m_.Step(s, a, w, next, sub ? &sub->substeps : nullptr);
  }
  GroupState View(const GroupState& s) const { return s; }
  void Expose(const GroupState&, DecisionContext&) const {}
  void Record(const GroupState& s, EpochRecord& rec) const {
    const GroupForces f = m_.Forces(s);
    for (int g = 0; g < m_.groups(); ++g) {
      rec.air_brake_N.push_back(f.air_brake_N[g]);
      rec.rheostatic_N.push_back(f.rheostatic_N[g]);
    }
    for (int i = 0; i + 1 < m_.groups(); ++i) rec.coupler_N.push_back(f.coupler_N[i]);
  }

 private:
  const GroupModel& m_;
};

}  // namespace

TripSummary RunTrip(const GroupModel& model, Policy& policy, const TripOptions& options) {
  GroupSim sim(model);
  return detail::RunTripLoop(sim, model, policy, options);
}

std::string FormatSummary(const TripSummary& s) {
  std::string out;
  out += fmt::format("policy                 {}\n", s.policy);
  out += fmt::format("model                  {}\n", s.model);
  out += fmt::format("objective              {:.6g} kN^2 (sum of C_t over {} epochs)\n",
                     s.objective_N2 * 1e-6, s.epochs);
  out += fmt::format("rms coupler force      {:.2f} kN\n", N_to_kN(s.rms_coupler_N));
  out += fmt::format("peak coupler force     {:.2f} kN\n", N_to_kN(s.peak_coupler_N));
  out += fmt::format("speed-limit margin     {:.2f} km/h (min over trip)\n",
                     mps_to_kmh(s.min_speed_margin_mps));
  out += fmt::format("speed violations       {} epochs\n", s.speed_violation_epochs);
  out += fmt::format("arrival time           {:.1f} s{}\n", s.arrival_time_s,
                     s.arrived ? "" : " (not arrived)");
  out += fmt::format("notch changes          {}\n", s.notch_changes);
  std::string shares;
  for (size_t k = 0; k < s.notch_share.size(); ++k)
    shares += fmt::format("{}{:.1f}%", k ? " / " : "", 100.0 * s.notch_share[k]);
  out += fmt::format("notch shares           {}\n", shares);
  if (s.fallbacks) out += fmt::format("table fallbacks        {}\n", s.fallbacks);
  out += fmt::format("rule violations        {}\n", s.violations.size());
  for (size_t i = 0; i < s.violations.size() && i < 20; ++i) {
    const auto& v = s.violations[i];
    out += fmt::format("  epoch {:4d}  {:<32s} {}\n", v.epoch, RuleName(v.rule), v.detail);
  }
  if (s.violations.size() > 20) out += fmt::format("  ... and {} more\n", s.violations.size() - 20);
  return out;
}

void WriteTrajectoryCsv(const std::string& path, const TripSummary& s, const Scenario& sc) {
  const int groups = sc.train.groups();
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("{}: cannot write trajectory", path));
  out << "epoch,time_s,distance_m";
  for (int g = 1; g <= groups; ++g) out << ",speed_kmh_g" << g;
  for (int g = 1; g <= groups; ++g) out << ",notch_kPa_g" << g;
  for (int g = 1; g <= groups; ++g) out << ",air_brake_kN_g" << g;
  for (int g = 1; g <= groups; ++g) out << ",rheostatic_kN_g" << g;
  const size_t couplers = s.records.empty() ? 0 : s.records.front().coupler_N.size();
  for (size_t i = 1; i <= couplers; ++i) out << ",coupler_kN_c" << i;
  out << ",cost_kN2,peak_coupler_kN,speed_margin_kmh\n";
  for (const auto& r : s.records) {
    out << fmt::format("{},{:.3f},{:.3f}", r.epoch, r.time_s, r.distance_m);
    for (double v : r.speed_mps) out << fmt::format(",{:.5f}", mps_to_kmh(v));
    for (int k : r.notch) out << "," << sc.brake.notches_kPa[static_cast<size_t>(k)];
    for (double f : r.air_brake_N) out << fmt::format(",{:.4f}", N_to_kN(f));
    for (double f : r.rheostatic_N) out << fmt::format(",{:.4f}", N_to_kN(f));
    for (double f : r.coupler_N) out << fmt::format(",{:.4f}", N_to_kN(f));
    out << fmt::format(",{:.6g},{:.4f},{:.4f}\n", r.cost_N2 * 1e-6, N_to_kN(r.peak_coupler_N),
                       mps_to_kmh(r.min_speed_margin_mps));
  }
}

void WriteSubstepCsv(const std::string& path, const TripSummary& s, int groups) {
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("{}: cannot write sub-step trace", path));
  out << "time_s,distance_m";
  for (int g = 1; g <= groups; ++g) out << ",speed_kmh_g" << g;
  for (int i = 1; i < groups; ++i) out << ",coupler_kN_c" << i;
  out << "\n";
  for (const auto& smp : s.substeps) {
    out << fmt::format("{:.4f},{:.4f}", smp.time_s, smp.distance_m);
    for (int g = 0; g < groups; ++g) out << fmt::format(",{:.5f}", mps_to_kmh(smp.speed_mps[g]));
    for (int i = 0; i + 1 < groups; ++i) out << fmt::format(",{:.4f}", N_to_kN(smp.coupler_N[i]));
    out << "\n";
  }
}

}  // namespace hhadp
