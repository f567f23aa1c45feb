#pragma once
// The 220-vehicle train model used for evaluation (MODEL.md §2, §4): one mass point per
// vehicle, 219 spring-damper couplers, an air-brake channel per braked vehicle. Its
// schemes and why: docs/MODEL.md "Integration". Immutable; Step() is pure and thread-safe.
#include <array>
#include <complex>
#include <cstdint>
#include <vector>

#include "common/brake_channel.h"
#include "common/chain_solver.h"
#include "common/forces.h"
#include "common/group_model.h"
#include "common/scenario.h"
#include "common/track.h"

namespace hhadp {

enum class FullModelScheme {
  kGauss4,       // 2-stage Gauss–Legendre, order 4 (default)
  kTrapezoidal,  // Newmark average acceleration (trapezoidal rule), order 2
};

// Options of the evaluation model that are not scenario physics (tests, studies).
struct FullModelOptions {
  FullModelScheme scheme = FullModelScheme::kGauss4;
  // Multiplies k and d of the couplers inside each group (not the inter-group ones):
  // large values approach the rigid groups of the group model (MODEL.md §2).
  double within_group_coupler_factor = 1.0;
};

// Physical state of the full model.
struct FullState {
  double time_s = 0.0;
  double distance_m = 0.0;           // travelled by the lead vehicle's head since t = 0
  std::vector<double> speed_mps;     // per vehicle, head to tail
  std::vector<double> elongation_m;  // coupler behind vehicle i (+ = tension)
  std::vector<BrakeChannel> brake;   // per braked vehicle (FullModel::braked_vehicle)
  std::array<std::uint8_t, kMaxGroups> commanded_notch{};  // last notch commanded per group
  std::array<double, kMaxGroups> dynamic_brake_N{};  // developed, per locomotive (MODEL.md §9)
  std::uint8_t dynamic_brake_option = 0;             // NotchAction::dynamic_brake_option last
};

// Internal-step sample for traces.
struct FullSubstepSample {
  double time_s;
  double distance_m;
  std::array<double, kMaxGroups> group_speed_mps;  // mass-weighted
  std::array<double, kMaxGroups - 1> inter_group_coupler_N;
  double peak_coupler_force_N;  // max |f| over all couplers at this instant
  int peak_coupler;             // where it is
  double min_speed_margin_mps;  // min over vehicles of (lowest limit over span − v)
};

class FullModel {
 public:
  explicit FullModel(const Scenario& scenario, const FullModelOptions& options = {});

  const Scenario& scenario() const { return scenario_; }
  const Track& track() const { return track_; }
  int groups() const { return groups_; }
  int vehicles() const { return static_cast<int>(vehicle_.size()); }
  int couplers() const { return vehicles() - 1; }
  const MassProperties& vehicle(int i) const { return vehicle_[static_cast<size_t>(i)]; }
  int group_of(int i) const { return group_of_[static_cast<size_t>(i)]; }
  int locomotive_index(int g) const { return g * vehicles_per_group_; }
  // Coupler behind the last vehicle of group g (g = 0 .. groups−2): the one the group
  // model's coupler g stands for.
  int inter_group_coupler(int g) const { return (g + 1) * vehicles_per_group_ - 1; }
  double coupler_stiffness_N_per_m(int i) const { return stiffness_[static_cast<size_t>(i)]; }
  double coupler_damping_Ns_per_m(int i) const { return damping_[static_cast<size_t>(i)]; }
  // Braked vehicles (wagons; locomotives too if brake.locomotive_air_brake), one
  // channel each, in vehicle order; FullState::brake[c] belongs to braked_vehicle(c).
  int brake_channels() const { return static_cast<int>(braked_vehicle_.size()); }
  int braked_vehicle(int c) const { return braked_vehicle_[static_cast<size_t>(c)]; }
  double brake_delay_s(int c) const { return delay_s_[static_cast<size_t>(c)]; }
  double notch_coefficient(int notch) const { return notch_coefficient_[notch]; }
  FullModelScheme scheme() const { return scheme_; }
  double step_s() const { return h_s_; }
  int steps_per_decision() const { return steps_; }
  double decision_step_s() const { return dt_s_; }
  double total_mass_kg() const;
  double train_length_m() const;

  // Couplers unstressed and all speeds v0, or the quasi-static equilibrium of the
  // initial forces if sim.initial_equilibrium.
  FullState InitialState() const;

  // One decision step: `action` (notch per group) is commanded at state.time_s, the
  // disturbance w (m/s², per group) acts on every vehicle of its group. Cost C_t is
  // the mean over the internal steps of Σ f²/(n−1) over all 219 couplers.
  StepOutcome Step(const FullState& state, const NotchAction& action, const VecN& w,
                   FullState& next, std::vector<FullSubstepSample>* trace = nullptr) const;

  // What a group-level policy sees: mass-weighted group speeds, the inter-group
  // coupler elongations, per group the braked-mass-weighted mean developed level and
  // target (pending: the commands not yet active on any of the group's vehicles).
  GroupState GroupView(const FullState& state) const;

