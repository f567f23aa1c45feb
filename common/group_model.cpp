#include "common/group_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <unsupported/Eigen/MatrixFunctions>

#include "common/error.h"

namespace hhadp {

GroupModel::GroupModel(const Scenario& scenario) : scenario_(scenario), track_(scenario.track) {
  train_length_m_ = scenario_.train.train_length_m();
  const auto& tp = scenario_.train;
  const auto& bp = scenario_.brake;
  n_ = tp.groups();
  if (n_ > kMaxGroups)
    throw InputError("train.locomotives: the group model supports at most 8 groups");
  dim_ = 2 * n_;
  dt_ = scenario_.trip.decision_step_s;
  h_max_ = dt_ / scenario_.sim.group_substeps;
  for (double kPa : bp.notches_kPa) notch_coefficient_.push_back(bp.service_coefficient(kPa));
  BuildMasses();
  controlled_db_ = tp.dynamic_brake == DynamicBrakeMode::kControlled;
  all_couplers_ = scenario_.trip.objective == Objective::kAllCouplers;
  counted_couplers_ = all_couplers_ ? tp.vehicles() - 1 : std::max(1, n_ - 1);
  BuildInternalCouplers();
  BuildLinearPart();
  BuildDiscretizations();
}

void GroupModel::BuildMasses() {
  const auto& tp = scenario_.train;
  const auto& bp = scenario_.brake;
  // Mass points (MODEL.md §2): group g = locomotive g followed by its wagons.
  const double group_len = tp.group_length_m();
  for (int g = 0; g < n_; ++g) {
    auto& m = mass_[g];
    m.mass_kg = tp.group_mass_kg();
    m.braked_mass_kg = tp.wagons_per_group * tp.wagon_mass_kg +
                       (bp.locomotive_air_brake ? tp.locomotive_mass_kg : 0.0);
    m.rheostatic_N = tp.rheostatic_brake_max_N;
    m.length_m = group_len;
    m.head_offset_m = g * (group_len + tp.coupler_gap_m);
    // Pipe delay from the locomotive to the middle of the group's wagons, plus the
    // radio link for remote groups (MODEL.md §3).
    const double to_middle_m =
        tp.locomotive_length_m + 0.5 * tp.wagons_per_group * (tp.wagon_length_m + tp.coupler_gap_m);
    delay_s_[g] =
        bp.ecp ? 0.0
               : to_middle_m / bp.pipe_propagation_speed_mps + (g > 0 ? bp.radio_delay_s : 0.0);
  }
}

void GroupModel::BuildInternalCouplers() {
  const auto& tp = scenario_.train;
  const auto& bp = scenario_.brake;
  // Rows of the quasi-static internal forces (MODEL.md §9): vehicle 1 is the
  // locomotive; the air brake is shared by braked mass.
  const double group_m = tp.group_mass_kg();
  const double braked = mass_[0].braked_mass_kg;
  const double loco_braked = bp.locomotive_air_brake ? tp.locomotive_mass_kg : 0.0;
  Eigen::Matrix4d q = Eigen::Matrix4d::Zero();
  for (int j = 1; j <= tp.wagons_per_group; ++j) {
    const double front_m = tp.locomotive_mass_kg + (j - 1) * tp.wagon_mass_kg;
    const double front_braked = loco_braked + (j - 1) * tp.wagon_mass_kg;
    const double r = front_m / group_m;
    const double b_share = braked > 0.0 ? front_braked / braked : 0.0;
    const Eigen::Vector4d row(-1.0 + r, -b_share + r, 1.0 - r, r);
    q += row * row.transpose();
    for (int i = 0; i < 4; ++i) internal_ends_[j == 1 ? 0 : 1][i] = row(i);
  }
  if (tp.wagons_per_group == 1) internal_ends_[1] = internal_ends_[0];
  size_t k = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i; j < 4; ++j) internal_q_[k++] = (i == j ? 1.0 : 2.0) * q(i, j);
}

