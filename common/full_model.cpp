#include "common/full_model.h"

#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include <fmt/format.h>

#include "common/chain_solver.h"
#include "common/error.h"
#include "common/units.h"

namespace hhadp {
namespace {

constexpr double kActivationTolerance_s = 1e-9;  // as BrakeChannel::activate_due

// Exact mean of the developed level over the next tau_s with no activation inside
// (integral of the exponential law of brake_channel.h divided by tau).
double MeanLevel(const BrakeChannel& ch, double tau_s, double apply_tc_s, double release_tc_s) {
  if (ch.level == ch.target || tau_s <= 0.0) return ch.level;
  const double tc = ch.target > ch.level ? apply_tc_s : release_tc_s;
  return ch.target + (ch.level - ch.target) * (tc / tau_s) * -std::expm1(-tau_s / tc);
}

// Advances one channel from t0 to t1 through any activations inside, exactly;
// returns the mean level over [t0, t1] (exact sub-interval averaging).
double AdvanceChannelExact(BrakeChannel& ch, double t0_s, double t1_s, double apply_tc_s,
                           double release_tc_s) {
  double cur = t0_s;
  double integral = 0.0;
  for (;;) {
    const double next_activation = ch.next_activation_s();
    const double seg_end = std::min(t1_s, next_activation);
    if (seg_end > cur) {
      const double tau = seg_end - cur;
      integral += tau * MeanLevel(ch, tau, apply_tc_s, release_tc_s);
      ch.level = ch.level_after(tau, apply_tc_s, release_tc_s);
      cur = seg_end;
    }
    if (next_activation > t1_s + kActivationTolerance_s) break;
    ch.activate_due(next_activation);
  }
  return integral / (t1_s - t0_s);
}

// Level of a copy of `ch` advanced from t0 to t1 through any activations inside.
double LevelAt(BrakeChannel ch, double t0_s, double t1_s, double apply_tc_s, double release_tc_s) {
  double cur = t0_s;
  for (;;) {
    const double next_activation = ch.next_activation_s();
    const double seg_end = std::min(t1_s, next_activation);
    if (seg_end > cur) {
      ch.level = ch.level_after(seg_end - cur, apply_tc_s, release_tc_s);
      cur = seg_end;
    }
    if (next_activation > t1_s + kActivationTolerance_s) break;
    ch.activate_due(next_activation);
  }
  return ch.level;
}

// The chain's S is tridiagonal: in natural order (identity permutation, no fill-in)
// its Cholesky factor L is bidiagonal. Keeps 1/L_jj, L_{j,j−1}/L_jj and L_{j+1,j}/L_jj.
bool CopyBidiagonalFactor(const cholmod_factor* l, int n, std::vector<double>& diag_inv,
                          std::vector<double>& forward, std::vector<double>& backward) {
  const auto* lp = static_cast<const int*>(l->p);
  const auto* li = static_cast<const int*>(l->i);
  const auto* lx = static_cast<const double*>(l->x);
  const auto* perm = static_cast<const int*>(l->Perm);
  if (!l->is_ll || l->is_super) return false;
  for (int j = 0; j < n; ++j) {
    const int count = lp[j + 1] - lp[j];
    if (perm[j] != j || li[lp[j]] != j || count != (j + 1 < n ? 2 : 1)) return false;
    if (j + 1 < n && li[lp[j] + 1] != j + 1) return false;
  }
  diag_inv.resize(n);
  forward.assign(n, 0.0);
  backward.assign(n, 0.0);
  for (int j = 0; j < n; ++j) diag_inv[j] = 1.0 / lx[lp[j]];
  for (int j = 0; j + 1 < n; ++j) {
    const double below = lx[lp[j] + 1];  // L_{j+1,j}
    forward[j + 1] = below * diag_inv[j + 1];
    backward[j] = below * diag_inv[j];
  }
  return true;
}

}  // namespace

struct FullModel::Workspace {
  Workspace(int n, int channels)
      : head(n),
        head_pred(n),
        speed_pred(n),
        force(n),
        force_pred(n),
        brake_unit(n),
        brake_unit_pred(n),
        accel(n),
        rhs(n),
        coupler(n > 0 ? n - 1 : 0),
        level_mean(channels),
        head_pred2(n),
        speed_pred2(n),
        force_last(n),
        xr(n),
        xi(n),
        level_node1(channels),
        level_node2(channels) {}
  std::vector<double> head, head_pred, speed_pred;  // m, m, m/s
  std::vector<double> force, force_pred;            // non-brake external force, N
  std::vector<double> brake_unit, brake_unit_pred;  // air-brake force per unit level, N
  std::vector<double> accel, rhs, coupler, level_mean;
  // Gauss–Legendre: second node's predicted state, external force (brake included) at
  // the last node evaluated (the predictor's slope), complex stage solution, node levels.
  std::vector<double> head_pred2, speed_pred2, force_last, xr, xi;
  std::vector<double> level_node1, level_node2;
};

FullModel::FullModel(const Scenario& scenario, const FullModelOptions& options)
    : scenario_(scenario), track_(scenario.track) {
  const auto& tp = scenario_.train;
  groups_ = tp.groups();
  if (groups_ > kMaxGroups)
    throw InputError("train.locomotives: the full model supports at most 8 groups");
  HHADP_CHECK(options.within_group_coupler_factor > 0.0, "coupler factor must be > 0");
  scheme_ = options.scheme;
  vehicles_per_group_ = 1 + tp.wagons_per_group;
  controlled_db_ = tp.dynamic_brake == DynamicBrakeMode::kControlled;
  dt_s_ = scenario_.trip.decision_step_s;
  steps_ = std::max(1, static_cast<int>(std::ceil(dt_s_ / scenario_.sim.full_model_step_s - 1e-9)));
  h_s_ = dt_s_ / steps_;
  for (double kPa : scenario_.brake.notches_kPa)
    notch_coefficient_.push_back(scenario_.brake.service_coefficient(kPa));
  const auto& bp = scenario_.brake;
  apply_decay_ = std::exp(-h_s_ / bp.apply_time_constant_s);
  release_decay_ = std::exp(-h_s_ / bp.release_time_constant_s);
  apply_mean_ = (bp.apply_time_constant_s / h_s_) * (1.0 - apply_decay_);
  release_mean_ = (bp.release_time_constant_s / h_s_) * (1.0 - release_decay_);

  for (int j = 0; j < 2; ++j) {
    node_c_[j] = 0.5 + (j == 0 ? -1.0 : 1.0) * std::sqrt(3.0) / 6.0;
    apply_node_decay_[j] = std::exp(-node_c_[j] * h_s_ / bp.apply_time_constant_s);
    release_node_decay_[j] = std::exp(-node_c_[j] * h_s_ / bp.release_time_constant_s);
  }

  BuildVehicles();
  BuildCouplers(options);
  for (const auto& v : vehicle_) inv_mass_.push_back(1.0 / v.mass_kg);
  if (scheme_ == FullModelScheme::kGauss4)
    FactorizeGauss();
  else
    Factorize();

  // Stretches of constant grade and curvature for the fast span means.
  break_m_ = track_.profile_breaks_m();
  for (size_t k = 0; k + 1 < break_m_.size(); ++k) {
    const double a = break_m_[k], b = break_m_[k + 1];
    line_specific_N_per_kg_.push_back(kGravity_mps2 * 1e-3 *
                                      track_.mean_line_resistance_N_per_kN(a, b));
  }
}

// MODEL.md §2: group g = locomotive g then its wagons, 1 m gaps; rheostatic brake on
// locomotives; air brake on wagons (and locomotives if enabled), one channel each with
// delay = radio link (remote groups) + pipe distance from the locomotive's head to the
// vehicle's middle / propagation speed; ECP: every delay 0 (MODEL.md §3).
void FullModel::BuildVehicles() {
  const auto& tp = scenario_.train;
  const auto& bp = scenario_.brake;
  double offset_m = 0.0;
  for (int g = 0; g < groups_; ++g) {
    const double loco_head_m = offset_m;
    for (int j = 0; j < vehicles_per_group_; ++j) {
      const bool loco = j == 0;
      MassProperties m;
      m.mass_kg = loco ? tp.locomotive_mass_kg : tp.wagon_mass_kg;
      m.length_m = loco ? tp.locomotive_length_m : tp.wagon_length_m;
      m.rheostatic_N = loco ? tp.rheostatic_brake_max_N : 0.0;
      m.braked_mass_kg = (!loco || bp.locomotive_air_brake) ? m.mass_kg : 0.0;
      m.head_offset_m = offset_m;
      channel_of_.push_back(m.braked_mass_kg > 0.0 ? static_cast<int>(braked_vehicle_.size()) : -1);
      if (m.braked_mass_kg > 0.0) {
        const double pipe_m = offset_m + 0.5 * m.length_m - loco_head_m;
        braked_vehicle_.push_back(static_cast<int>(vehicle_.size()));
        delay_s_.push_back(bp.ecp ? 0.0
                                  : (g > 0 ? bp.radio_delay_s : 0.0) +
                                        pipe_m / bp.pipe_propagation_speed_mps);
      }
      vehicle_.push_back(m);
      group_of_.push_back(g);
      offset_m += m.length_m + tp.coupler_gap_m;
    }
  }
}

void FullModel::BuildCouplers(const FullModelOptions& options) {
  const auto& tp = scenario_.train;
  for (int i = 0; i + 1 < vehicles(); ++i) {
    const double factor =
        group_of(i) == group_of(i + 1) ? options.within_group_coupler_factor : 1.0;
    stiffness_.push_back(factor * tp.coupler_stiffness_N_per_m);
    damping_.push_back(factor * tp.coupler_damping_Ns_per_m);
  }
}

// S = M + h/2 D + h²/4 K (tridiagonal, SPD), factorized once by CHOLMOD (MODEL.md §4).
void FullModel::Factorize() {
  const int n = vehicles();
  std::vector<double> diag(n), off(n > 0 ? n - 1 : 0);
  for (int i = 0; i < n; ++i) diag[i] = vehicle(i).mass_kg;
  for (int c = 0; c < n - 1; ++c) {
    const double s = 0.5 * h_s_ * damping_[c] + 0.25 * h_s_ * h_s_ * stiffness_[c];
    diag[c] += s;
    diag[c + 1] += s;
    off[c] = -s;
  }
  cholmod_common cc;
  cholmod_start(&cc);
  cc.nmethods = 1;
  cc.method[0].ordering = CHOLMOD_NATURAL;  // tridiagonal: no fill-in in natural order
  cc.supernodal = CHOLMOD_SIMPLICIAL;
  cc.final_ll = 1;
  cholmod_sparse* a = cholmod_allocate_sparse(n, n, 2 * n - 1, 1, 1, -1, CHOLMOD_REAL, &cc);
  auto* ap = static_cast<int*>(a->p);
  auto* ai = static_cast<int*>(a->i);
  auto* ax = static_cast<double*>(a->x);
  int nz = 0;
  for (int j = 0; j < n; ++j) {  // lower triangle, column by column
    ap[j] = nz;
    ai[nz] = j;
    ax[nz++] = diag[j];
    if (j + 1 < n) {
      ai[nz] = j + 1;
      ax[nz++] = off[j];
    }
  }
  ap[n] = nz;
  cholmod_factor* l = cholmod_analyze(a, &cc);
  cholmod_factorize(a, l, &cc);
  const bool ok = cc.status == CHOLMOD_OK && static_cast<int>(l->minor) == n;
  if (ok) cholmod_change_factor(CHOLMOD_REAL, 1, 0, 1, 1, l, &cc);
  const bool bidiagonal = ok && CopyBidiagonalFactor(l, n, diag_inv_, forward_, backward_);
  cholmod_free_factor(&l, &cc);
  cholmod_free_sparse(&a, &cc);
  cholmod_finish(&cc);
  HHADP_CHECK(ok, "CHOLMOD could not factorize M + h/2 D + h²/4 K");
  HHADP_CHECK(bidiagonal, "CHOLMOD factor of the tridiagonal chain is not bidiagonal");
  // Verify the copied factor: residual of S x = b for a fixed right-hand side.
  std::vector<double> b(n), x(n);
  for (int i = 0; i < n; ++i) b[i] = x[i] = 1e6 * std::sin(0.7 * i + 0.3);
  Solve(x);
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    double r = diag[i] * x[i] - b[i];
    if (i > 0) r += off[i - 1] * x[i - 1];
    if (i + 1 < n) r += off[i] * x[i + 1];
    worst = std::max(worst, std::abs(r));
  }
  HHADP_CHECK(worst < 1e-6, fmt::format("factor residual {} N", worst));
}

