// Analytic checks of the group model (MODEL.md §3–§4).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

#include "common/forces.h"
#include "common/group_model.h"
#include "common/policy.h"
#include "common/simulator.h"
#include "scenario_fixtures.h"

namespace hhadp {
namespace {

Scenario Frictionless(Scenario s) {
  s.train.davis_c0_N_per_kg = s.train.davis_c1_Ns_per_m_kg = s.train.davis_c2_Ns2_per_m2_kg = 0.0;
  s.train.rheostatic_brake_max_N = 0.0;
  return s;
}

NotchAction All(int notch) {
  NotchAction a;
  a.notch.fill(static_cast<std::uint8_t>(notch));
  return a;
}

TEST(GroupModel, SingleMassReachesDavisTerminalSpeed) {
  // One group, no rheostatic brake, -12 ‰: m(c0 + c1 v + c2 v²) = −m g grade.
  Scenario s = test::Uniform(-12.0, 2.0e6, 40000.0, 60.0, 400.0);
  s.train.locomotives = 1;
  s.train.rheostatic_brake_max_N = 0.0;
  const auto& p = s.train;
  const double q = kGravity_mps2 * 12e-3 - p.davis_c0_N_per_kg;
  const double v_terminal =
      (-p.davis_c1_Ns_per_m_kg + std::sqrt(p.davis_c1_Ns_per_m_kg * p.davis_c1_Ns_per_m_kg +
                                           4 * p.davis_c2_Ns2_per_m2_kg * q)) /
      (2 * p.davis_c2_Ns2_per_m2_kg);
  const GroupModel m(s);
  GroupState st = m.InitialState(), next;
  const VecN w = VecN::Zero(1);
  for (int k = 0; k < 6000; ++k) {  // 12,000 s ≫ the ~1/(2 c2 v) ≈ 330 s time constant
    m.Step(st, All(0), w, next);
    st = next;
  }
  EXPECT_NEAR(st.speed_mps[0], v_terminal, 1e-3);
  EXPECT_GT(v_terminal, 60.0);  // sanity: the analytic value is the ~72 m/s root
}

TEST(GroupModel, InterGroupCouplerFrequencyAndDamping) {
  // Two groups joined by one coupler: ω = sqrt(k/μ), ζ = d/(2 sqrt(k μ)), μ = m/2.
  Scenario s = Frictionless(test::Uniform(0.0, 1.0e5, 2000.0, 60.0, 200.0));
  s.train.locomotives = 2;
  s.sim.group_substeps = 64;
  const GroupModel m(s);
  const double mg = s.train.group_mass_kg();
  const double k = s.train.coupler_stiffness_N_per_m, d = s.train.coupler_damping_Ns_per_m;
  const double mu = mg / 2;
  const double omega = std::sqrt(k / mu), zeta = d / (2 * std::sqrt(k * mu));
  EXPECT_NEAR(omega, 6.0, 0.05);   // MODEL.md §4: ω ≈ 6 rad/s
  EXPECT_NEAR(zeta, 0.03, 0.001);  // ζ ≈ 0.03

  // Eigenvalues of Ā: −ζω ± iω sqrt(1−ζ²).
  Eigen::EigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(m.continuous_A()));
  double best_im = 0, re_at_best = 0;
  for (int i = 0; i < es.eigenvalues().size(); ++i)
    if (es.eigenvalues()(i).imag() > best_im) {
      best_im = es.eigenvalues()(i).imag();
      re_at_best = es.eigenvalues()(i).real();
    }
  EXPECT_NEAR(best_im, omega * std::sqrt(1 - zeta * zeta), 1e-9 * omega);
  EXPECT_NEAR(re_at_best, -zeta * omega, 1e-9 * omega);