void GroupModel::BuildLinearPart() {
  const auto& tp = scenario_.train;
  // Continuous-time linear part, Eq (18): z = [l_1..l_{n-1}, v_1..v_n, s].
  k_ = tp.coupler_stiffness_N_per_m / tp.group_coupler_series();
  d_ = tp.coupler_damping_Ns_per_m / tp.group_coupler_series();
  const double k = k_;
  const double d = d_;
  A_ = MatZZ::Zero(dim_, dim_);
  B_ = MatZN::Zero(dim_, n_);
  const int v0 = n_ - 1;
  for (int i = 0; i < n_ - 1; ++i) {
    A_(i, v0 + i) = 1.0;  // dl_i/dt = v_i − v_{i+1}
    A_(i, v0 + i + 1) = -1.0;
    // f_i = k l_i + d (v_i − v_{i+1}) pulls i back and i+1 forward.
    const double mi = mass_[i].mass_kg;
    const double mj = mass_[i + 1].mass_kg;
    A_(v0 + i, i) -= k / mi;
    A_(v0 + i, v0 + i) -= d / mi;
    A_(v0 + i, v0 + i + 1) += d / mi;
    A_(v0 + i + 1, i) += k / mj;
    A_(v0 + i + 1, v0 + i) += d / mj;
    A_(v0 + i + 1, v0 + i + 1) -= d / mj;
  }
  A_(dim_ - 1, v0) = 1.0;  // ds/dt = v_1
  BuildModes();
  for (int g = 0; g < n_; ++g) B_(v0 + g, g) = 1.0 / mass_[g].mass_kg;
}

void GroupModel::BuildDiscretizations() {
  const auto& bp = scenario_.brake;
  uniform_ = Discretize(h_max_);
  apply_factor_ = std::exp(-uniform_.h_s / bp.apply_time_constant_s);
  release_factor_ = std::exp(-uniform_.h_s / bp.release_time_constant_s);
  // Segment lengths that brake activations create: commands are issued at epoch
  // starts, so activations fall at (delay mod Δt) inside an epoch.
  std::vector<double> breaks = {0.0, dt_};
  for (int g = 0; g < n_; ++g) breaks.push_back(std::fmod(delay_s_[g], dt_));
  for (double a : breaks)
    for (double b : breaks) {
      if (b - a <= 1e-9) continue;
      const double pieces = std::ceil((b - a) / h_max_ - 1e-9);
      const double h = (b - a) / pieces;
      cache_.emplace(std::llround(h * 1e9), Discretize(h));
    }
  const Discretization whole = Discretize(dt_);
  disturbance_map_ = whole.gamma0;
  for (int g = 0; g < n_; ++g) disturbance_map_.col(g) *= mass_[g].mass_kg;
}

