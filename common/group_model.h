#pragma once
// The 4-subgroup train model used for learning (MODEL.md §2, §4; paper Eq 18–19).
// Linear coupler/velocity dynamics are discretized exactly (zero-order hold of the
// state, first-order hold of the inputs); resistance, grade, curve and brake forces
// enter as inputs that vary linearly over each sub-step, with sub-step boundaries at
// every brake activation. The model is immutable; Step() is a pure function of
// (model, state, action, disturbance), so many paths run side by side.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Dense>

#include "common/brake_channel.h"
#include "common/forces.h"
#include "common/scenario.h"
#include "common/track.h"

namespace hhadp {

inline constexpr int kMaxDim = 2 * kMaxGroups;  // n-1 elongations, n speeds, 1 distance

using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxGroups, 1>;
using VecZ = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDim, 1>;
using MatZZ = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDim, kMaxDim>;
using MatZN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDim, kMaxGroups>;

// One decision: a notch index per group (index into BrakeParams::notches_kPa; 0 =
// release) and, with train.dynamic_brake = "controlled", each locomotive's
// dynamic-brake command (N, clipped to [0, envelope(v)]; ignored in "max" mode).
struct NotchAction {
  std::array<std::uint8_t, kMaxGroups> notch{};
  std::array<double, kMaxGroups> dynamic_brake_N{};
  // Which of the learner's dynamic-brake choices the commands come from (its table's
  // categorical axis); 0 for every other policy.
  std::uint8_t dynamic_brake_option = 0;
  bool operator==(const NotchAction&) const = default;
  // Same notch for each of the first `groups` groups (the brake rules' view).
  bool SameNotches(const NotchAction& o, int groups) const {
    for (int g = 0; g < groups; ++g)
      if (notch[static_cast<size_t>(g)] != o.notch[static_cast<size_t>(g)]) return false;
    return true;
  }
};

// Physical state of the group model.
struct GroupState {
  double time_s = 0.0;
  double distance_m = 0.0;  // travelled by the lead group's head since t = 0
  std::array<double, kMaxGroups> speed_mps{};
  std::array<double, kMaxGroups - 1> elongation_m{};  // coupler behind group i (+ = tension)
  std::array<BrakeChannel, kMaxGroups> brake{};
  std::array<std::uint8_t, kMaxGroups> commanded_notch{};  // last notch commanded per group
  std::array<double, kMaxGroups> dynamic_brake_N{};  // developed, per locomotive (MODEL.md §9)
  std::uint8_t dynamic_brake_option = 0;             // NotchAction::dynamic_brake_option last
};

// The locomotives' developed dynamic brake in total (N), over the first `groups` groups.
inline double TotalDynamicBrake_N(const GroupState& s, int groups) {
  double total = 0.0;
  for (int g = 0; g < groups; ++g) total += s.dynamic_brake_N[static_cast<std::size_t>(g)];
  return total;
}

// What one decision step produced (MODEL.md §6 cost: mean over sub-steps of Σ f²/(n−1)).
struct StepOutcome {
  double cost_N2 = 0.0;               // C_t
  double peak_coupler_force_N = 0.0;  // max |f| over sub-step ends
  double min_speed_margin_mps = 0.0;  // min over groups and sub-steps of (limit − v)
  double max_speed_mps = 0.0;
  bool stalled = false;  // some group's speed fell to 0
};

// Per-group forces at a state (for CSV output and checks).
struct GroupForces {
  std::array<double, kMaxGroups> air_brake_N{};
  std::array<double, kMaxGroups> rheostatic_N{};
  std::array<double, kMaxGroups - 1> coupler_N{};
};

// Deterministic prediction of one step with w = 0 and the exact linear map from
// the per-group disturbance w (m/s², constant over the epoch) to the next state:
// z_next(w) = z_next(0) + disturbance_map · w (up to the second-order effect of w on
// the nonlinear forces inside the step).
struct StepPrediction {
  GroupState next;
  StepOutcome outcome;
};

// Sub-step sample for traces (--substeps output).
struct SubstepSample {
  double time_s;
  double distance_m;
  std::array<double, kMaxGroups> speed_mps;
  std::array<double, kMaxGroups - 1> coupler_N;
};

class GroupModel {
 private:
  struct Discretization {
    MatZZ phi;     // e^{Ā h}
    MatZN gamma0;  // ∫ e^{Āτ} dτ B̄            (input held at its start value)
    MatZN gamma1;  // (1/h)∫ e^{Ā(h−τ)} τ dτ B̄  (input ramp to its end value)
    double h_s = 0.0;
  };