  // Free oscillation from a stretched coupler, measured from the discrete trajectory.
  GroupState st = m.InitialState(), next;
  st.elongation_m[0] = 0.01;
  std::vector<SubstepSample> trace;
  for (int k2 = 0; k2 < 5; ++k2) {
    m.Step(st, All(0), VecN::Zero(2), next, &trace);
    st = next;
  }
  std::vector<double> peak_t, peak_f;
  for (size_t i = 1; i + 1 < trace.size(); ++i) {
    const double f0 = trace[i - 1].coupler_N[0], f1 = trace[i].coupler_N[0],
                 f2 = trace[i + 1].coupler_N[0];
    if (f1 > f0 && f1 >= f2 && f1 > 0) {
      peak_t.push_back(trace[i].time_s);
      peak_f.push_back(f1);
    }
  }
  ASSERT_GE(peak_t.size(), 5u);
  const double period = (peak_t.back() - peak_t.front()) / static_cast<double>(peak_t.size() - 1);
  EXPECT_NEAR(2 * M_PI / period, omega * std::sqrt(1 - zeta * zeta), 0.03 * omega);
  const double delta =
      std::log(peak_f.front() / peak_f.back()) / static_cast<double>(peak_f.size() - 1);
  EXPECT_NEAR(delta / std::sqrt(4 * M_PI * M_PI + delta * delta), zeta, 0.003);
}

TEST(GroupModel, EnergyBalanceOverATrip) {
  // Work of external forces = ΔKE + Δ(spring energy) + damper dissipation.
  Scenario s = test::Case1();
  s.sim.group_substeps = 32;
  const GroupModel m(s);
  const int n = m.groups();
  const auto& tp = s.train;
  auto kinetic = [&](const GroupState& x) {
    double e = 0;
    for (int g = 0; g < n; ++g) e += 0.5 * m.mass(g).mass_kg * x.speed_mps[g] * x.speed_mps[g];
    return e;
  };
  auto spring = [&](const GroupState& x) {
    double e = 0;
    for (int i = 0; i < n - 1; ++i)
      e += 0.5 * tp.coupler_stiffness_N_per_m * x.elongation_m[i] * x.elongation_m[i];
    return e;
  };
  GroupState st = m.InitialState(), next;
  const double e0 = kinetic(st) + spring(st);
  double work = 0.0, dissipated = 0.0;
  // Brake cycles: apply 50 kPa at 60 s, release at 140 s.
  for (int e = 0; e < 200; ++e) {
    const int notch = (e >= 30 && e < 70) ? 1 : 0;
    // Integrate power with the trapezoid rule over fine sub-steps of this epoch.
    std::vector<SubstepSample> trace;
    GroupState probe = st;
    m.Step(st, All(notch), VecN::Zero(n), next, &trace);
    // External power at sub-step ends needs brake levels: re-run sub-step by sub-step
    // with a 1-epoch model is not possible, so use the level law directly.
    (void)probe;
    double prev_p = 0, prev_diss = 0, prev_t = st.time_s;
    GroupState at = st;
    auto power = [&](const GroupState& x, double& diss) {
      double p = 0;
      for (int g = 0; g < n; ++g) {
        double tail, head;
        m.Span(x, g, tail, head);
        p += ExternalForce_N(tp, s.brake, m.track(), m.mass(g), x.speed_mps[g], tail, head,
                             x.brake[g].level, 0.0, m.mass(g).rheostatic_N) *
             x.speed_mps[g];
      }
      diss = 0;
      for (int i = 0; i < n - 1; ++i) {
        const double dv = x.speed_mps[i] - x.speed_mps[i + 1];
        diss += tp.coupler_damping_Ns_per_m * dv * dv;
      }
      return p;
    };
    prev_p = power(at, prev_diss);
    // Brake levels along the epoch from the channel law (same as the model uses).
    GroupState cursor = st;
    for (int g = 0; g < n; ++g)
      if (cursor.commanded_notch[g] != notch) {
        cursor.brake[g].command(st.time_s, m.brake_delay_s(g),
                                s.brake.service_coefficient(s.brake.notches_kPa[notch]));
        cursor.commanded_notch[g] = static_cast<std::uint8_t>(notch);
      }
    for (const auto& smp : trace) {
      for (int g = 0; g < n; ++g) {
        auto& ch = cursor.brake[g];
        double t = prev_t;
        while (t < smp.time_s - 1e-12) {
          ch.activate_due(t);
          const double t_next = std::min(smp.time_s, ch.next_activation_s());
          ch.level = ch.level_after(t_next - t, s.brake.apply_time_constant_s,
                                    s.brake.release_time_constant_s);
          t = t_next;
        }
        ch.activate_due(smp.time_s);
      }
      cursor.time_s = smp.time_s;
      cursor.distance_m = smp.distance_m;
      cursor.speed_mps = smp.speed_mps;
      for (int i = 0; i < n - 1; ++i)
        cursor.elongation_m[i] =
            (smp.coupler_N[i] -
             tp.coupler_damping_Ns_per_m * (smp.speed_mps[i] - smp.speed_mps[i + 1])) /
            tp.coupler_stiffness_N_per_m;
      double diss;
      const double p = power(cursor, diss);
      const double h = smp.time_s - prev_t;
      work += 0.5 * h * (p + prev_p);
      dissipated += 0.5 * h * (diss + prev_diss);
      prev_p = p;
      prev_diss = diss;
      prev_t = smp.time_s;
    }
    st = next;
  }
  const double e1 = kinetic(st) + spring(st);
  const double balance = work - (e1 - e0) - dissipated;
  EXPECT_LT(std::abs(balance), 2e-4 * std::abs(work)) << "work " << work << " dE " << e1 - e0;
  EXPECT_GT(dissipated, 0.0);
}

TEST(GroupModel, EcpIdenticalGroupsUniformGradeHaveNoCouplerForce) {
  Scenario s = test::Case1();
  s.brake.ecp = true;
  const GroupModel m(s);
  GroupState st = m.InitialState(), next;
  double peak = 0;
  for (int e = 0; e < 150; ++e) {
    const StepOutcome o =
        m.Step(st, All(e >= 20 && e < 60 ? 2 : (e >= 60 ? 1 : 0)), VecN::Zero(4), next);
    peak = std::max(peak, o.peak_coupler_force_N);
    st = next;
  }
  EXPECT_LT(peak, 1.0);  // N: numerically zero
}

double PeakForceAfterApplication(int notch) {
  Scenario s = test::Case1();
  const GroupModel m(s);
  GroupState st = m.InitialState(), next;
  double peak = 0;
  for (int e = 0; e < 40; ++e) {
    const StepOutcome o = m.Step(st, All(notch), VecN::Zero(4), next);
    peak = std::max(peak, o.peak_coupler_force_N);
    st = next;
  }
  return peak;
}

TEST(GroupModel, BrakeDelaysMakeForcesAndDeeperNotchMakesMore) {
  const double f50 = PeakForceAfterApplication(1);
  const double f70 = PeakForceAfterApplication(2);
  EXPECT_GT(f50, 10e3);  // tens of kN from the 1.5 s radio lag of the remote groups
  EXPECT_GT(f70, 1.2 * f50);
}

TEST(GroupModel, PredictPlusDisturbanceMapMatchesStep) {
  Scenario s = test::Case2();
  const GroupModel m(s);
  GroupState st = m.InitialState(), pred, stepped;
  VecN w(4);
  w << 0.05, 0.0, 0.025, 0.04;
  NotchAction a = All(1);
  m.Predict(st, a, pred);
  m.ApplyDisturbance(w, pred);
  m.Step(st, a, w, stepped);
  GroupState calm;
  m.Predict(st, a, calm);
  // The map is exact for the linear part; what remains is w's second-order effect on
  // the speed-dependent forces (friction coefficient, Davis) inside the step.
  EXPECT_GT(stepped.speed_mps[0] - calm.speed_mps[0], 0.05);
  for (int g = 0; g < 4; ++g) EXPECT_NEAR(pred.speed_mps[g], stepped.speed_mps[g], 1e-4);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(m.CouplerForce_N(pred, i), m.CouplerForce_N(stepped, i), 50.0);
  EXPECT_NEAR(pred.distance_m, stepped.distance_m, 1e-4);
}

TEST(GroupModel, StepIsPureAndDeterministic) {
  const Scenario s = test::Case2();
  const GroupModel m(s);
  const GroupState st = m.InitialState();
  GroupState a, b;
  VecN w = VecN::Constant(4, 0.01);
  const StepOutcome oa = m.Step(st, All(2), w, a);
  const StepOutcome ob = m.Step(st, All(2), w, b);
  EXPECT_EQ(oa.cost_N2, ob.cost_N2);
  EXPECT_EQ(a.speed_mps, b.speed_mps);
  EXPECT_EQ(a.elongation_m, b.elongation_m);
}

}  // namespace
}  // namespace hhadp