void GroupModel::BuildModes() {
  // Symmetric form S = M^{-1/2} K M^{-1/2}: its eigenvectors y give φ = M^{-1/2} y.
  Eigen::MatrixXd sym = Eigen::MatrixXd::Zero(n_, n_);
  for (int i = 0; i + 1 < n_; ++i) {
    const double mi = mass_[i].mass_kg, mj = mass_[i + 1].mass_kg;
    sym(i, i) += k_ / mi;
    sym(i + 1, i + 1) += k_ / mj;
    sym(i, i + 1) -= k_ / std::sqrt(mi * mj);
    sym(i + 1, i) -= k_ / std::sqrt(mi * mj);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(sym);
  for (int k = 1; k < n_; ++k) {  // eigenvalue 0 (ascending first): the rigid motion
    Mode mode;
    mode.omega_radps = std::sqrt(std::max(0.0, eig.eigenvalues()(k)));
    double top = 0.0;
    for (int g = 0; g < n_; ++g) {
      mode.shape[g] = eig.eigenvectors()(g, k) / std::sqrt(mass_[g].mass_kg);
      top = std::max(top, std::abs(mode.shape[g]));
    }
    const double scale = (mode.shape[0] < 0.0 ? -1.0 : 1.0) / top;
    for (int g = 0; g < n_; ++g) mode.shape[g] *= scale;
    modes_.push_back(mode);
  }
}

GroupModel::Discretization GroupModel::Discretize(double h_s) const {
  // Augmented exponential: d/dt [z; u; r] = [[Ā, B̄, 0]; [0, 0, I]; [0, 0, 0]] [z; u; r]
  // gives z(h) = Φ z0 + Γ0 u0 + Γr r with r = (u1 − u0)/h, so Γ1 = Γr / h.
  const int m = dim_ + 2 * n_;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(m, m);
  M.topLeftCorner(dim_, dim_) = A_;
  M.block(0, dim_, dim_, n_) = B_;
  M.block(dim_, dim_ + n_, n_, n_) = Eigen::MatrixXd::Identity(n_, n_);
  const Eigen::MatrixXd E = (M * h_s).exp();
  Discretization d;
  d.h_s = h_s;
  d.phi = E.topLeftCorner(dim_, dim_);
  d.gamma0 = E.block(0, dim_, dim_, n_);
  d.gamma1 = E.block(0, dim_ + n_, dim_, n_) / h_s;
  return d;
}

const GroupModel::Discretization& GroupModel::DiscretizationFor(double h_s,
                                                                Discretization& scratch) const {
  if (std::abs(h_s - uniform_.h_s) < 1e-9) return uniform_;
  const auto it = cache_.find(std::llround(h_s * 1e9));
  if (it != cache_.end()) return it->second;
  scratch = Discretize(h_s);  // a command off the epoch grid: rare, exact but slower
  return scratch;
}

GroupState GroupModel::InitialState() const {
  GroupState s;
  s.time_s = 0.0;
  s.distance_m = 0.0;
  for (int g = 0; g < n_; ++g) s.speed_mps[g] = kmh_to_mps(scenario_.trip.initial_speed_kmh);
  // The train arrives with its dynamic brake at the envelope (the paper's holding).
  for (int g = 0; g < n_; ++g)
    s.dynamic_brake_N[g] = controlled_db_ ? scenario_.train.dynamic_brake_envelope_N(s.speed_mps[g])
                                          : mass_[g].rheostatic_N;
  if (scenario_.sim.initial_equilibrium && n_ > 1) {
    // Couplers stretched so that every group has the same acceleration (quasi-static).
    VecZ z = Pack(s);
    std::array<double, kMaxGroups> level{};
    VecN u(n_);
    Inputs(z, level, s.dynamic_brake_N, VecN::Zero(n_), u);
    double total_m = 0.0;
    for (int g = 0; g < n_; ++g) total_m += mass_[g].mass_kg;
    const double a = u.sum() / total_m;
    double f = 0.0;
    for (int i = 0; i < n_ - 1; ++i) {
      f += u(i) - mass_[i].mass_kg * a;  // force the coupler must carry
      s.elongation_m[i] = f / k_;
    }
  }
  return s;
}

template <class Z>
void GroupModel::PackTo(const GroupState& s, Z& z) const {
  const int n = static_cast<int>(z.size()) / 2;
  for (int i = 0; i < n - 1; ++i) z(i) = s.elongation_m[i];
  for (int g = 0; g < n; ++g) z(n - 1 + g) = s.speed_mps[g];
  z(2 * n - 1) = s.distance_m;
}

VecZ GroupModel::Pack(const GroupState& s) const {
  VecZ z(dim_);
  PackTo(s, z);
  return z;
}

void GroupModel::Unpack(const VecZ& z, GroupState& s) const {
  for (int i = 0; i < n_ - 1; ++i) s.elongation_m[i] = z(i);
  for (int g = 0; g < n_; ++g) s.speed_mps[g] = z(n_ - 1 + g);
  s.distance_m = z(dim_ - 1);
}

void GroupModel::Span(const GroupState& s, int g, double& tail_m, double& head_m) const {
  // Group g's head trails the lead's head by its offset plus the coupler elongations ahead.
  double stretch = 0.0;
  for (int i = 0; i < g; ++i) stretch += s.elongation_m[i];
  head_m = train_length_m_ + s.distance_m - mass_[g].head_offset_m - stretch;
  tail_m = head_m - mass_[g].length_m;
}

double GroupModel::SpeedLimit_mps(const GroupState& s, int g) const {
  double tail, head;
  Span(s, g, tail, head);
  return track_.min_speed_limit_mps(tail, head);
}

template <class Z, class U>
void GroupModel::Inputs(const Z& z, const std::array<double, kMaxGroups>& level,
                        const std::array<double, kMaxGroups>& db_N, const VecN& w, U& u) const {
  const auto& tp = scenario_.train;
  const auto& bp = scenario_.brake;
  const int n = static_cast<int>(u.size());
  const double lead_head = train_length_m_ + z(2 * n - 1);
  double stretch = 0.0;
  for (int g = 0; g < n; ++g) {
    const auto& m = mass_[g];
    if (g > 0) stretch += z(g - 1);
    const double head = lead_head - m.head_offset_m - stretch;
    u(g) = ExternalForce_N(tp, bp, track_, m, z(n - 1 + g), head - m.length_m, head, level[g], w(g),
                           db_N[g]);
  }
}

double GroupModel::CouplerForce_N(const GroupState& s, int i) const {
  return k_ * s.elongation_m[i] + d_ * (s.speed_mps[i] - s.speed_mps[i + 1]);
}

std::array<double, kMaxGroups> GroupModel::DynamicBrakeTargets(const GroupState& state,
                                                               const NotchAction& action) const {
  std::array<double, kMaxGroups> target{};
  if (controlled_db_)
    for (int g = 0; g < n_; ++g)
      target[g] =
          DynamicBrakeTarget_N(scenario_.train, action.dynamic_brake_N[g], state.speed_mps[g]);
  return target;
}

GroupForces GroupModel::Forces(const GroupState& s) const {
  GroupForces f;
  const auto& bp = scenario_.brake;
  for (int g = 0; g < n_; ++g) {
    const auto& m = mass_[g];
    f.air_brake_N[g] = AirBrakeForce_N(bp, m.braked_mass_kg, s.speed_mps[g], s.brake[g].level);
    f.rheostatic_N[g] = controlled_db_ ? s.dynamic_brake_N[g] : m.rheostatic_N;
  }
  for (int i = 0; i < n_ - 1; ++i) f.coupler_N[i] = CouplerForce_N(s, i);
  return f;
}

StepOutcome GroupModel::Step(const GroupState& state, const NotchAction& action, const VecN& w,
                             GroupState& next, std::vector<SubstepSample>* trace) const {
  return Integrate(state, action, w, next, trace, nullptr);
}

StepOutcome GroupModel::Predict(const GroupState& state, const NotchAction& action,
                                GroupState& next, PredictionTrace* trace) const {
  return Integrate(state, action, VecN::Zero(n_), next, nullptr, trace);
}

void GroupModel::ApplyDisturbance(const VecN& w, GroupState& predicted) const {
  VecZ z = Pack(predicted);
  z.noalias() += disturbance_map_ * w;
  Unpack(z, predicted);
}

StepOutcome GroupModel::Integrate(const GroupState& state, const NotchAction& action, const VecN& w,
                                  GroupState& next, std::vector<SubstepSample>* trace,
                                  PredictionTrace* prediction) const {
  // Fixed-size kernels per group count (1..kMaxGroups): the products and loops unroll.
  constexpr auto kernels = []<std::size_t... I>(std::index_sequence<I...>) {
    return std::array{&GroupModel::IntegrateN<static_cast<int>(I) + 1>...};
  };
  static constexpr auto kKernels = kernels(std::make_index_sequence<kMaxGroups>{});
  return (this->*kKernels[static_cast<std::size_t>(n_ - 1)])(state, action, w, next, trace,
                                                             prediction);
}

StepOutcome GroupModel::PredictVariant(const PredictionTrace& trace, const NotchAction& action,
                                       GroupState& next) const {
  HHADP_CHECK(trace.model_ != nullptr, "PredictVariant needs a trace that Predict filled");
  if (!trace.valid_ || trace.model_ != this || !controlled_db_ ||
      !action.SameNotches(trace.action_, n_))
    return Predict(trace.start_, action, next);
  constexpr auto kernels = []<std::size_t... I>(std::index_sequence<I...>) {
    return std::array{&GroupModel::VariantN<static_cast<int>(I) + 1>...};
  };
  static constexpr auto kKernels = kernels(std::make_index_sequence<kMaxGroups>{});
  return (this->*kKernels[static_cast<std::size_t>(n_ - 1)])(trace, action, next);
}

template <int N, class Z>
void GroupModel::SubstepEnd(const Z& z, const std::array<double, kMaxGroups>& air_N,
                            const std::array<double, kMaxGroups>& db_N, double h_s,
                            StepOutcome& out, GroupState& next,
                            std::array<double, kMaxGroups>& f) const {
  double sum = 0.0;
  double peak = out.peak_coupler_force_N;
  for (int i = 0; i < N - 1; ++i) {
    f[i] = k_ * z(i) + d_ * (z(N - 1 + i) - z(N + i));
    sum += f[i] * f[i];
    peak = std::max(peak, std::abs(f[i]));
    next.elongation_m[i] = z(i);
  }
  if (all_couplers_) {
    for (int g = 0; g < N; ++g)
      sum += InternalCouplerSquares_N2(db_N[g], air_N[g], g > 0 ? f[g - 1] : 0.0,
                                       g + 1 < N ? f[g] : 0.0, peak);
  }
  out.cost_N2 += sum / counted_couplers_ * (h_s / dt_);
  out.peak_coupler_force_N = peak;
  next.distance_m = z(2 * N - 1);
  // Speeds and the speed margin over each group's span.
  const double lead_head = train_length_m_ + next.distance_m;
  double stretch = 0.0;
  for (int g = 0; g < N; ++g) {
    const double v = z(N - 1 + g);
    next.speed_mps[g] = v;
    if (g > 0) stretch += z(g - 1);
    const double head = lead_head - mass_[g].head_offset_m - stretch;
    out.max_speed_mps = std::max(out.max_speed_mps, v);
    out.min_speed_margin_mps = std::min(
        out.min_speed_margin_mps, track_.min_speed_limit_mps(head - mass_[g].length_m, head) - v);
    if (v <= 0.0) out.stalled = true;
  }
}

void GroupModel::PredictionTrace::Start(const GroupModel* model, const GroupState& start,
                                        const NotchAction& action) {
  model_ = model;
  start_ = start;
  action_ = action;
  count_ = 0;
  valid_ = true;
}

void GroupModel::PredictionTrace::Keep(const Discretization& d, bool off_grid, double t0_s,
                                       double t1_s, const double* z, int dim,
                                       const std::array<double, kMaxGroups>& air_N,
                                       const std::array<double, kMaxGroups>& db0_N,
                                       const std::array<double, kMaxGroups>& db1_N) {
  if (!valid_) return;
  if (off_grid || count_ == kCapacity) {
    valid_ = false;
    return;
  }
  auto& st = substeps_[static_cast<size_t>(count_++)];
  st.discretization = &d;
  st.t0_s = t0_s;
  st.t1_s = t1_s;
  for (int j = 0; j < dim; ++j) st.z[j] = z[j];
  st.air_N = air_N;
  st.db0_N = db0_N;
  st.db1_N = db1_N;
}

template <int N>
void GroupModel::IssueCommands(const GroupState& state, const NotchAction& action,
                               GroupState& next) const {
  // Commands take effect after each group's delay (MODEL.md §3).
  const double t0 = state.time_s;
  for (int g = 0; g < N; ++g) {
    const auto gi = static_cast<size_t>(g);
    if (action.notch[gi] != state.commanded_notch[gi]) {
      next.brake[gi].command(t0, delay_s_[gi], notch_coefficient_[action.notch[gi]]);
      next.commanded_notch[gi] = action.notch[gi];
    }
  }
  next.dynamic_brake_option = controlled_db_ ? action.dynamic_brake_option : 0;
}

template <int N, class Z>
void GroupModel::AdvanceSubstep(const Discretization& D, const VecN& w,
                                const std::array<double, kMaxGroups>& db0_N,
                                const std::array<double, kMaxGroups>& db1_N, Z& z, GroupState& next,
                                std::array<double, kMaxGroups>& air_N) const {
  using U = Eigen::Matrix<double, N, 1>;
  using Phi = Eigen::Map<const Eigen::Matrix<double, 2 * N, 2 * N>>;
  using Gamma = Eigen::Map<const Eigen::Matrix<double, 2 * N, N>>;
  const auto& bp = scenario_.brake;
  const bool uniform = &D == &uniform_;
  std::array<double, kMaxGroups> level0{}, level1{};
  for (int g = 0; g < N; ++g) {
    const auto& ch = next.brake[g];
    level0[g] = ch.level;
    level1[g] = uniform
                    ? ch.level_after_factor(apply_factor_, release_factor_)
                    : ch.level_after(D.h_s, bp.apply_time_constant_s, bp.release_time_constant_s);
  }
  U u0, u1;
  Inputs(z, level0, db0_N, w, u0);
  // Predictor: exact response with the inputs held; corrector: first-order hold
  // with the inputs re-evaluated at the predicted end of the sub-step.
  Z z_est;
  z_est.noalias() = Phi(D.phi.data()).lazyProduct(z);
  z_est.noalias() += Gamma(D.gamma0.data()).lazyProduct(u0);
  Inputs(z_est, level1, db1_N, w, u1);
  z = z_est;
  z.noalias() += Gamma(D.gamma1.data()).lazyProduct(u1 - u0);
  for (int g = 0; g < N; ++g) next.brake[g].level = level1[g];
  if (all_couplers_)
    for (int g = 0; g < N; ++g)
      air_N[g] = AirBrakeForce_N(bp, mass_[g].braked_mass_kg, z(N - 1 + g), level1[g]);
}

template <int N>
StepOutcome GroupModel::IntegrateN(const GroupState& state, const NotchAction& action,
                                   const VecN& w, GroupState& next,
                                   std::vector<SubstepSample>* trace,
                                   PredictionTrace* prediction) const {
  using Z = Eigen::Matrix<double, 2 * N, 1>;
  next = state;
  const double t0 = state.time_s;
  const double t_end = t0 + dt_;
  IssueCommands<N>(state, action, next);
  // The dynamic brake ramps from the state's force towards its command (rate limit).
  const auto db_target = DynamicBrakeTargets(state, action);
  auto dynamic_brake = [&](double t_s, std::array<double, kMaxGroups>& db) {
    for (int g = 0; g < N; ++g) db[g] = DynamicBrakeAt_N(state, db_target, g, t_s - t0);
  };
  if (prediction) prediction->Start(this, state, action);

  StepOutcome out;
  out.min_speed_margin_mps = std::numeric_limits<double>::infinity();
  Z z;
  PackTo(next, z);
  std::array<double, kMaxGroups> air{};
  // At the step's start: the state's force, or F_max in "max" mode whatever the state
  // says (states built outside the model).
  std::array<double, kMaxGroups> db0{}, db1{};
  dynamic_brake(t0, db0);
  db1 = db0;
  Discretization scratch;
  double cur = t0;
  while (cur < t_end - 1e-9) {
    double seg_end = t_end;
    for (int g = 0; g < N; ++g) {
      auto& ch = next.brake[g];
      ch.activate_due(cur);
      seg_end = std::min(seg_end, ch.next_activation_s());
    }
    const double seg = seg_end - cur;
    const int pieces = std::max(1, static_cast<int>(std::ceil(seg / h_max_ - 1e-9)));
    const Discretization& D = DiscretizationFor(seg / pieces, scratch);
    for (int p = 0; p < pieces; ++p) {
      const double sub_t0 = cur + p * D.h_s;
      const double sub_t1 = cur + (p + 1) * D.h_s;
      if (controlled_db_) {
        dynamic_brake(sub_t0, db0);
        dynamic_brake(sub_t1, db1);
      }
      AdvanceSubstep<N>(D, w, db0, db1, z, next, air);
      std::array<double, kMaxGroups> f{};
      SubstepEnd<N>(z, air, db1, D.h_s, out, next, f);
      next.time_s = sub_t1;
      if (trace) {
        SubstepSample smp{next.time_s, next.distance_m, next.speed_mps, {}};
        for (int i = 0; i < N - 1; ++i) smp.coupler_N[i] = f[i];
        trace->push_back(smp);
      }
      if (prediction)
        prediction->Keep(D, &D == &scratch, sub_t0, sub_t1, z.data(), 2 * N, air, db0, db1);
    }
    cur = seg_end;
  }
  next.time_s = t_end;
  next.dynamic_brake_N = db1;
  if (prediction) prediction->next_ = next;
  return out;
}

template <int N>
StepOutcome GroupModel::VariantN(const PredictionTrace& trace, const NotchAction& action,
                                 GroupState& next) const {
  using Z = Eigen::Matrix<double, 2 * N, 1>;
  using U = Eigen::Matrix<double, N, 1>;
  using Phi = Eigen::Map<const Eigen::Matrix<double, 2 * N, 2 * N>>;
  using Gamma = Eigen::Map<const Eigen::Matrix<double, 2 * N, N>>;
  const GroupState& state = trace.start_;
  next = trace.next_;
  next.dynamic_brake_option = action.dynamic_brake_option;
  StepOutcome out;
  out.min_speed_margin_mps = std::numeric_limits<double>::infinity();
  // dz: this action's state minus the traced one. The inputs differ by the dynamic
  // brake only (u = −D + forces of the traced sub-step), so Δu = D_traced − D.
  Z dz = Z::Zero();
  Z z;
  U du0, du1;
  std::array<double, kMaxGroups> db1{};
  const auto target = DynamicBrakeTargets(state, action);
  for (int e = 0; e < trace.count_; ++e) {
    const auto& st = trace.substeps_[static_cast<size_t>(e)];
    const Discretization& D = *st.discretization;
    for (int g = 0; g < N; ++g) {
      du0(g) = st.db0_N[g] - DynamicBrakeAt_N(state, target, g, st.t0_s - state.time_s);
      db1[g] = DynamicBrakeAt_N(state, target, g, st.t1_s - state.time_s);
      du1(g) = st.db1_N[g] - db1[g];
    }
    Z dz_est;
    dz_est.noalias() = Phi(D.phi.data()).lazyProduct(dz);
    dz_est.noalias() += Gamma(D.gamma0.data()).lazyProduct(du0);
    dz = dz_est;
    dz.noalias() += Gamma(D.gamma1.data()).lazyProduct(du1 - du0);
    z = Eigen::Map<const Z>(st.z.data()) + dz;
    std::array<double, kMaxGroups> f{};
    SubstepEnd<N>(z, st.air_N, db1, D.h_s, out, next, f);
  }
  next.dynamic_brake_N = db1;
  return out;
}

}  // namespace hhadp