// S x = b in place: L y = b, then Lᵀ x = y, one fused multiply-add per row and sweep.
void FullModel::Solve(std::vector<double>& b) const {
  const int n = vehicles();
  double y = 0.0;
  for (int j = 0; j < n; ++j) b[j] = y = b[j] * diag_inv_[j] - forward_[j] * y;
  double x = 0.0;
  for (int j = n - 1; j >= 0; --j) b[j] = x = b[j] * diag_inv_[j] - backward_[j] * x;
}

// 2-stage Gauss–Legendre (MODEL.md §4). Butcher matrix A = [[1/4, 1/4 − √3/6],
// [1/4 + √3/6, 1/4]], b = (1/2, 1/2). With A = T diag(λ, λ̄) T⁻¹, T = [x, x̄], the
// stage system (I − h A ⊗ J) K = R becomes (I − hλ J) X = w1 R1 + w2 R2 (first row of
// T⁻¹) and y_{n+1} = y_n + h Re((x1 + x2) X); x is scaled so that x1 + x2 = 1. For
// the chain, the velocity block of (I − hλ J) X = R is S X_v = M R_v − hλ Bᵀ k R_l,
// S = M + hλ D + (hλ)² K, complex symmetric tridiagonal (ChainSolver).
namespace {
void GaussConstants(double h, std::complex<double>& mu, std::complex<double> w[2],
                    std::complex<double>& omega) {
  using C = std::complex<double>;
  const double r3 = std::sqrt(3.0);
  const double a[2][2] = {{0.25, 0.25 - r3 / 6.0}, {0.25 + r3 / 6.0, 0.25}};
  const C lambda(0.25, r3 / 12.0);
  const C rho = (lambda - a[0][0]) / a[0][1];
  const C x1 = 1.0 / (1.0 + rho), x2 = rho * x1;
  const C det = x1 * std::conj(x2) - std::conj(x1) * x2;
  w[0] = std::conj(x2) / det;
  w[1] = -std::conj(x1) / det;
  omega = w[0] + w[1];
  // Checks: A x = λ x, T⁻¹ T = I, Re(w1 + w2) = 1 (constant input integrated exactly).
  const double e1 = std::abs(a[0][0] * x1 + a[0][1] * x2 - lambda * x1) +
                    std::abs(a[1][0] * x1 + a[1][1] * x2 - lambda * x2);
  const double e2 =
      std::abs(w[0] * x1 + w[1] * x2 - 1.0) + std::abs(w[0] * std::conj(x1) + w[1] * std::conj(x2));
  HHADP_CHECK(e1 < 1e-14 && e2 < 1e-14 && std::abs(omega.real() - 1.0) < 1e-14,
              "Gauss–Legendre eigen-decomposition of the Butcher matrix");
  mu = h * lambda;
}
}  // namespace

