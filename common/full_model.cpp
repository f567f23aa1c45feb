#include "common/full_model.h"

#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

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
        level_mean(channels) {}
  std::vector<double> head, head_pred, speed_pred;  // m, m, m/s
  std::vector<double> force, force_pred;            // non-brake external force, N
  std::vector<double> brake_unit, brake_unit_pred;  // air-brake force per unit level, N
  std::vector<double> accel, rhs, coupler, level_mean;
};

FullModel::FullModel(const Scenario& scenario, const FullModelOptions& options)
    : scenario_(scenario), track_(scenario.track) {
  const auto& tp = scenario_.train;
  groups_ = tp.groups();
  if (groups_ > kMaxGroups)
    throw InputError("train.locomotives: the full model supports at most 8 groups");
  HHADP_CHECK(options.within_group_coupler_factor > 0.0, "coupler factor must be > 0");
  vehicles_per_group_ = 1 + tp.wagons_per_group;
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

  BuildVehicles();
  BuildCouplers(options);
  Factorize();

  // Stretches of constant grade and curvature for the fast span means.
  break_m_ = track_.profile_breaks_m();
  for (size_t k = 0; k + 1 < break_m_.size(); ++k) {
    const double a = break_m_[k], b = break_m_[k + 1];
    line_specific_N_per_kg_.push_back(
        kGravity_mps2 * 1e-3 *
        (track_.mean_grade_permille(a, b) + track_.mean_curve_resistance_N_per_kN(a, b)));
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
double FullModel::LineForceFast_N(int i, double tail_m, double head_m, size_t& stretch) const {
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
                               std::vector<double>& force_N,
                               std::vector<double>& brake_per_level_N) const {
  const auto& tp = scenario_.train;
  const auto& bp = scenario_.brake;
  size_t stretch = break_m_.size() >= 2 ? break_m_.size() - 2 : 0;
  for (int i = 0; i < vehicles(); ++i) {
    const auto& m = vehicle_[i];
    const double v = speed_mps[i];
    force_N[i] = -m.rheostatic_N - DavisForce_N(tp, m.mass_kg, v) -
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
  if (scenario_.sim.initial_equilibrium && n > 1) {
    // Quasi-static: every vehicle at the train's acceleration; coupler c carries
    // Σ_{j≤c} (F_j − m_j a) (brakes released at t = 0).
    Workspace ws(n, brake_channels());
    Heads(s, ws.head);
    EvaluateForces(ws.head, s.speed_mps, VecN::Zero(groups_), ws.force, ws.brake_unit);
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
void FullModel::InternalStep(FullState& s, const VecN& w, Workspace& ws) const {
  const int n = vehicles();
  const double h = h_s_;
  const double t_end = s.time_s + h;
  AdvanceBrakes(s, t_end, ws);
  for (int i = 0; i < n; ++i) {  // second-order predictor of the end state
    ws.speed_pred[i] = s.speed_mps[i] + h * ws.accel[i];
    ws.head_pred[i] = ws.head[i] + h * s.speed_mps[i] + 0.5 * h * h * ws.accel[i];
  }
  EvaluateForces(ws.head_pred, ws.speed_pred, w, ws.force_pred, ws.brake_unit_pred);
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

  Workspace ws(vehicles(), brake_channels());
  Heads(next, ws.head);
  EvaluateForces(ws.head, next.speed_mps, w, ws.force, ws.brake_unit);
  Accelerations(next, ws);
  StepOutcome out;
  out.min_speed_margin_mps = std::numeric_limits<double>::infinity();
  for (int k = 0; k < steps_; ++k) {
    InternalStep(next, w, ws);
    next.time_s = t0 + (k + 1) * h_s_;  // no drift of the epoch grid
    Measure(next, ws, out, trace);
  }
  out.cost_N2 /= steps_;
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
  for (int g = 0; g + 1 < groups_; ++g)
    view.elongation_m[g] = s.elongation_m[inter_group_coupler(g)];
  view.commanded_notch = s.commanded_notch;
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
