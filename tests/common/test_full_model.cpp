// Unit tests of the 220-vehicle model (MODEL.md §2–§4): layout, exact brake timing,
// quasi-static coupler forces, the integrators' linear part against the exact modal
// solution, GroupView, purity (random play: test_random_play.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <iostream>
#include <thread>

#include <Eigen/Dense>

#include "common/brake_rules.h"
#include "common/full_model.h"
#include "common/random.h"
#include "common/units.h"

namespace hhadp {
namespace {

Scenario Case(const char* name) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name);
}

NotchAction All(std::uint8_t notch) {
  NotchAction a;
  a.notch.fill(notch);
  return a;
}

// Runs `steps` decision steps with one action and no disturbance.
FullState RunSteps(const FullModel& m, FullState s, const NotchAction& a, int steps) {
  FullState next;
  for (int k = 0; k < steps; ++k) {
    m.Step(s, a, VecN::Zero(m.groups()), next);
    s = next;
  }
  return s;
}

// Quasi-static coupler forces of a chain whose vehicles differ only by `extra_N`
// (force beyond the part proportional to mass): f_c = Σ_{j≤c} e_j − (Σ_{j≤c} m_j) Σe / M.
std::vector<double> QuasiStatic(const FullModel& m, const std::vector<double>& extra_N) {
  double total_extra = 0.0;
  for (double e : extra_N) total_extra += e;
  std::vector<double> f;
  double sum_e = 0.0, sum_m = 0.0;
  for (int c = 0; c < m.couplers(); ++c) {
    sum_e += extra_N[c];
    sum_m += m.vehicle(c).mass_kg;
    f.push_back(sum_e - sum_m * total_extra / m.total_mass_kg());
  }
  return f;
}

TEST(FullModel, LayoutMatchesModelSection2) {
  const FullModel m(Case("case1.toml"));
  EXPECT_EQ(m.vehicles(), 220);
  EXPECT_EQ(m.couplers(), 219);
  EXPECT_EQ(m.brake_channels(), 216);  // locomotive air brake bailed off
  EXPECT_NEAR(m.total_mass_kg(), 22336e3, 1e-6);
  EXPECT_NEAR(m.train_length_m(), 2891.0, 1e-9);
  for (int g = 0; g < 4; ++g) {
    const int loco = m.locomotive_index(g);
    EXPECT_EQ(loco, 55 * g);
    EXPECT_EQ(m.vehicle(loco).mass_kg, 184e3);
    EXPECT_EQ(m.vehicle(loco).rheostatic_N, 323e3);
    EXPECT_EQ(m.vehicle(loco + 1).rheostatic_N, 0.0);
    EXPECT_EQ(m.group_of(loco + 54), g);
  }
  EXPECT_EQ(m.inter_group_coupler(0), 54);
  EXPECT_EQ(m.inter_group_coupler(2), 164);
  EXPECT_NEAR(m.vehicle(219).head_offset_m, 2891.0 - 12.0, 1e-9);
  EXPECT_NEAR(m.step_s() * m.steps_per_decision(), 2.0, 1e-12);
  EXPECT_LE(m.step_s(), 0.05 + 1e-12);
}

TEST(FullModel, DelaysFollowPipeDistanceAndRadio) {
  Scenario sc = Case("case1.toml");
  const FullModel m(sc);
  // First wagon: head at 21 m behind the locomotive's head, middle at 27 m.
  EXPECT_NEAR(m.brake_delay_s(0), 27.0 / 250.0, 1e-12);
  EXPECT_NEAR(m.brake_delay_s(53), (21.0 + 53 * 13.0 + 6.0) / 250.0, 1e-12);
  EXPECT_NEAR(m.brake_delay_s(54), 1.5 + 27.0 / 250.0, 1e-12);  // group 1: radio link
  for (int c = 1; c < 54; ++c) EXPECT_GT(m.brake_delay_s(c), m.brake_delay_s(c - 1));
  sc.brake.ecp = true;
  const FullModel ecp(sc);
  for (int c = 0; c < ecp.brake_channels(); ++c) EXPECT_EQ(ecp.brake_delay_s(c), 0.0);
}