void FullModel::FactorizeGauss() {
  using C = std::complex<double>;
  C mu, w[2], omega;
  GaussConstants(h_s_, mu, w, omega);
  mu_re_ = mu.real();
  mu_im_ = mu.imag();
  for (int j = 0; j < 2; ++j) {
    w_re_[j] = w[j].real();
    w_im_[j] = w[j].imag();
  }
  omega_re_ = omega.real();
  omega_im_ = omega.imag();
  std::vector<double> mass_kg;
  for (const auto& v : vehicle_) mass_kg.push_back(v.mass_kg);
  stage_ = ChainSolver(mu, mass_kg, damping_, stiffness_);
}

void FullModel::SolveStageMatrix(std::vector<std::complex<double>>& x) const {
  HHADP_CHECK(scheme_ == FullModelScheme::kGauss4 && static_cast<int>(x.size()) == vehicles(),
              "SolveStageMatrix: default scheme, one entry per vehicle");
  std::vector<double> xr(x.size()), xi(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    xr[i] = x[i].real();
    xi[i] = x[i].imag();
  }
  stage_.Solve(xr.data(), xi.data());
  for (size_t i = 0; i < x.size(); ++i) x[i] = {xr[i], xi[i]};
}

double FullModel::total_mass_kg() const {
  double m = 0.0;
  for (const auto& v : vehicle_) m += v.mass_kg;
  return m;
}

