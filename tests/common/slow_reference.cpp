// Whole-trip checks of both train models against the tight-tolerance reference
// integrator (MODEL.md §4): speeds within 0.01 km/h and coupler forces within 1 kN at
// every decision epoch of Case 1 under a fixed legal notch schedule.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "common/brake_rules.h"
#include "common/full_model.h"
#include "common/group_model.h"
#include "tests/support/reference.h"
#include "common/units.h"

namespace hhadp {
namespace {

constexpr double kSpeedTolerance_kmh = 0.01;  // MODEL.md §4
constexpr double kForceTolerance_N = 1e3;

Scenario Case(const char* name) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name);
}

// All groups on one notch: release until 80 s, 50 kPa for 70 s, release 140 s, 70 kPa
// for 60 s, release to the end (σ = 130 s and τ = 60 s respected).
std::vector<NotchAction> Case1Schedule(int epochs) {
  std::vector<NotchAction> s(epochs);
  for (int e = 0; e < epochs; ++e) {
    const double t = 2.0 * e;
    const std::uint8_t notch = (t >= 80 && t < 150) ? 1 : (t >= 290 && t < 350) ? 2 : 0;
    s[e].notch.fill(notch);
  }
  return s;
}

// Case 2: 50 kPa at 100 s and at 400 s, 60 s each.
std::vector<NotchAction> Case2Schedule(int epochs) {
  std::vector<NotchAction> s(epochs);
  for (int e = 0; e < epochs; ++e) {
    const double t = 2.0 * e;
    s[e].notch.fill((t >= 100 && t < 160) || (t >= 400 && t < 460) ? 1 : 0);
  }
  return s;
}

struct Error {
  double speed_kmh = 0.0;
  double force_N = 0.0;
};

void Accumulate(Error& err, const std::vector<double>& speed_mps,
                const std::vector<double>& force_N, const ReferenceEpoch& ref) {
  for (size_t i = 0; i < speed_mps.size(); ++i)
    err.speed_kmh = std::max(err.speed_kmh, mps_to_kmh(std::abs(speed_mps[i] - ref.speed_mps[i])));
  for (size_t i = 0; i < force_N.size(); ++i)
    err.force_N = std::max(err.force_N, std::abs(force_N[i] - ref.coupler_N[i]));
}

Error GroupVsReference(const Scenario& sc, const std::vector<NotchAction>& schedule) {
  const GroupModel model(sc);
  const ReferenceTrip ref = ReferenceGroupTrip(model, schedule);
  GroupState s = model.InitialState(), next;
  Error err;
  const BrakeRules rules(sc.rules, model.groups(), static_cast<int>(sc.brake.notches_kPa.size()),
                         sc.trip.decision_step_s);
  RuleState rule_state;
  for (size_t e = 0; e < schedule.size(); ++e) {
    EXPECT_EQ(rules.Check(rule_state, schedule[e], s.time_s, s.speed_mps), Rule::kNone) << e;
    rules.Advance(rule_state, schedule[e], s.time_s);
    const StepOutcome out = model.Step(s, schedule[e], VecN::Zero(model.groups()), next);
    EXPECT_GT(out.min_speed_margin_mps, 0.0) << "schedule overspeeds at epoch " << e;
    s = next;
    std::vector<double> v(s.speed_mps.begin(), s.speed_mps.begin() + model.groups()), f;
    for (int i = 0; i + 1 < model.groups(); ++i) f.push_back(model.CouplerForce_N(s, i));
    Accumulate(err, v, f, ref.epochs[e + 1]);
  }
  return err;
}

Error FullVsReference(const FullModel& model, const std::vector<NotchAction>& schedule,
                      const ReferenceTrip& ref) {
  FullState s = model.InitialState(), next;
  Error err;
  for (size_t e = 0; e < schedule.size(); ++e) {
    model.Step(s, schedule[e], VecN::Zero(model.groups()), next);
    s = next;
    Accumulate(err, s.speed_mps, model.CouplerForces_N(s), ref.epochs[e + 1]);
  }
  return err;
}