TEST(FullModel, BrakeLevelsFollowTheExactDelayAndLagLaw) {
  const FullModel m(Case("case1.toml"));
  const double beta = m.notch_coefficient(1);
  FullState s = m.InitialState();
  for (int k = 1; k <= 3; ++k) {
    s = RunSteps(m, s, All(1), 1);
    const double t = 2.0 * k;
    for (int c = 0; c < m.brake_channels(); ++c) {
      const double since = t - m.brake_delay_s(c);
      const double expected = since > 0 ? beta * (1.0 - std::exp(-since / 6.0)) : 0.0;
      ASSERT_NEAR(s.brake[c].level, expected, 1e-12) << "channel " << c << " t " << t;
    }
  }
}

TEST(FullModel, InitialStateUnstressedOrInEquilibrium) {
  Scenario sc = Case("case1.toml");
  const FullModel plain(sc);
  const FullState s0 = plain.InitialState();
  for (double v : s0.speed_mps) EXPECT_NEAR(v, kmh_to_mps(60.0), 1e-12);
  for (double l : s0.elongation_m) EXPECT_EQ(l, 0.0);

  sc.sim.initial_equilibrium = true;
  const FullModel eq(sc);
  std::vector<double> extra(eq.vehicles(), 0.0);
  for (int g = 0; g < 4; ++g) extra[eq.locomotive_index(g)] = -323e3;
  const std::vector<double> expected = QuasiStatic(eq, extra);
  const FullState e0 = eq.InitialState();
  for (int c = 0; c < eq.couplers(); ++c)
    EXPECT_NEAR(eq.CouplerForce_N(e0, c), expected[c], 1e-3) << "coupler " << c;
  // Behind the lead locomotive the wagons push it: −323 kN + 184 t · 4 · 323 kN / 22,336 t.
  EXPECT_NEAR(expected[0], -323e3 + 184e3 * 4 * 323e3 / 22336e3, 1e-6);
}

// ECP, uniform grade, all vehicles braked alike per unit mass and no rheostatic brake:
// every external force is proportional to mass, so no coupler carries any force.
TEST(FullModel, ForcesProportionalToMassLeaveCouplersUnloaded) {
  Scenario sc = Case("case1.toml");
  sc.brake.ecp = true;
  sc.brake.locomotive_air_brake = true;
  sc.train.rheostatic_brake_max_N = 0.0;
  const FullModel m(sc);
  const FullState s = RunSteps(m, m.InitialState(), All(2), 15);
  for (int c = 0; c < m.couplers(); ++c) EXPECT_NEAR(m.CouplerForce_N(s, c), 0.0, 1.0);
  EXPECT_GT(s.brake[0].level, 0.9 * m.notch_coefficient(2));
}