double FullModel::train_length_m() const {
  return vehicle_.back().head_offset_m + vehicle_.back().length_m;
}

void FullModel::Heads(const FullState& s, std::vector<double>& head_m) const {
  const double lead_head = train_length_m() + s.distance_m;
  double stretch = 0.0;
  for (int i = 0; i < vehicles(); ++i) {
    if (i > 0) stretch += s.elongation_m[i - 1];
    head_m[i] = lead_head - vehicle_[i].head_offset_m - stretch;
  }
}

void FullModel::Span(const FullState& s, int i, double& tail_m, double& head_m) const {
  double stretch = 0.0;
  for (int c = 0; c < i; ++c) stretch += s.elongation_m[c];
  head_m = train_length_m() + s.distance_m - vehicle(i).head_offset_m - stretch;
  tail_m = head_m - vehicle(i).length_m;
}

// Line force of vehicle i (LineForce_N, MODEL.md §3). A span inside one stretch of
// constant grade and curvature takes that stretch's value; one that straddles a
// break, or lies off the tables, takes the exact span mean. `stretch` walks down the
// track as the vehicles are visited head to tail.
// Inlined into EvaluateForces: it runs once per vehicle and force evaluation.
[[gnu::always_inline]] inline double FullModel::LineForceFast_N(int i, double tail_m, double head_m,
                                                                size_t& stretch) const {
  while (stretch > 0 && head_m < break_m_[stretch]) --stretch;
  const double mass = vehicle_[i].mass_kg;
  if (stretch + 1 < break_m_.size() && tail_m >= break_m_[stretch] &&
      head_m < break_m_[stretch + 1])
    return mass * line_specific_N_per_kg_[stretch];
  return LineForce_N(track_, mass, tail_m, head_m);
}

// Lowest speed limit over a vehicle's span (Track::min_speed_limit_mps), with the same
// head-to-tail walk over the speed-limit table.
double FullModel::MinLimitFast_mps(double tail_m, double head_m, size_t& section) const {
  const auto& table = track_.tables().speed_limit_mps;
  while (section > 0 && head_m < table[section].from_m) --section;
  const auto& s = table[section];
  if (tail_m >= s.from_m && head_m < s.to_m) return s.value;
  return track_.min_speed_limit_mps(tail_m, head_m);
}

// The limit of a speed-limit section holding the whole train, or NaN.
double FullModel::UniformSpeedLimit_mps(const std::vector<double>& head_m) const {
  const double tail_m = head_m.back() - vehicle_.back().length_m;
  for (const auto& section : track_.tables().speed_limit_mps)
    if (section.from_m <= tail_m && head_m.front() < section.to_m) return section.value;
  return std::numeric_limits<double>::quiet_NaN();
}

void FullModel::EvaluateForces(const std::vector<double>& head_m,
                               const std::vector<double>& speed_mps, const VecN& w,
                               const std::array<double, kMaxGroups>& db_N,
                               std::vector<double>& force_N,
                               std::vector<double>& brake_per_level_N) const {
  const auto& tp = scenario_.train;
  const auto& bp = scenario_.brake;
  size_t stretch = break_m_.size() >= 2 ? break_m_.size() - 2 : 0;
  for (int i = 0; i < vehicles(); ++i) {
    const auto& m = vehicle_[i];
    const double v = speed_mps[i];
    const double db = m.rheostatic_N > 0.0 ? db_N[group_of_[i]] : 0.0;  // locomotives only
    force_N[i] = -db - DavisForce_N(tp, m.mass_kg, v) -
                 LineForceFast_N(i, head_m[i] - m.length_m, head_m[i], stretch) +
                 m.mass_kg * w(group_of_[i]);
    brake_per_level_N[i] =
        m.braked_mass_kg > 0.0 ? AirBrakeForce_N(bp, m.braked_mass_kg, v, 1.0) : 0.0;
  }
}