  double CouplerForce_N(const FullState& s, int i) const;
  std::vector<double> CouplerForces_N(const FullState& s) const;
  std::array<double, kMaxGroups> GroupSpeeds(const FullState& s) const;  // mass-weighted
  // Track span [tail, head] of vehicle i.
  void Span(const FullState& s, int i, double& tail_m, double& head_m) const;
  // Default scheme only: x ← S⁻¹ x with the ChainSolver of the stage matrix
  // S = M + hλ D + (hλ)² K, hλ = h (1/4 + i √3/12), one entry per vehicle (tests).
  void SolveStageMatrix(std::vector<std::complex<double>>& x) const;

 private:
  struct Workspace;
  void BuildVehicles();
  void BuildCouplers(const FullModelOptions& options);
  void Factorize();       // trapezoidal: CHOLMOD LLᵀ of M + h/2 D + h²/4 K
  void FactorizeGauss();  // Gauss: constants and the stage matrix's ChainSolver
  // S x = b with the factor of S = M + h/2 D + h²/4 K (in place on b).
  void Solve(std::vector<double>& b) const;
  void Heads(const FullState& s, std::vector<double>& head_m) const;
  // Non-brake external force and brake force per unit level at given heads/speeds.
  void EvaluateForces(const std::vector<double>& head_m, const std::vector<double>& speed_mps,
                      const VecN& w, const std::array<double, kMaxGroups>& db_N,
                      std::vector<double>& force_N, std::vector<double>& brake_per_level_N) const;
  double LineForceFast_N(int i, double tail_m, double head_m, size_t& stretch) const;
  double UniformSpeedLimit_mps(const std::vector<double>& head_m) const;
  double MinLimitFast_mps(double tail_m, double head_m, size_t& section) const;
  void Accelerations(const FullState& s, Workspace& ws) const;
  void AdvanceBrakes(FullState& s, double t_end_s, Workspace& ws) const;
  // One internal step; `db_N`: the dynamic brake where the scheme evaluates forces
  // (trapezoidal: the step's end; Gauss: its middle).
  void InternalStep(FullState& s, const VecN& w, const std::array<double, kMaxGroups>& db_N,
                    Workspace& ws) const;
  void InternalStepGauss(FullState& s, const VecN& w, const std::array<double, kMaxGroups>& db_N,
                         Workspace& ws) const;
  void AdvanceBrakesWithNodes(FullState& s, Workspace& ws) const;
  void CouplerForcesInto(const FullState& s, Workspace& ws) const;
  void Measure(const FullState& s, Workspace& ws, StepOutcome& out,
               std::vector<FullSubstepSample>* trace) const;

  Scenario scenario_;
  Track track_;
  FullModelScheme scheme_ = FullModelScheme::kGauss4;
  int groups_ = 0;
  int vehicles_per_group_ = 0;
  double dt_s_ = 2.0;
  double h_s_ = 0.05;
  int steps_ = 40;
  bool controlled_db_ = false;
  std::vector<MassProperties> vehicle_;
  std::vector<double> inv_mass_;
  std::vector<int> group_of_;
  std::vector<double> stiffness_;  // per coupler
  std::vector<double> damping_;
  std::vector<int> braked_vehicle_;
  std::vector<int> channel_of_;  // per vehicle: brake channel or −1
  std::vector<double> delay_s_;  // per channel
  std::vector<double> notch_coefficient_;
  // Exact brake law over one internal step h: decay e^{−h/T} and mean factor
  // (T/h)(1 − e^{−h/T}) for apply and release.
  double apply_decay_ = 0.0, release_decay_ = 0.0, apply_mean_ = 0.0, release_mean_ = 0.0;
  // Track stretches of constant grade and curvature: breaks and m g (grade + 700/R) 1e-3 / m.
  std::vector<double> break_m_;
  std::vector<double> line_specific_N_per_kg_;
  // CHOLMOD factor S = L Lᵀ (bidiagonal L), copied: 1/L_jj, L_{j,j−1}/L_jj, L_{j+1,j}/L_jj.
  std::vector<double> diag_inv_;
  std::vector<double> forward_;
  std::vector<double> backward_;
  // Gauss–Legendre: nodes c_j, hλ = mu, the weights (w1, w2) of the stage right-hand
  // sides in the transformed system and their sum omega (Re omega = 1); decay factors
  // of the brake law from t_n to each node; the solver of S = M + hλ D + (hλ)² K.
  double node_c_[2] = {0.0, 0.0};
  double mu_re_ = 0.0, mu_im_ = 0.0;
  double w_re_[2] = {0.0, 0.0}, w_im_[2] = {0.0, 0.0};
  double omega_re_ = 1.0, omega_im_ = 0.0;
  double apply_node_decay_[2] = {0.0, 0.0}, release_node_decay_[2] = {0.0, 0.0};
  ChainSolver stage_;
};

}  // namespace hhadp