// ECP and uniform brake from equilibrium: the only in-train forces come from the
// locomotives' rheostatic brake against the wagons' air brake (quasi-static value).
TEST(FullModel, UniformEcpBrakeGivesQuasiStaticForces) {
  Scenario sc = Case("case1.toml");
  sc.brake.ecp = true;
  sc.sim.initial_equilibrium = true;
  const FullModel m(sc);
  auto check = [&](const FullState& s, double tolerance_N) {
    std::vector<double> extra(m.vehicles());
    for (int i = 0; i < m.vehicles(); ++i) {
      const auto& v = m.vehicle(i);
      const int ch = v.braked_mass_kg > 0 ? i - m.group_of(i) - 1 : -1;
      extra[i] = -v.rheostatic_N - (ch >= 0 ? AirBrakeForce_N(sc.brake, v.braked_mass_kg,
                                                              s.speed_mps[i], s.brake[ch].level)
                                            : 0.0);
    }
    const std::vector<double> expected = QuasiStatic(m, extra);
    double worst_N = 0.0;
    for (int c = 0; c < m.couplers(); ++c)
      worst_N = std::max(worst_N, std::abs(m.CouplerForce_N(s, c) - expected[c]));
    EXPECT_LT(worst_N, tolerance_N);
    std::cout << "quasi-static deviation " << worst_N << " N\n";
  };
  const FullState released = RunSteps(m, m.InitialState(), All(0), 10);
  check(released, 20.0);  // steady: only the slow change of speed
  // 50 kPa for 60 s: the level has settled (e^{-10}); the application leaves a slowly
  // decaying ring of the lowest train mode (ζ ≈ 0.002) of a few kN.
  const FullState braked = RunSteps(m, released, All(1), 30);
  check(braked, 8e3);
  // Braked wagons push the locomotives less: the lead coupler's compression falls.
  EXPECT_GT(m.CouplerForce_N(braked, 0), m.CouplerForce_N(released, 0) + 20e3);
}

struct ChainError {
  double force_N = 0.0;
  double speed_mps = 0.0;
};

Scenario FreeVibrationScenario(double step_s) {
  Scenario sc = Case("case1.toml");
  sc.train.davis_c0_N_per_kg = 0.0;
  sc.train.davis_c1_Ns_per_m_kg = 0.0;
  sc.train.davis_c2_Ns2_per_m2_kg = 0.0;
  sc.train.rheostatic_brake_max_N = 0.0;
  sc.sim.full_model_step_s = step_s;
  return sc;
}

FullState StretchedState(const FullModel& m) {
  FullState s = m.InitialState();
  for (int c = 0; c < m.couplers(); ++c)
    s.elongation_m[c] = 2e-3 * std::sin(0.05 * c) + (c == 60 ? 3e-3 : 0.0);
  for (int i = 0; i < m.vehicles(); ++i) s.speed_mps[i] += 0.05 * std::cos(0.3 * i);
  return s;
}

// Exact coupler forces and speeds after t_s from s0 (modal solution).
void ExactFreeVibration(const FullModel& m, const FullState& s0, double t_s,
                        std::vector<double>& force_N, std::vector<double>& speed_mps) {
  const int n = m.vehicles();
  Eigen::MatrixXd mass = Eigen::MatrixXd::Zero(n, n), stiff = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) mass(i, i) = m.vehicle(i).mass_kg;
  for (int c = 0; c + 1 < n; ++c) {
    const double k = m.coupler_stiffness_N_per_m(c);
    stiff(c, c) += k;
    stiff(c + 1, c + 1) += k;
    stiff(c, c + 1) -= k;
    stiff(c + 1, c) -= k;
  }
  const double ratio = m.coupler_damping_Ns_per_m(0) / m.coupler_stiffness_N_per_m(0);
  for (int c = 0; c + 1 < n; ++c)
    EXPECT_NEAR(m.coupler_damping_Ns_per_m(c) / m.coupler_stiffness_N_per_m(c), ratio, 1e-15);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(stiff, mass);
  const Eigen::MatrixXd phi = eig.eigenvectors();  // Φᵀ M Φ = I
  Eigen::VectorXd u0(n), v0(n);
  u0(0) = 0.0;
  for (int i = 0; i + 1 < n; ++i) u0(i + 1) = u0(i) - s0.elongation_m[i];
  for (int i = 0; i < n; ++i) v0(i) = s0.speed_mps[i];
  const Eigen::VectorXd q0 = phi.transpose() * (mass * u0), p0 = phi.transpose() * (mass * v0);
  Eigen::VectorXd q(n), p(n);
  for (int j = 0; j < n; ++j) {
    const double w2 = eig.eigenvalues()(j);
    if (w2 < 1e-8) {  // rigid mode (its grade force is added below)
      q(j) = q0(j) + p0(j) * t_s;
      p(j) = p0(j);
      continue;
    }
    const double w = std::sqrt(w2), zeta = 0.5 * ratio * w;
    const double wd = w * std::sqrt(1 - zeta * zeta);
    const double e = std::exp(-zeta * w * t_s), cs = std::cos(wd * t_s), sn = std::sin(wd * t_s);
    const double b = (p0(j) + zeta * w * q0(j)) / wd;
    q(j) = e * (q0(j) * cs + b * sn);
    p(j) = e * (-zeta * w * (q0(j) * cs + b * sn) + wd * (b * cs - q0(j) * sn));
  }
  const double accel = kGravity_mps2 * 12e-3;  // −12 ‰ everywhere, force ∝ mass
  const Eigen::VectorXd u = phi * q, v = (phi * p).array() + accel * t_s;
  force_N.assign(n - 1, 0.0);
  speed_mps.assign(n, 0.0);
  for (int c = 0; c + 1 < n; ++c)
    force_N[c] = m.coupler_stiffness_N_per_m(c) * (u(c) - u(c + 1)) +
                 m.coupler_damping_Ns_per_m(c) * (v(c) - v(c + 1));
  for (int i = 0; i < n; ++i) speed_mps[i] = v(i);
}