FullState FullModel::InitialState() const {
  const int n = vehicles();
  FullState s;
  s.speed_mps.assign(n, kmh_to_mps(scenario_.trip.initial_speed_kmh));
  s.elongation_m.assign(n - 1, 0.0);
  s.brake.assign(brake_channels(), BrakeChannel{});
  // The train arrives with its dynamic brake at the envelope (the paper's holding).
  for (int g = 0; g < groups_; ++g)
    s.dynamic_brake_N[g] = controlled_db_ ? scenario_.train.dynamic_brake_envelope_N(s.speed_mps[0])
                                          : scenario_.train.rheostatic_brake_max_N;
  if (scenario_.sim.initial_equilibrium && n > 1) {
    // Quasi-static: every vehicle at the train's acceleration; coupler c carries
    // Σ_{j≤c} (F_j − m_j a) (brakes released at t = 0).
    Workspace ws(n, brake_channels());
    Heads(s, ws.head);
    EvaluateForces(ws.head, s.speed_mps, VecN::Zero(groups_), s.dynamic_brake_N, ws.force,
                   ws.brake_unit);
    double total_force = 0.0;
    for (double f : ws.force) total_force += f;
    const double a = total_force / total_mass_kg();
    double f = 0.0;
    for (int c = 0; c < n - 1; ++c) {
      f += ws.force[c] - vehicle(c).mass_kg * a;
      s.elongation_m[c] = f / stiffness_[c];
    }
  }
  return s;
}

double FullModel::CouplerForce_N(const FullState& s, int i) const {
  return stiffness_[i] * s.elongation_m[i] + damping_[i] * (s.speed_mps[i] - s.speed_mps[i + 1]);
}

std::vector<double> FullModel::CouplerForces_N(const FullState& s) const {
  std::vector<double> f(couplers());
  for (int i = 0; i < couplers(); ++i) f[i] = CouplerForce_N(s, i);
  return f;
}

// Coupler forces and accelerations a = (F − c ℓ + f_{i−1} − f_i)/m at the current
// state, with ws.force / ws.brake_unit evaluated there (Eq 1): the predictor's slope.
void FullModel::Accelerations(const FullState& s, Workspace& ws) const {
  const int n = vehicles();
  for (int c = 0; c < n - 1; ++c) ws.coupler[c] = CouplerForce_N(s, c);
  for (int i = 0; i < n; ++i) {
    double f = ws.force[i];
    const int ch = channel_of_[i];
    if (ch >= 0) f -= ws.brake_unit[i] * s.brake[ch].level;
    if (i > 0) f += ws.coupler[i - 1];
    if (i + 1 < n) f -= ws.coupler[i];
    ws.accel[i] = f / vehicle_[i].mass_kg;
  }
}

// Brake levels from s.time_s to t_end_s by the exact law; ws.level_mean receives the
// exact mean of each channel's level over the step.
void FullModel::AdvanceBrakes(FullState& s, double t_end_s, Workspace& ws) const {
  const auto& bp = scenario_.brake;
  for (int c = 0; c < brake_channels(); ++c) {
    BrakeChannel& ch = s.brake[c];
    if (ch.pending_count > 0 &&
        ch.pending[0].activation_time_s <= t_end_s + kActivationTolerance_s) {
      ws.level_mean[c] = AdvanceChannelExact(ch, s.time_s, t_end_s, bp.apply_time_constant_s,
                                             bp.release_time_constant_s);
    } else if (ch.level == ch.target) {
      ws.level_mean[c] = ch.level;
    } else {
      const bool rising = ch.target > ch.level;
      const double gap = ch.level - ch.target;
      ws.level_mean[c] = ch.target + gap * (rising ? apply_mean_ : release_mean_);
      ch.level = ch.target + gap * (rising ? apply_decay_ : release_decay_);
    }
  }
}