 public:
  explicit GroupModel(const Scenario& scenario);

  // The sub-steps of one prediction (Predict with a trace), from which PredictVariant
  // derives the predictions of actions with the same air notches and other
  // dynamic-brake commands. Large (tens of kB): keep one per thread and reuse it.
  class PredictionTrace {
   public:
    // False when the prediction left the epoch's sub-step grid (a command off it):
    // PredictVariant then predicts in full, as it does for another model's trace.
    bool valid() const { return valid_; }

   private:
    friend class GroupModel;
    // A prediction by `model` from `start` with `action`, no sub-step kept yet.
    void Start(const GroupModel* model, const GroupState& start, const NotchAction& action);
    // Keeps one sub-step of `d` ending at packed state z (`dim` entries); one off the
    // epoch's grid (`off_grid`) or past kCapacity invalidates the trace.
    void Keep(const Discretization& d, bool off_grid, double t0_s, double t1_s, const double* z,
              int dim, const std::array<double, kMaxGroups>& air_N,
              const std::array<double, kMaxGroups>& db0_N,
              const std::array<double, kMaxGroups>& db1_N);
    struct Substep {
      const Discretization* discretization;
      double t0_s, t1_s;                            // its start and end
      std::array<double, kMaxDim> z;                // state at its end
      std::array<double, kMaxGroups> air_N;         // air brake at its end (all_couplers)
      std::array<double, kMaxGroups> db0_N, db1_N;  // dynamic brake at start and end
    };
    static constexpr int kCapacity = 96;
    std::array<Substep, kCapacity> substeps_;
    int count_ = 0;
    bool valid_ = false;
    const GroupModel* model_ = nullptr;
    GroupState start_, next_;
    NotchAction action_;
  };

  int groups() const { return n_; }
  int dim() const { return dim_; }
  const Scenario& scenario() const { return scenario_; }
  const Track& track() const { return track_; }
  const MassProperties& mass(int g) const { return mass_[static_cast<size_t>(g)]; }
  double brake_delay_s(int g) const { return delay_s_[static_cast<size_t>(g)]; }
  bool controlled_dynamic_brake() const { return controlled_db_; }
  bool all_couplers() const { return all_couplers_; }
  // Couplers C_t counts: n − 1, or every coupler of the train (all_couplers).
  int counted_couplers() const { return counted_couplers_; }
  // Effective stiffness and damping of the inter-group couplers (train.group_coupling).
  double coupler_stiffness_N_per_m() const { return k_; }
  double coupler_damping_Ns_per_m() const { return d_; }
  // The undamped oscillation modes of the groups joined by their couplers (K φ = ω² M φ),
  // n − 1 of them, slowest first: shape φ (max |φ_g| = 1, φ_0 > 0) and ω (rad/s).
  struct Mode {
    std::array<double, kMaxGroups> shape{};
    double omega_radps = 0.0;
  };
  const std::vector<Mode>& modes() const { return modes_; }
  // Each locomotive's command clipped to its envelope at the state's speed (controlled
  // dynamic brake; zeros in "max" mode).
  std::array<double, kMaxGroups> DynamicBrakeTargets(const GroupState& state,
                                                     const NotchAction& action) const;
  // Dynamic-brake force of group g over a step from `state` towards `target`
  // (DynamicBrakeTargets), `tau_s` into the step: the rate limit's ramp. "max" mode:
  // F_max.
  double DynamicBrakeAt_N(const GroupState& state, const std::array<double, kMaxGroups>& target,
                          int g, double tau_s) const {
    const auto gi = static_cast<size_t>(g);
    if (!controlled_db_) return mass_[gi].rheostatic_N;
    return DynamicBrakeRampTo_N(scenario_.train, state.dynamic_brake_N[gi], target[gi], tau_s);
  }
  // Sum over the couplers inside group g (rigid, quasi-static; MODEL.md §9) of f² and
  // their largest |f|, for dynamic brake D, air brake B and the inter-group tensions
  // ahead and behind.
  double InternalCouplerSquares_N2(double db_N, double air_N, double ahead_N, double behind_N,
                                   double& peak_N) const {
    const std::array<double, 4> x{db_N, air_N, ahead_N, behind_N};
    // T_j is affine in j, so the largest internal force sits at the first or last row.
    double front = 0.0, back = 0.0;
    for (int i = 0; i < 4; ++i) {
      front += internal_ends_[0][i] * x[i];
      back += internal_ends_[1][i] * x[i];
    }
    peak_N = std::max(peak_N, std::max(std::abs(front), std::abs(back)));
    // xᵀ Q x over Q's upper triangle (off-diagonal terms doubled in internal_q_).
    const auto& q = internal_q_;
    return x[0] * (q[0] * x[0] + q[1] * x[1] + q[2] * x[2] + q[3] * x[3]) +
           x[1] * (q[4] * x[1] + q[5] * x[2] + q[6] * x[3]) + x[2] * (q[7] * x[2] + q[8] * x[3]) +
           x[3] * q[9] * x[3];
  }
  double decision_step_s() const { return dt_; }