ChainError FreeVibrationError(double step_s, FullModelScheme scheme, double t_s,
                              const std::vector<double>& force_N,
                              const std::vector<double>& speed_mps) {
  FullModelOptions options;
  options.scheme = scheme;
  const FullModel m(FreeVibrationScenario(step_s), options);
  FullState s = StretchedState(m), next;
  const int epochs = static_cast<int>(std::lround(t_s / m.decision_step_s()));
  for (int e = 0; e < epochs; ++e) {
    m.Step(s, NotchAction{}, VecN::Zero(m.groups()), next);
    s = next;
  }
  ChainError err;
  for (int c = 0; c < m.couplers(); ++c)
    err.force_N = std::max(err.force_N, std::abs(m.CouplerForce_N(s, c) - force_N[c]));
  for (int i = 0; i < m.vehicles(); ++i)
    err.speed_mps = std::max(err.speed_mps, std::abs(s.speed_mps[i] - speed_mps[i]));
  return err;
}

// Free vibration of the 220-mass chain (no resistance, no brakes, a uniform grade whose
// force is proportional to mass): the exact solution is modal. D = (d/k) K, so the
// undamped modes K φ = ω² M φ decouple the damped system into 220 oscillators
// q̈ + (d/k) ω² q̇ + ω² q = 0 plus the rigid mode, which accelerates at g·0.012.
TEST(FullModel, LinearPartMatchesExactModalSolution) {
  const double t_s = 20.0;
  const FullModel probe(FreeVibrationScenario(0.05));
  std::vector<double> force_N, speed_mps;
  ExactFreeVibration(probe, StretchedState(probe), t_s, force_N, speed_mps);
  ChainError gauss[2], trapezoid[2];
  for (int k = 0; k < 2; ++k) {
    const double h = 0.05 / (1 << k);
    gauss[k] = FreeVibrationError(h, FullModelScheme::kGauss4, t_s, force_N, speed_mps);
    trapezoid[k] = FreeVibrationError(h, FullModelScheme::kTrapezoidal, t_s, force_N, speed_mps);
    std::cout << "free vibration, 20 s, h = " << h << " s: Gauss 4 " << gauss[k].force_N << " N / "
              << gauss[k].speed_mps << " m/s, trapezoidal " << trapezoid[k].force_N << " N / "
              << trapezoid[k].speed_mps << " m/s\n";
  }
  // Order 4 against order 2 (error ratio per halving of h ≈ 16 against ≈ 4).
  EXPECT_GT(gauss[0].force_N / gauss[1].force_N, 12.0);
  EXPECT_NEAR(trapezoid[0].force_N / trapezoid[1].force_N, 4.0, 1.0);
  EXPECT_LT(gauss[0].force_N, 0.02 * trapezoid[0].force_N);
  EXPECT_LT(gauss[0].force_N, 10.0);
}