// One trapezoidal (Newmark average-acceleration) step of h, MODEL.md §4:
//   S Δv = h [F̄ + f*_{i−1} − f*_i],  f*_c = k_c (l_c + h/2 Δv_c) + d_c Δv_c,
// with F̄ the trapezoid of the external forces (brake: exact mean level).
void FullModel::InternalStep(FullState& s, const VecN& w,
                             const std::array<double, kMaxGroups>& db_N, Workspace& ws) const {
  const int n = vehicles();
  const double h = h_s_;
  const double t_end = s.time_s + h;
  AdvanceBrakes(s, t_end, ws);
  for (int i = 0; i < n; ++i) {  // second-order predictor of the end state
    ws.speed_pred[i] = s.speed_mps[i] + h * ws.accel[i];
    ws.head_pred[i] = ws.head[i] + h * s.speed_mps[i] + 0.5 * h * h * ws.accel[i];
  }
  EvaluateForces(ws.head_pred, ws.speed_pred, w, db_N, ws.force_pred, ws.brake_unit_pred);
  double ahead = 0.0;  // f* of the coupler in front of vehicle i
  for (int i = 0; i < n; ++i) {
    double f_mean = 0.5 * (ws.force[i] + ws.force_pred[i]);
    const int ch = channel_of_[i];
    if (ch >= 0) f_mean -= 0.5 * (ws.brake_unit[i] + ws.brake_unit_pred[i]) * ws.level_mean[ch];
    double behind = 0.0;
    if (i + 1 < n) {
      const double dv = s.speed_mps[i] - s.speed_mps[i + 1];
      behind = stiffness_[i] * (s.elongation_m[i] + 0.5 * h * dv) + damping_[i] * dv;
    }
    ws.rhs[i] = h * (f_mean + ahead - behind);
    ahead = behind;
  }
  Solve(ws.rhs);  // ws.rhs = Δv
  for (int c = 0; c < n - 1; ++c)
    s.elongation_m[c] +=
        h * (s.speed_mps[c] - s.speed_mps[c + 1]) + 0.5 * h * (ws.rhs[c] - ws.rhs[c + 1]);
  s.distance_m += h * s.speed_mps[0] + 0.5 * h * ws.rhs[0];
  for (int i = 0; i < n; ++i) s.speed_mps[i] += ws.rhs[i];
  s.time_s = t_end;
  std::swap(ws.force, ws.force_pred);
  std::swap(ws.brake_unit, ws.brake_unit_pred);
  Heads(s, ws.head);
  Accelerations(s, ws);
}

void FullModel::CouplerForcesInto(const FullState& s, Workspace& ws) const {
  for (int c = 0; c + 1 < vehicles(); ++c) ws.coupler[c] = CouplerForce_N(s, c);
}

// Exact brake levels at the two Gauss nodes of the step starting at s.time_s, and
// every channel advanced to the step's end (the exact law of brake_channel.h).
void FullModel::AdvanceBrakesWithNodes(FullState& s, Workspace& ws) const {
  const auto& bp = scenario_.brake;
  const double t0 = s.time_s, t_end = t0 + h_s_;
  const double node1[2] = {release_node_decay_[0], apply_node_decay_[0]};
  const double node2[2] = {release_node_decay_[1], apply_node_decay_[1]};
  const double end[2] = {release_decay_, apply_decay_};
  for (int c = 0; c < brake_channels(); ++c) {
    BrakeChannel& ch = s.brake[c];
    if (ch.pending_count > 0 && ch.pending[0].activation_time_s <= t_end + kActivationTolerance_s) {
      const double tc_apply = bp.apply_time_constant_s, tc_release = bp.release_time_constant_s;
      ws.level_node1[c] = LevelAt(ch, t0, t0 + node_c_[0] * h_s_, tc_apply, tc_release);
      ws.level_node2[c] = LevelAt(ch, t0, t0 + node_c_[1] * h_s_, tc_apply, tc_release);
      AdvanceChannelExact(ch, t0, t_end, tc_apply, tc_release);
    } else if (ch.level == ch.target) {
      ws.level_node1[c] = ws.level_node2[c] = ch.level;
    } else {
      const int rising = ch.target > ch.level ? 1 : 0;
      const double gap = ch.level - ch.target;
      ws.level_node1[c] = ch.target + gap * node1[rising];
      ws.level_node2[c] = ch.target + gap * node2[rising];
      ch.level = ch.target + gap * end[rising];
    }
  }
}