  GroupState InitialState() const;

  // One decision step (Eq 19): apply `action` at state.time_s, integrate Δt with the
  // disturbance w (per group, m/s²). `trace` (optional) receives every sub-step end.
  StepOutcome Step(const GroupState& state, const NotchAction& action, const VecN& w,
                   GroupState& next, std::vector<SubstepSample>* trace = nullptr) const;
  // Eq (22): the post-decision state is the w = 0 step; `trace` (optional) keeps its
  // sub-steps for PredictVariant.
  StepOutcome Predict(const GroupState& state, const NotchAction& action, GroupState& next,
                      PredictionTrace* trace = nullptr) const;
  // The prediction of `action`, which has the traced action's air notches and its own
  // dynamic-brake commands (controlled dynamic brake): the traced sub-steps plus the
  // exact response of the linear coupler and speed dynamics to the difference in
  // dynamic-brake force, with the speed- and position-dependent forces (running
  // resistance, grade, curve, air-brake friction) those of the traced sub-steps
  // (docs/LEARNING.md "Shared predictions"). The traced action's own commands give the
  // traced prediction exactly.
  StepOutcome PredictVariant(const PredictionTrace& trace, const NotchAction& action,
                             GroupState& next) const;
  // Eq (23) made explicit: add the disturbance's effect to a prediction.
  void ApplyDisturbance(const VecN& w, GroupState& predicted) const;
  const MatZN& disturbance_map() const { return disturbance_map_; }

  // Forces acting at a state (coupler forces from elongations and speeds).
  GroupForces Forces(const GroupState& state) const;
  double CouplerForce_N(const GroupState& s, int i) const;
  // Track span [tail, head] occupied by group g at a state.
  void Span(const GroupState& s, int g, double& tail_m, double& head_m) const;
  // Lowest speed limit over group g's span.
  double SpeedLimit_mps(const GroupState& s, int g) const;
  // Max of the continuous-time matrix Ā's oscillation (for tests): ω, ζ of the
  // mode of two equal groups joined by one coupler.
  const MatZZ& continuous_A() const { return A_; }

 private:
  Discretization Discretize(double h_s) const;
  // Construction, in this order: the groups' mass points and brake delays; the rows of
  // the quasi-static forces inside a group; the continuous-time Ā, B̄ and the modes; the
  // discretizations of the sub-step lengths and the disturbance map.
  void BuildMasses();
  void BuildInternalCouplers();
  void BuildLinearPart();
  void BuildDiscretizations();
  void BuildModes();
  const Discretization& DiscretizationFor(double h_s, Discretization& scratch) const;