void Report(const char* what, const Error& err) {
  std::cout << what << ": max speed error " << err.speed_kmh << " km/h, max coupler force error "
            << N_to_kN(err.force_N) << " kN\n";
}

// The reference against itself at a 100 times tighter tolerance: its own error must be
// far below the tolerances it is used to check.
TEST(Reference, ConvergedAtItsTolerance) {
  const Scenario sc = Case("case1.toml");
  const FullModel model(sc);
  const auto schedule = Case1Schedule(sc.epochs());
  ReferenceOptions tight;
  tight.rel_tol = 1e-11;
  tight.abs_tol = 1e-12;
  const ReferenceTrip a = ReferenceFullTrip(model, schedule);
  const ReferenceTrip b = ReferenceFullTrip(model, schedule, {}, tight);
  Error err;
  for (size_t e = 0; e < a.epochs.size(); ++e)
    Accumulate(err, a.epochs[e].speed_mps, a.epochs[e].coupler_N, b.epochs[e]);
  Report("reference (1e-9) vs reference (1e-11)", err);
  EXPECT_LT(err.speed_kmh, 1e-5);
  EXPECT_LT(err.force_N, 10.0);
  EXPECT_GT(b.accepted_steps, a.accepted_steps);
}

// (a) Group model, default 4 FOH sub-steps per 2 s decision step.
TEST(GroupModelVsReference, Case1WholeTrip) {
  const Scenario sc = Case("case1.toml");
  const Error err = GroupVsReference(sc, Case1Schedule(sc.epochs()));
  Report("group model (4 sub-steps), Case 1", err);
  EXPECT_LT(err.speed_kmh, kSpeedTolerance_kmh);
  EXPECT_LT(err.force_N, kForceTolerance_N);
}

// The same with varying grades and curves (Case 2 track, no disturbance).
TEST(GroupModelVsReference, Case2WholeTrip) {
  const Scenario sc = Case("case2.toml");
  const Error err = GroupVsReference(sc, Case2Schedule(sc.epochs()));
  Report("group model (4 sub-steps), Case 2", err);
  EXPECT_LT(err.speed_kmh, kSpeedTolerance_kmh);
  EXPECT_LT(err.force_N, kForceTolerance_N);
}

// (b) Full model, whole Case 1 trip with the DEFAULT settings: the paper's unstressed
// start (323 kN of rheostatic brake on each locomotive against free wagons rings every
// train mode, the lowest with ζ ≈ 0.002 for the whole trip), the default step and the
// default scheme (2-stage Gauss–Legendre, order 4).
TEST(FullModelVsReference, Case1WholeTripDefaultSettings) {
  const Scenario sc = Case("case1.toml");
  ASSERT_FALSE(sc.sim.initial_equilibrium);
  const FullModel model(sc);
  ASSERT_EQ(model.scheme(), FullModelScheme::kGauss4);
  ASSERT_LE(model.step_s(), 0.05);
  const auto schedule = Case1Schedule(sc.epochs());
  const Error err = FullVsReference(model, schedule, ReferenceFullTrip(model, schedule));
  Report("full model (Gauss 4, default h), unstressed start", err);
  EXPECT_LT(err.speed_kmh, kSpeedTolerance_kmh);
  EXPECT_LT(err.force_N, kForceTolerance_N);
}

// The same from the quasi-static start.
TEST(FullModelVsReference, Case1WholeTripEquilibriumStart) {
  Scenario sc = Case("case1.toml");
  sc.sim.initial_equilibrium = true;
  const FullModel model(sc);
  const auto schedule = Case1Schedule(sc.epochs());
  const Error err = FullVsReference(model, schedule, ReferenceFullTrip(model, schedule));
  Report("full model (Gauss 4, default h), equilibrium start", err);
  EXPECT_LT(err.speed_kmh, kSpeedTolerance_kmh);
  EXPECT_LT(err.force_N, kForceTolerance_N);
}