// One 2-stage Gauss–Legendre step of h (see FactorizeGauss). With a_j the stage
// accelerations from the node forces F_j and the start-of-step coupler forces, the
// transformed stage right-hand side is, per vehicle,
//   b_i = w1 F1_i + w2 F2_i + ω (φ_{i−1} − φ_i),  φ_c = f_c + hλ k_c (v_c − v_{c+1}),
// S X = b, and v += h Re X, l_c += h Re(ω Δv_c + hλ (X_c − X_{c+1})).
void FullModel::InternalStepGauss(FullState& s, const VecN& w,
                                  const std::array<double, kMaxGroups>& db_N, Workspace& ws) const {
  const int n = vehicles();
  const double h = h_s_;
  const double t_end = s.time_s + h;
  AdvanceBrakesWithNodes(s, ws);
  // The non-brake forces and the brake force per unit level change slowly within a
  // step (speed-dependent resistance and friction, line forces): one evaluation at the
  // second-order predicted mid-step state serves both nodes; the brake levels, which
  // carry the fast time dependence, are exact at each node.
  const double half = 0.5 * h;
  for (int i = 0; i < n; ++i) {
    double f = ws.force_last[i];
    if (i > 0) f += ws.coupler[i - 1];
    if (i + 1 < n) f -= ws.coupler[i];
    const double a = f * inv_mass_[i];
    const double v = s.speed_mps[i];
    ws.speed_pred[i] = v + half * a;
    ws.head_pred[i] = ws.head[i] + half * v + 0.5 * half * half * a;
  }
  EvaluateForces(ws.head_pred, ws.speed_pred, w, db_N, ws.force, ws.brake_unit);
  double prev_re = 0.0, prev_im = 0.0;  // ω φ of the coupler in front of vehicle i
  for (int i = 0; i < n; ++i) {
    double f1 = ws.force[i], f2 = ws.force[i];
    const int ch = channel_of_[i];
    if (ch >= 0) {
      f1 -= ws.brake_unit[i] * ws.level_node1[ch];
      f2 -= ws.brake_unit[i] * ws.level_node2[ch];
    }
    double op_re = 0.0, op_im = 0.0;
    if (i + 1 < n) {
      const double g = stiffness_[i] * (s.speed_mps[i] - s.speed_mps[i + 1]);
      const double phi_re = ws.coupler[i] + mu_re_ * g, phi_im = mu_im_ * g;
      op_re = omega_re_ * phi_re - omega_im_ * phi_im;
      op_im = omega_re_ * phi_im + omega_im_ * phi_re;
    }
    ws.xr[i] = w_re_[0] * f1 + w_re_[1] * f2 + prev_re - op_re;
    ws.xi[i] = w_im_[0] * f1 + w_im_[1] * f2 + prev_im - op_im;
    prev_re = op_re;
    prev_im = op_im;
    ws.force_last[i] = f2;
  }
  stage_.Solve(ws.xr.data(), ws.xi.data());
  // Update, with the heads (as Heads) and coupler forces (as CouplerForce_N) of the new
  // state in the same sweep.
  const double* xr = ws.xr.data();
  const double* xi = ws.xi.data();
  double v_front_old = s.speed_mps[0];
  double v_front = v_front_old + h * xr[0];
  s.distance_m += h * (omega_re_ * v_front_old + mu_re_ * xr[0] - mu_im_ * xi[0]);
  s.speed_mps[0] = v_front;
  const double lead_head = train_length_m() + s.distance_m;
  ws.head[0] = lead_head - vehicle_[0].head_offset_m;
  double stretch = 0.0;
  for (int i = 1; i < n; ++i) {
    const int c = i - 1;
    const double v_old = s.speed_mps[i];
    const double v_new = v_old + h * xr[i];
    const double l = s.elongation_m[c] + h * (omega_re_ * (v_front_old - v_old) +
                                              mu_re_ * (xr[c] - xr[i]) - mu_im_ * (xi[c] - xi[i]));
    s.elongation_m[c] = l;
    s.speed_mps[i] = v_new;
    ws.coupler[c] = stiffness_[c] * l + damping_[c] * (v_front - v_new);
    stretch += l;
    ws.head[i] = lead_head - vehicle_[i].head_offset_m - stretch;
    v_front_old = v_old;
    v_front = v_new;
  }
  s.time_s = t_end;
}

// Cost, peak force, speed margins at an internal step end (MODEL.md §6).
void FullModel::Measure(const FullState& s, Workspace& ws, StepOutcome& out,
                        std::vector<FullSubstepSample>* trace) const {
  const int n = vehicles();
  double sum = 0.0, peak = 0.0;
  int peak_at = 0;
  for (int c = 0; c < n - 1; ++c) {
    const double f = ws.coupler[c];
    sum += f * f;
    if (std::abs(f) > peak) {
      peak = std::abs(f);
      peak_at = c;
    }
  }
  if (n > 1) out.cost_N2 += sum / (n - 1);
  out.peak_coupler_force_N = std::max(out.peak_coupler_force_N, peak);
  double margin = std::numeric_limits<double>::infinity();
  double fastest = 0.0;
  for (int i = 0; i < n; ++i) fastest = std::max(fastest, s.speed_mps[i]);
  out.max_speed_mps = std::max(out.max_speed_mps, fastest);
  const double uniform_limit = UniformSpeedLimit_mps(ws.head);
  if (!std::isnan(uniform_limit)) {
    margin = uniform_limit - fastest;
  } else {
    const auto& limits = track_.tables().speed_limit_mps;
    size_t section = limits.size() - 1;
    for (int i = 0; i < n; ++i) {
      const double limit = MinLimitFast_mps(ws.head[i] - vehicle_[i].length_m, ws.head[i], section);
      margin = std::min(margin, limit - s.speed_mps[i]);
    }
  }
  for (int i = 0; i < n; ++i)
    if (s.speed_mps[i] <= 0.0) out.stalled = true;
  out.min_speed_margin_mps = std::min(out.min_speed_margin_mps, margin);
  if (!trace) return;
  FullSubstepSample smp{};
  smp.time_s = s.time_s;
  smp.distance_m = s.distance_m;
  smp.group_speed_mps = GroupSpeeds(s);
  for (int g = 0; g + 1 < groups_; ++g)
    smp.inter_group_coupler_N[g] = ws.coupler[inter_group_coupler(g)];
  smp.peak_coupler_force_N = peak;
  smp.peak_coupler = peak_at;
  smp.min_speed_margin_mps = margin;
  trace->push_back(smp);
}