// The default scheme's stage matrix S = M + hλ D + (hλ)² K (hλ = h (1/4 + i √3/12)),
// built here from the model's masses and couplers, against the copied KLU factor: the
// relative residual of S x = b, for step sizes, stiffened couplers and chain lengths.
TEST(FullModel, KluStageFactorSolvesTheStageMatrix) {
  using C = std::complex<double>;
  struct Variant {
    double step_s, coupler_factor;
    int wagons_per_group;
  };
  for (const Variant v : {Variant{0.05, 1.0, 54}, Variant{0.025, 1.0, 54}, Variant{0.1, 1.0, 54},
                          Variant{0.05, 1e4, 54}, Variant{0.05, 1.0, 10}, Variant{0.05, 1.0, 0}}) {
    Scenario sc = Case("case1.toml");
    sc.sim.full_model_step_s = v.step_s;
    sc.train.wagons_per_group = v.wagons_per_group;
    FullModelOptions options;
    options.within_group_coupler_factor = v.coupler_factor;
    const FullModel m(sc, options);
    const int n = m.vehicles();
    const C mu = m.step_s() * C(0.25, std::sqrt(3.0) / 12.0);
    std::vector<C> diag(n), off(n - 1);
    for (int i = 0; i < n; ++i) diag[i] = m.vehicle(i).mass_kg;
    for (int c = 0; c + 1 < n; ++c) {
      const C sigma = mu * m.coupler_damping_Ns_per_m(c) + mu * mu * m.coupler_stiffness_N_per_m(c);
      diag[c] += sigma;
      diag[c + 1] += sigma;
      off[c] = -sigma;
    }
    std::vector<C> b(n);
    for (int i = 0; i < n; ++i)
      b[i] = 1e5 * C(std::sin(1.3 * i + 0.2) + 0.5, std::cos(2.1 * i * i + 0.7));
    std::vector<C> x = b;
    m.SolveStageMatrix(x);
    // Relative residual max|S x − b| / max|b| and the normwise backward error
    // max|S x − b| / (‖S‖∞ max|x| + max|b|) (stiff couplers make S less well conditioned).
    double residual = 0.0, b_max = 0.0, x_max = 0.0, s_norm = 0.0;
    for (int i = 0; i < n; ++i) {
      C r = diag[i] * x[i] - b[i];
      double row = std::abs(diag[i]);
      if (i > 0) {
        r += off[i - 1] * x[i - 1];
        row += std::abs(off[i - 1]);
      }
      if (i + 1 < n) {
        r += off[i] * x[i + 1];
        row += std::abs(off[i]);
      }
      residual = std::max(residual, std::abs(r));
      b_max = std::max(b_max, std::abs(b[i]));
      x_max = std::max(x_max, std::abs(x[i]));
      s_norm = std::max(s_norm, row);
    }
    const double backward_error = residual / (s_norm * x_max + b_max);
    std::cout << "stage factor, n = " << n << ", h = " << m.step_s() << " s, coupler factor "
              << v.coupler_factor << ": relative residual " << residual / b_max
              << ", backward error " << backward_error << "\n";
    if (v.coupler_factor == 1.0) {
      EXPECT_LT(residual / b_max, 1e-12) << "n " << n << " h " << v.step_s;
    }
    EXPECT_LT(backward_error, 1e-14) << "n " << n << " h " << v.step_s;
  }
  // The trapezoidal scheme has no complex stage matrix.
  FullModelOptions trapezoidal;
  trapezoidal.scheme = FullModelScheme::kTrapezoidal;
  const FullModel t(Case("case1.toml"), trapezoidal);
  std::vector<C> x(t.vehicles());
  EXPECT_ANY_THROW(t.SolveStageMatrix(x));
}