// Varying grades and curves (Case 2 track, no disturbance): vehicles crossing grade
// breaks feel kinked line forces.
TEST(FullModelVsReference, Case2WholeTrip) {
  const Scenario sc = Case("case2.toml");
  const FullModel model(sc);
  const auto schedule = Case2Schedule(sc.epochs());
  const Error err = FullVsReference(model, schedule, ReferenceFullTrip(model, schedule));
  Report("full model (Gauss 4, default h), Case 2", err);
  EXPECT_LT(err.speed_kmh, kSpeedTolerance_kmh);
  EXPECT_LT(err.force_N, kForceTolerance_N);
}

// Convergence of both schemes from the unstressed start: the Gauss–Legendre error
// falls about 16 times per halving of h (order 4), the trapezoidal rule's 4 times
// (order 2), which is why the trapezoidal rule needed h = 0.01 s to hold 1 kN.
TEST(FullModelVsReference, ConvergenceOrders) {
  Scenario sc = Case("case1.toml");
  const auto schedule = Case1Schedule(sc.epochs());
  const FullModel probe(sc);
  const ReferenceTrip ref = ReferenceFullTrip(probe, schedule);
  const double steps[] = {0.1, 0.05, 0.025};
  Error gauss[3], trapezoid[3];
  for (int k = 0; k < 3; ++k) {
    sc.sim.full_model_step_s = steps[k];
    FullModelOptions options;
    gauss[k] = FullVsReference(FullModel(sc, options), schedule, ref);
    options.scheme = FullModelScheme::kTrapezoidal;
    trapezoid[k] = FullVsReference(FullModel(sc, options), schedule, ref);
    std::cout << "h = " << steps[k] << " s: ";
    Report("Gauss 4", gauss[k]);
    std::cout << "h = " << steps[k] << " s: ";
    Report("trapezoidal", trapezoid[k]);
  }
  EXPECT_GT(gauss[0].force_N / gauss[1].force_N, 10.0);
  EXPECT_NEAR(trapezoid[1].force_N / trapezoid[2].force_N, 4.0, 0.6);
  EXPECT_NEAR(trapezoid[1].speed_kmh / trapezoid[2].speed_kmh, 4.0, 0.8);
  EXPECT_LT(gauss[1].force_N, 0.1 * trapezoid[1].force_N);
}

// (c) Stiff couplers inside the groups: the 220-vehicle model's inter-group forces
// approach the group model's. ECP (no delay spread inside a group, which the group
// model cannot represent) on the Case 2 track, where grades differ along the train.
TEST(RigidGroupLimit, InterGroupForcesApproachGroupModel) {
  Scenario sc = Case("case2.toml");
  sc.brake.ecp = true;
  const auto schedule = Case2Schedule(sc.epochs());
  const ReferenceTrip group_ref = ReferenceGroupTrip(GroupModel(sc), schedule);
  std::vector<double> error_N;
  for (double factor : {1.0, 100.0, 1e4}) {
    FullModelOptions options;
    options.within_group_coupler_factor = factor;
    const FullModel model(sc, options);
    FullState s = model.InitialState(), next;
    double err = 0.0;
    for (size_t e = 0; e < schedule.size(); ++e) {
      model.Step(s, schedule[e], VecN::Zero(model.groups()), next);
      s = next;
      for (int g = 0; g + 1 < model.groups(); ++g)
        err = std::max(err, std::abs(model.CouplerForce_N(s, model.inter_group_coupler(g)) -
                                     group_ref.epochs[e + 1].coupler_N[g]));
    }
    std::cout << "within-group stiffness x" << factor << ": inter-group force error "
              << N_to_kN(err) << " kN\n";
    error_N.push_back(err);
  }
  EXPECT_LT(error_N[1], 0.5 * error_N[0]);
  EXPECT_LT(error_N[2], 0.1 * error_N[1]);
  EXPECT_LT(error_N[2], 3e3);
}

}  // namespace
}  // namespace hhadp