StepOutcome FullModel::Step(const FullState& state, const NotchAction& action, const VecN& w,
                            FullState& next, std::vector<FullSubstepSample>* trace) const {
  HHADP_CHECK(static_cast<int>(state.speed_mps.size()) == vehicles() &&
                  static_cast<int>(state.brake.size()) == brake_channels(),
              "state does not belong to this model");
  next = state;
  const double t0 = state.time_s;
  // Commands at the step start; each channel waits its own delay (MODEL.md §3, Eq 12).
  for (int c = 0; c < brake_channels(); ++c) {
    const int g = group_of_[braked_vehicle_[c]];
    const std::uint8_t notch = action.notch[g];
    if (notch != state.commanded_notch[g])
      next.brake[c].command(t0, delay_s_[c], notch_coefficient_[notch]);
    next.brake[c].activate_due(t0);
  }
  for (int g = 0; g < groups_; ++g) next.commanded_notch[g] = action.notch[g];
  next.dynamic_brake_option = controlled_db_ ? action.dynamic_brake_option : 0;
  // The dynamic brake of each locomotive `tau_s` into the step (MODEL.md §9).
  std::array<double, kMaxGroups> db{};
  auto dynamic_brake = [&](double tau_s) {
    for (int g = 0; g < groups_; ++g)
      db[g] = controlled_db_ ? DynamicBrakeRamp_N(scenario_.train, state.dynamic_brake_N[g],
                                                  action.dynamic_brake_N[g],
                                                  state.speed_mps[locomotive_index(g)], tau_s)
                             : scenario_.train.rheostatic_brake_max_N;
  };
  dynamic_brake(0.0);

  Workspace ws(vehicles(), brake_channels());
  Heads(next, ws.head);
  EvaluateForces(ws.head, next.speed_mps, w, db, ws.force, ws.brake_unit);
  const bool gauss = scheme_ == FullModelScheme::kGauss4;
  if (gauss) {
    CouplerForcesInto(next, ws);
    for (int i = 0; i < vehicles(); ++i) {
      const int ch = channel_of_[i];
      ws.force_last[i] = ws.force[i] - (ch >= 0 ? ws.brake_unit[i] * next.brake[ch].level : 0.0);
    }
  } else {
    Accelerations(next, ws);
  }
  StepOutcome out;
  out.min_speed_margin_mps = std::numeric_limits<double>::infinity();
  for (int k = 0; k < steps_; ++k) {
    if (controlled_db_) dynamic_brake((k + (gauss ? 0.5 : 1.0)) * h_s_);
    if (gauss)
      InternalStepGauss(next, w, db, ws);
    else
      InternalStep(next, w, db, ws);
    next.time_s = t0 + (k + 1) * h_s_;  // no drift of the epoch grid
    Measure(next, ws, out, trace);
  }
  out.cost_N2 /= steps_;
  dynamic_brake(dt_s_);
  next.dynamic_brake_N = db;
  return out;
}

std::array<double, kMaxGroups> FullModel::GroupSpeeds(const FullState& s) const {
  std::array<double, kMaxGroups> speed{};
  for (int g = 0; g < groups_; ++g) {
    double momentum = 0.0, mass = 0.0;
    for (int i = locomotive_index(g); i < locomotive_index(g) + vehicles_per_group_; ++i) {
      momentum += vehicle_[i].mass_kg * s.speed_mps[i];
      mass += vehicle_[i].mass_kg;
    }
    speed[g] = momentum / mass;
  }
  return speed;
}

GroupState FullModel::GroupView(const FullState& s) const {
  GroupState view;
  view.time_s = s.time_s;
  view.distance_m = s.distance_m;
  view.speed_mps = GroupSpeeds(s);
  // The group model's coupler g: the one behind group g, or with the equivalent
  // coupling the stretch between the two group centres (the couplers in series).
  const bool equivalent = scenario_.train.group_coupling == GroupCoupling::kEquivalent;
  for (int g = 0; g + 1 < groups_; ++g) {
    if (!equivalent) {
      view.elongation_m[g] = s.elongation_m[inter_group_coupler(g)];
      continue;
    }
    const int from = locomotive_index(g) + vehicles_per_group_ / 2;
    double stretch = 0.0;
    for (int c = from; c < from + vehicles_per_group_; ++c) stretch += s.elongation_m[c];
    view.elongation_m[g] = stretch;
  }
  view.commanded_notch = s.commanded_notch;
  view.dynamic_brake_N = s.dynamic_brake_N;
  view.dynamic_brake_option = s.dynamic_brake_option;
  std::array<double, kMaxGroups> braked{}, level{}, target{};
  std::array<int, kMaxGroups> first{};
  first.fill(-1);
  for (int c = 0; c < brake_channels(); ++c) {
    const int g = group_of_[braked_vehicle_[c]];
    const double m = vehicle_[braked_vehicle_[c]].braked_mass_kg;
    braked[g] += m;
    level[g] += m * s.brake[c].level;
    target[g] += m * s.brake[c].target;
    if (first[g] < 0) first[g] = c;
  }
  for (int g = 0; g < groups_; ++g) {
    if (first[g] < 0) continue;
    // The nearest channel to the locomotive activates first: what is pending there is
    // pending on every vehicle of the group.
    view.brake[g] = s.brake[first[g]];
    view.brake[g].level = level[g] / braked[g];
    view.brake[g].target = target[g] / braked[g];
  }
  return view;
}

}  // namespace hhadp