TEST(FullModel, GroupViewSummarisesTheVehicles) {
  const Scenario sc = Case("case1.toml");
  const FullModel m(sc);
  const GroupModel gm(sc);
  const GroupState g0 = gm.InitialState();
  const GroupState v0 = m.GroupView(m.InitialState());
  for (int g = 0; g < 4; ++g) EXPECT_NEAR(v0.speed_mps[g], g0.speed_mps[g], 1e-12);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(v0.elongation_m[i], 0.0);

  Scenario slow_radio = sc;
  slow_radio.brake.radio_delay_s = 3.0;  // remote groups still waiting after one step
  const FullModel m3(slow_radio);
  FullState next;
  m3.Step(m3.InitialState(), All(2), VecN::Zero(4), next);
  const GroupState view = m3.GroupView(next);
  EXPECT_EQ(view.time_s, next.time_s);
  EXPECT_EQ(view.distance_m, next.distance_m);
  for (int g = 0; g < 4; ++g) {
    EXPECT_EQ(view.commanded_notch[g], 2);
    double momentum = 0.0, level = 0.0;
    for (int i = 55 * g; i < 55 * (g + 1); ++i)
      momentum += m.vehicle(i).mass_kg * next.speed_mps[i];
    for (int c = 54 * g; c < 54 * (g + 1); ++c) level += next.brake[c].level / 54.0;
    EXPECT_NEAR(view.speed_mps[g], momentum / (184e3 + 54 * 100e3), 1e-12);
    EXPECT_NEAR(view.brake[g].level, level, 1e-12);
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(view.elongation_m[i], next.elongation_m[m.inter_group_coupler(i)]);
  EXPECT_GT(view.brake[0].level, 0.0);
  EXPECT_EQ(view.brake[3].level, 0.0);        // 1.5 s radio + pipe: not yet active
  EXPECT_EQ(view.brake[3].pending_count, 1);  // ... but the command is kept
  EXPECT_NEAR(view.brake[3].pending[0].target, m.notch_coefficient(2), 1e-15);
}

TEST(FullModel, TraceHasEveryInternalStep) {
  const FullModel m(Case("case1.toml"));
  FullState next;
  std::vector<FullSubstepSample> trace;
  const StepOutcome out = m.Step(m.InitialState(), All(1), VecN::Zero(4), next, &trace);
  ASSERT_EQ(static_cast<int>(trace.size()), m.steps_per_decision());
  EXPECT_NEAR(trace.back().time_s, 2.0, 1e-12);
  double peak = 0.0;
  for (const auto& smp : trace) peak = std::max(peak, smp.peak_coupler_force_N);
  EXPECT_EQ(peak, out.peak_coupler_force_N);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(trace.back().inter_group_coupler_N[i],
                m.CouplerForce_N(next, m.inter_group_coupler(i)), 1e-6);
  EXPECT_NEAR(trace.back().group_speed_mps[0], m.GroupView(next).speed_mps[0], 1e-12);
}

TEST(FullModel, ConcurrentStepsMatchSerial) {
  const FullModel m(Case("case2.toml"));
  auto trip = [&m](std::uint8_t notch) {
    FullState s = m.InitialState(), next;
    VecN w = VecN::Constant(m.groups(), 0.01);
    for (int e = 0; e < 20; ++e) {
      m.Step(s, All(e >= 3 ? notch : 0), w, next);
      s = next;
    }
    return s;
  };
  const FullState serial1 = trip(1), serial2 = trip(2);
  FullState par1, par2;
  std::thread a([&] { par1 = trip(1); });
  std::thread b([&] { par2 = trip(2); });
  a.join();
  b.join();
  EXPECT_EQ(par1.speed_mps, serial1.speed_mps);
  EXPECT_EQ(par1.elongation_m, serial1.elongation_m);
  EXPECT_EQ(par2.speed_mps, serial2.speed_mps);
  EXPECT_NE(serial1.speed_mps, serial2.speed_mps);
}

}  // namespace
}  // namespace hhadp