  // z = [elongations, speeds, distance] for the first z.size()/2 groups (dynamic or
  // fixed-size vectors).
  template <class Z>
  void PackTo(const GroupState& s, Z& z) const;
  VecZ Pack(const GroupState& s) const;
  void Unpack(const VecZ& z, GroupState& s) const;
  // Input forces (N, per group, u.size() groups) at a packed state and brake levels.
  template <class Z, class U>
  void Inputs(const Z& z, const std::array<double, kMaxGroups>& level,
              const std::array<double, kMaxGroups>& db_N, const VecN& w, U& u) const;
  StepOutcome Integrate(const GroupState& state, const NotchAction& action, const VecN& w,
                        GroupState& next, std::vector<SubstepSample>* trace,
                        PredictionTrace* prediction) const;
  // The step for N groups with fixed-size vectors (Integrate dispatches on n_).
  template <int N>
  StepOutcome IntegrateN(const GroupState& state, const NotchAction& action, const VecN& w,
                         GroupState& next, std::vector<SubstepSample>* trace,
                         PredictionTrace* prediction) const;
  template <int N>
  StepOutcome VariantN(const PredictionTrace& trace, const NotchAction& action,
                       GroupState& next) const;
  // The step's commands: each group's notch to its brake channel (after its delay) and
  // the dynamic-brake choice, into `next`.
  template <int N>
  void IssueCommands(const GroupState& state, const NotchAction& action, GroupState& next) const;
  // One sub-step of D.h_s from packed state z (predictor–corrector, first-order hold of
  // the inputs): z and next's brake levels to its end, `air_N` the air brake there
  // (all_couplers only); db0_N, db1_N the dynamic brake at its start and end.
  template <int N, class Z>
  void AdvanceSubstep(const Discretization& D, const VecN& w,
                      const std::array<double, kMaxGroups>& db0_N,
                      const std::array<double, kMaxGroups>& db1_N, Z& z, GroupState& next,
                      std::array<double, kMaxGroups>& air_N) const;
  // The end of a sub-step of h_s at packed state z, with air brake `air_N` (read only
  // for all_couplers) and dynamic brake `db_N`: its coupler forces `f`, its share of
  // the cost, the peak force, speed margins and stalling in `out`, and z's elongations,
  // speeds and distance in `next`.
  template <int N, class Z>
  void SubstepEnd(const Z& z, const std::array<double, kMaxGroups>& air_N,
                  const std::array<double, kMaxGroups>& db_N, double h_s, StepOutcome& out,
                  GroupState& next, std::array<double, kMaxGroups>& f) const;

  Scenario scenario_;
  double train_length_m_ = 0.0;  // cached: every force evaluation needs it
  Track track_;
  int n_ = 0;
  int dim_ = 0;
  double dt_ = 2.0;
  double h_max_ = 0.5;
  std::array<MassProperties, kMaxGroups> mass_{};
  std::array<double, kMaxGroups> delay_s_{};
  std::vector<double> notch_coefficient_;  // β_c per notch index
  double k_ = 0.0, d_ = 0.0;               // inter-group coupler (train.group_coupling)
  std::vector<Mode> modes_;
  bool controlled_db_ = false;
  bool all_couplers_ = false;
  int counted_couplers_ = 1;
  // Internal couplers of a rigid group: T_j = a_j · (D, B, T_ahead, T_behind), the first
  // and last rows a_j, and the quadratic form Q = Σ_j a_j a_jᵀ as its upper triangle
  // row by row, off-diagonal entries doubled.
  std::array<std::array<double, 4>, 2> internal_ends_{};
  std::array<double, 10> internal_q_{};
  MatZZ A_;
  MatZN B_;
  Discretization uniform_;                            // h = Δt / substeps
  double apply_factor_ = 0.0, release_factor_ = 0.0;  // brake decay over one uniform sub-step
  std::map<long long, Discretization> cache_;         // by segment length in ns (brake activations)
  MatZN disturbance_map_;                             // Γ0(Δt) · diag(m)
};

}  // namespace hhadp
