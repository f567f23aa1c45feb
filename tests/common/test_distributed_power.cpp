// The distributed-power extensions of both models (MODEL.md §9): the dynamic brake as a
// rate-limited input within its envelope, the all-coupler objective, the equivalent
// group coupling and the correlated disturbance.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

#include "common/error.h"
#include "common/full_model.h"
#include "common/group_model.h"
#include "common/simulator.h"
#include "scenario_fixtures.h"

namespace hhadp {
namespace {

Scenario Controlled(Scenario s) {
  s.train.dynamic_brake = DynamicBrakeMode::kControlled;
  return s;
}

NotchAction Commands(double db_N, int notch = 0) {
  NotchAction a;
  a.notch.fill(static_cast<std::uint8_t>(notch));
  a.dynamic_brake_N.fill(db_N);
  return a;
}

TEST(DynamicBrake, FollowsItsCommandAtTheRateLimit) {
  const Scenario s = Controlled(test::Uniform(-12.0, 5000.0, 600.0, 60.0));
  const GroupModel m(s);
  GroupState x = m.InitialState(), next;
  EXPECT_DOUBLE_EQ(x.dynamic_brake_N[0], s.train.rheostatic_brake_max_N);
  m.Step(x, Commands(0.0), VecN::Zero(m.groups()), next);
  // 2 s at 50 kN/s: 100 kN below F_max, on every locomotive.
  for (int g = 0; g < m.groups(); ++g)
    EXPECT_NEAR(next.dynamic_brake_N[g], s.train.rheostatic_brake_max_N - 100e3, 1e-6);
  // A command 30 kN away is reached within the step and then held.
  x = next;
  m.Step(x, Commands(next.dynamic_brake_N[0] + 30e3), VecN::Zero(m.groups()), next);
  EXPECT_NEAR(next.dynamic_brake_N[0], x.dynamic_brake_N[0] + 30e3, 1e-6);
  // Less dynamic brake, a faster train.
  GroupState held, dropped;
  m.Step(x, Commands(s.train.rheostatic_brake_max_N), VecN::Zero(m.groups()), held);
  m.Step(x, Commands(0.0), VecN::Zero(m.groups()), dropped);
  EXPECT_GT(dropped.speed_mps[0], held.speed_mps[0]);
}

TEST(DynamicBrake, CommandsAreClippedToThePowerEnvelope) {
  Scenario s = Controlled(test::Uniform(-12.0, 5000.0, 600.0, 80.0));
  s.train.dynamic_brake_power_max_W = 5.57e6;
  const double v = kmh_to_mps(80.0);
  EXPECT_NEAR(s.train.dynamic_brake_envelope_N(v), 5.57e6 / v, 1e-6);  // ≈ 251 kN
  EXPECT_DOUBLE_EQ(s.train.dynamic_brake_envelope_N(1.0), s.train.rheostatic_brake_max_N);
  const GroupModel m(s);
  GroupState x = m.InitialState(), next;
  EXPECT_NEAR(x.dynamic_brake_N[0], 5.57e6 / v, 1e-6);
  for (int k = 0; k < 5; ++k) {
    m.Step(x, Commands(1e9), VecN::Zero(m.groups()), next);
    x = next;
  }
  EXPECT_LE(x.dynamic_brake_N[0], s.train.dynamic_brake_envelope_N(x.speed_mps[0]) + 100e3 * 0.1);
  EXPECT_LT(x.dynamic_brake_N[0], s.train.rheostatic_brake_max_N);
}

TEST(DynamicBrake, MaxModeIgnoresTheCommandsInBothModels) {
  const Scenario s = test::Uniform(-12.0, 5000.0, 600.0, 60.0);
  const GroupModel m(s);
  GroupState a, b;
  m.Step(m.InitialState(), Commands(0.0, 1), VecN::Zero(m.groups()), a);
  m.Step(m.InitialState(), Commands(1e9, 1), VecN::Zero(m.groups()), b);
  EXPECT_EQ(a.speed_mps, b.speed_mps);
  EXPECT_EQ(a.elongation_m, b.elongation_m);
  const FullModel f(s);
  FullState fa, fb;
  f.Step(f.InitialState(), Commands(0.0, 1), VecN::Zero(m.groups()), fa);
  f.Step(f.InitialState(), Commands(1e9, 1), VecN::Zero(m.groups()), fb);
  EXPECT_EQ(fa.speed_mps, fb.speed_mps);
}

TEST(DynamicBrake, TheFullModelBrakesItsLocomotives) {
  const Scenario s = Controlled(test::Uniform(-12.0, 5000.0, 600.0, 60.0));
  const FullModel f(s);
  FullState held, dropped;
  f.Step(f.InitialState(), Commands(s.train.rheostatic_brake_max_N), VecN::Zero(4), held);
  f.Step(f.InitialState(), Commands(0.0), VecN::Zero(4), dropped);
  EXPECT_NEAR(dropped.dynamic_brake_N[2], s.train.rheostatic_brake_max_N - 100e3, 1e-6);
  EXPECT_GT(dropped.speed_mps[0], held.speed_mps[0]);
  // Less compression right behind a locomotive when its brake is lower.
  const int behind_loco = f.locomotive_index(1);
  EXPECT_GT(f.CouplerForce_N(dropped, behind_loco), f.CouplerForce_N(held, behind_loco));
}

TEST(AllCouplers, QuasiStaticInternalForceBehindTheLocomotive) {
  // MODEL.md §9 check: with D alone, T_1 = −D (1 − m_loco / M_group).
  Scenario s = Controlled(test::Uniform(-12.0, 5000.0, 600.0, 60.0));
  s.trip.objective = Objective::kAllCouplers;
  const GroupModel m(s);
  const double d = 200e3;
  double peak = 0.0;
  m.InternalCouplerSquares_N2(d, 0.0, 0.0, 0.0, peak);
  const double m_group = s.train.group_mass_kg();
  EXPECT_NEAR(peak, d * (1.0 - s.train.locomotive_mass_kg / m_group), 1e-6);
  EXPECT_EQ(m.counted_couplers(), 219);
}

// Both models' all-coupler objective over a trip whose inputs change slowly against the
// coupler dynamics: a uniform grade (the group-mean forces are exact), no delays, a
// 60 s brake build-up and a dynamic brake that ramps at 2 kN/s.
TEST(AllCouplers, GroupAndFullModelsAgreeWhenInputsAreSlow) {
  Scenario s = Controlled(test::Uniform(-12.0, 9000.0, 700.0, 60.0));
  s.trip.objective = Objective::kAllCouplers;
  s.sim.initial_equilibrium = true;
  s.brake.ecp = true;
  s.brake.apply_time_constant_s = 60.0;
  s.train.dynamic_brake_rate_N_per_s = 2e3;
  const GroupModel m(s);
  const FullModel f(s);
  GroupState g = m.InitialState(), gn;
  FullState x = f.InitialState(), xn;
  const NotchAction a = Commands(0.5 * s.train.rheostatic_brake_max_N, 1);
  double group_sum = 0.0, full_sum = 0.0;
  for (int k = 0; k < 100; ++k) {
    group_sum += m.Step(g, a, VecN::Zero(4), gn).cost_N2;
    full_sum += f.Step(x, a, VecN::Zero(4), xn).cost_N2;
    g = gn;
    x = xn;
  }
  EXPECT_GT(full_sum, 0.0);
  EXPECT_NEAR(group_sum / full_sum, 1.0, 0.02) << group_sum << " vs " << full_sum;
}

// Lowest non-zero angular frequency of a chain of masses joined by springs.
double LowestMode_radps(const std::vector<double>& mass_kg, const std::vector<double>& k_N_per_m) {
  const auto n = static_cast<Eigen::Index>(mass_kg.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);  // M^{-1/2} K M^{-1/2}
  for (Eigen::Index i = 0; i + 1 < n; ++i) {
    const double k = k_N_per_m[static_cast<size_t>(i)];
    const double mi = mass_kg[static_cast<size_t>(i)], mj = mass_kg[static_cast<size_t>(i + 1)];
    a(i, i) += k / mi;
    a(i + 1, i + 1) += k / mj;
    a(i, i + 1) -= k / std::sqrt(mi * mj);
    a(i + 1, i) -= k / std::sqrt(mi * mj);
  }
  const Eigen::VectorXd w2 = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(a).eigenvalues();
  return std::sqrt(w2(1));  // w2(0) ≈ 0: the rigid-body mode
}

TEST(GroupCoupling, EquivalentCouplingMatchesTheFullTrainsLowestMode) {
  Scenario s = test::Uniform(-12.0, 5000.0, 600.0, 60.0);
  const FullModel f(s);
  std::vector<double> mass, k;
  for (int i = 0; i < f.vehicles(); ++i) mass.push_back(f.vehicle(i).mass_kg);
  for (int c = 0; c < f.couplers(); ++c) k.push_back(f.coupler_stiffness_N_per_m(c));
  const double full = LowestMode_radps(mass, k);
  auto group_mode = [](const Scenario& sc) {
    const GroupModel m(sc);
    return LowestMode_radps(std::vector<double>(4, m.mass(0).mass_kg),
                            std::vector<double>(3, m.coupler_stiffness_N_per_m()));
  };
  const double paper = group_mode(s);
  s.train.group_coupling = GroupCoupling::kEquivalent;
  const double equivalent = group_mode(s);
  EXPECT_NEAR(full, 0.45, 0.03);  // MODEL.md §9: wave speed ≈ 410 m/s over 2,891 m
  EXPECT_NEAR(equivalent / full, 1.0, 0.05) << equivalent << " vs " << full;
  EXPECT_GT(paper / full, 5.0) << paper;  // the paper's coupling: 3.2, 6.0 and 7.8 rad/s
  EXPECT_DOUBLE_EQ(GroupModel(s).coupler_stiffness_N_per_m(),
                   s.train.coupler_stiffness_N_per_m / 55);
}

// Four equal groups in a chain: φ_k,g = cos((2g + 1) k π / 8) (scaled to max 1) and
// ω_k = 2 √(k/m) sin(k π / 8).
TEST(GroupCoupling, ModesOfEqualGroupsAreTheChainsCosines) {
  Scenario s = test::Uniform(-12.0, 5000.0, 600.0, 60.0);
  s.train.group_coupling = GroupCoupling::kEquivalent;
  const GroupModel m(s);
  ASSERT_EQ(m.modes().size(), 3u);
  const double pi = std::acos(-1.0);
  const double root = std::sqrt(m.coupler_stiffness_N_per_m() / m.mass(0).mass_kg);
  for (int k = 1; k <= 3; ++k) {
    const auto& mode = m.modes()[static_cast<size_t>(k - 1)];
    EXPECT_NEAR(mode.omega_radps, 2.0 * root * std::sin(k * pi / 8.0), 1e-9) << k;
    double top = 0.0;
    for (int g = 0; g < 4; ++g) top = std::max(top, std::abs(std::cos((2 * g + 1) * k * pi / 8.0)));
    for (int g = 0; g < 4; ++g)
      EXPECT_NEAR(mode.shape[g], std::cos((2 * g + 1) * k * pi / 8.0) / top, 1e-9) << k << g;
  }
  EXPECT_NEAR(m.modes()[0].omega_radps, 0.44, 0.02);  // the full train's 0.45 rad/s
}

TEST(Disturbance, CorrelatedProfileKeepsTheUniformMarginalAndIsSmooth) {
  Scenario s = test::Uniform(-12.0, 5000.0, 600.0, 60.0);
  s.trip.disturbance_max_mps2 = 0.05;
  auto lag1 = [&](std::uint64_t path, double& mean) {
    const int n = 20000;
    std::vector<double> w(n);
    for (int e = 0; e < n; ++e) w[e] = DrawDisturbance(s, 4, 7, path, e)(1);
    mean = 0.0;
    for (double x : w) mean += x / n;
    double num = 0.0, den = 0.0;
    for (int e = 0; e + 1 < n; ++e) num += (w[e] - mean) * (w[e + 1] - mean);
    for (double x : w) den += (x - mean) * (x - mean);
    for (double x : w) EXPECT_TRUE(x >= 0.0 && x <= 0.05);
    return num / den;
  };
  double mean = 0.0;
  EXPECT_LT(std::abs(lag1(3, mean)), 0.03);  // steps: independent every epoch
  EXPECT_NEAR(mean, 0.025, 0.001);
  s.trip.disturbance_profile = DisturbanceProfile::kCorrelated;
  s.trip.disturbance_correlation_time_s = 20.0;
  EXPECT_GT(lag1(3, mean), 0.85);  // ρ = e^{−2/20} ≈ 0.905 of the Gaussian
  EXPECT_NEAR(mean, 0.025, 0.004);
  // A pure function of (seed, path, epoch): out-of-order draws agree with sequential ones.
  const double at_50 = DrawDisturbance(s, 4, 7, 11, 50)(2);
  DrawDisturbance(s, 4, 7, 12, 3);
  EXPECT_EQ(DrawDisturbance(s, 4, 7, 11, 50)(2), at_50);
  for (int e = 0; e <= 50; ++e) DrawDisturbance(s, 4, 7, 11, e);
  EXPECT_EQ(DrawDisturbance(s, 4, 7, 11, 50)(2), at_50);
}

TEST(DistributedPowerScenarios, ShippedFilesLoadWithTheirSettings) {
  for (const char* name : {"scenarios/case1_dp.toml", "scenarios/case2_dp.toml",
                           "scenarios/case2_dp_calm.toml", "scenarios/case2_dp_correlated.toml"}) {
    const Scenario s = LoadScenario(test::SourcePath(name));
    EXPECT_EQ(s.baselines.fence_mode_damping_Ns_per_m, (std::vector<double>{7e5, 3e5})) << name;
    EXPECT_EQ(s.train.dynamic_brake, DynamicBrakeMode::kControlled) << name;
    EXPECT_EQ(s.trip.objective, Objective::kAllCouplers) << name;
    EXPECT_EQ(s.train.group_coupling, GroupCoupling::kEquivalent) << name;
  }
  // The paper's files keep the paper's setting.
  const Scenario c1 = test::Case1();
  EXPECT_EQ(c1.train.dynamic_brake, DynamicBrakeMode::kMax);
  EXPECT_EQ(c1.trip.objective, Objective::kInterGroup);
  EXPECT_EQ(c1.train.group_coupling, GroupCoupling::kPaper);
}

TEST(DistributedPowerScenarios, BadKeysAreOneLineErrors) {
  const std::string base =
      "[case]\nroute_length_m = 5000\ninitial_speed_kmh = 60\n"
      "trip_time_s = 600\n[[track.grade]]\nfrom_m = 0\nto_m = 9000\n"
      "grade_permille = -12\n[[track.speed_limit]]\nfrom_m = 0\n"
      "to_m = 9000\nspeed_limit_kmh = 80\n";
  EXPECT_THROW(ParseScenario(base + "[train]\ndynamic_brake = \"half\"\n", "t"), InputError);
  EXPECT_THROW(ParseScenario(base + "[train]\ndynamic_brake_rate_N_per_s = 0\n", "t"), InputError);
  EXPECT_THROW(ParseScenario(base + "[baselines]\nfence_base_fraction = 1.5\n", "t"), InputError);
  // Four locomotives: three modes, so at most three gains, none negative.
  EXPECT_THROW(
      ParseScenario(base + "[baselines]\nfence_mode_damping_Ns_per_m = [1, 1, 1, 1]\n", "t"),
      InputError);
  EXPECT_THROW(ParseScenario(base + "[baselines]\nfence_mode_damping_Ns_per_m = [-1]\n", "t"),
               InputError);
  EXPECT_NO_THROW(ParseScenario(base + "[baselines]\nfence_mode_damping_Ns_per_m = [7e5]\n", "t"));
  EXPECT_NO_THROW(ParseScenario(base + "[train]\ngroup_coupling = \"equivalent\"\n", "t"));
}

// The dynamic-brake choices that share an air action, predicted from one traced
// prediction (GroupModel::PredictVariant) and each in full, along a Case 2 DP trip
// that releases, applies and holds the air brake: the traced commands give the traced
// prediction exactly, the others stay within a small fraction of what the choices
// change.
TEST(SharedPrediction, VariantsMatchFullPredictionsAlongATrip) {
  const Scenario s = LoadScenario(test::SourcePath("scenarios/case2_dp.toml"));
  const GroupModel m(s);
  const int n = m.groups();
  const double f_max = s.train.rheostatic_brake_max_N;
  const std::vector<double> levels = {0.0, 0.35, 0.4, 0.45, 0.7, 1.0};
  auto action = [&](int notch, size_t k) {
    NotchAction a;
    a.notch.fill(static_cast<std::uint8_t>(notch));
    for (int g = 0; g < n; ++g)  // per-locomotive offsets, as a fence gives
      a.dynamic_brake_N[g] = std::max(0.0, levels[k] * f_max + (g - 1.5) * 15e3);
    a.dynamic_brake_option = static_cast<std::uint8_t>(k);
    return a;
  };
  GroupModel::PredictionTrace trace;
  GroupState x = m.InitialState();
  double speed_err = 0.0, speed_spread = 0.0, force_err = 0.0, force_spread = 0.0;
  double cost_err = 0.0, margin_err = 0.0;
  int compared = 0;
  for (int t = 0; t < 300 && x.distance_m < s.trip.route_length_m; ++t) {
    const int notch = (t / 35) % 3 == 1 ? 1 : 0;  // 70 s applied out of every 210 s
    const size_t traced = static_cast<size_t>(t) % levels.size();
    GroupState ref, variant;
    const StepOutcome ro = m.Predict(x, action(notch, traced), ref, &trace);
    ASSERT_TRUE(trace.valid());
    const StepOutcome same = m.PredictVariant(trace, action(notch, traced), variant);
    EXPECT_EQ(same.cost_N2, ro.cost_N2);
    EXPECT_EQ(variant.speed_mps, ref.speed_mps);
    EXPECT_EQ(variant.elongation_m, ref.elongation_m);
    EXPECT_EQ(variant.dynamic_brake_N, ref.dynamic_brake_N);
    std::vector<GroupState> full(levels.size());
    for (size_t k = 0; k < levels.size(); ++k) {
      const NotchAction a = action(notch, k);
      const StepOutcome fo = m.Predict(x, a, full[k]);
      const StepOutcome vo = m.PredictVariant(trace, a, variant);
      EXPECT_EQ(variant.dynamic_brake_N, full[k].dynamic_brake_N);
      EXPECT_EQ(variant.dynamic_brake_option, k);
      EXPECT_EQ(variant.brake[0].level, full[k].brake[0].level);
      for (int g = 0; g < n; ++g) {
        speed_err = std::max(speed_err, std::abs(variant.speed_mps[g] - full[k].speed_mps[g]));
        speed_spread = std::max(speed_spread, std::abs(full[k].speed_mps[g] - ref.speed_mps[g]));
      }
      for (int i = 0; i + 1 < n; ++i) {
        force_err = std::max(force_err,
                             std::abs(m.CouplerForce_N(variant, i) - m.CouplerForce_N(full[k], i)));
        force_spread = std::max(force_spread,
                                std::abs(m.CouplerForce_N(full[k], i) - m.CouplerForce_N(ref, i)));
      }
      cost_err = std::max(cost_err, std::abs(vo.cost_N2 - fo.cost_N2) / fo.cost_N2);
      margin_err =
          std::max(margin_err, std::abs(vo.min_speed_margin_mps - fo.min_speed_margin_mps));
      EXPECT_EQ(vo.stalled, fo.stalled);
      ++compared;
    }
    // Hold the speed with the choices: strongest above 65 km/h, weakest below 55.
    const double v_kmh = mps_to_kmh(x.speed_mps[0]);
    x = full[v_kmh > 65.0 ? 5 : v_kmh < 55.0 ? 1 : 3];
    m.ApplyDisturbance(DrawDisturbance(s, n, 1, 0, t), x);
  }
  // What is neglected, the speed difference's effect on resistance and air-brake
  // friction, is second order: bounds about ten times this trip's (docs/LEARNING.md).
  EXPECT_LT(speed_err, 5e-3 * speed_spread);
  EXPECT_LT(force_err, 5e-3 * force_spread);
  EXPECT_LT(cost_err, 2e-4);
  EXPECT_LT(margin_err, 2e-4);
  EXPECT_GT(compared, 1000);
}

}  // namespace
}  // namespace hhadp
