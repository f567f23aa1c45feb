// Speed of the train models (docs/PERFORMANCE.md "Train models"):
//   group model decision steps per second (Step and Predict, Case 1 and Case 2; a
//   Case 2 DP choice predicted in full or shared);
//   full 220-vehicle model, whole trips (Case 1: 550 s = 275 decision steps) per step size
//   (the stage matrix is factorized by KLU / CHOLMOD once, in the constructor, untimed
//   there; the construction itself is BM_FullModelBuild);
//   the floor of the group step (a minimal fixed-size implementation of the same work);
//   the reference integrator's whole trips, for scale.
// Run: build/bench/hhadp_bench_models --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "common/full_model.h"
#include "common/group_model.h"
#include "tests/support/reference.h"

namespace hhadp {
namespace {

Scenario Case(int which) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case" + std::to_string(which) +
                      ".toml");
}

// The fixed legal schedules of tests/common/slow_reference.cpp.
std::vector<NotchAction> Schedule(int which, int epochs) {
  std::vector<NotchAction> s(epochs);
  for (int e = 0; e < epochs; ++e) {
    const double t = 2.0 * e;
    std::uint8_t notch = 0;
    if (which == 1) notch = (t >= 80 && t < 150) ? 1 : (t >= 290 && t < 350) ? 2 : 0;
    if (which == 2) notch = (t >= 100 && t < 160) || (t >= 400 && t < 460) ? 1 : 0;
    s[e].notch.fill(notch);
  }
  return s;
}

// States along a whole trip, so each timed step starts from a realistic state
// (brake transients, activations inside the step, grade changes).
std::vector<GroupState> TripStates(const GroupModel& m, const std::vector<NotchAction>& schedule) {
  std::vector<GroupState> states{m.InitialState()};
  GroupState next;
  for (const auto& a : schedule) {
    m.Predict(states.back(), a, next);
    states.push_back(next);
  }
  states.pop_back();
  return states;
}

void BM_GroupStep(benchmark::State& bench) {
  const int which = static_cast<int>(bench.range(0));
  const Scenario sc = Case(which);
  const GroupModel model(sc);
  const auto schedule = Schedule(which, sc.epochs());
  const auto states = TripStates(model, schedule);
  const VecN w = VecN::Constant(model.groups(), 0.5 * sc.trip.disturbance_max_mps2);
  GroupState next;
  size_t k = 0;
  for (auto _ : bench) {
    const StepOutcome out = model.Step(states[k], schedule[k], w, next);
    benchmark::DoNotOptimize(out);
    benchmark::DoNotOptimize(next);
    if (++k == states.size()) k = 0;
  }
  bench.SetItemsProcessed(bench.iterations());
}
BENCHMARK(BM_GroupStep)->ArgName("case")->Arg(1)->Arg(2);

void BM_GroupPredict(benchmark::State& bench) {
  const int which = static_cast<int>(bench.range(0));
  const Scenario sc = Case(which);
  const GroupModel model(sc);
  const auto schedule = Schedule(which, sc.epochs());
  const auto states = TripStates(model, schedule);
  GroupState next;
  size_t k = 0;
  for (auto _ : bench) {
    const StepOutcome out = model.Predict(states[k], schedule[k], next);
    benchmark::DoNotOptimize(out);
    benchmark::DoNotOptimize(next);
    if (++k == states.size()) k = 0;
  }
  bench.SetItemsProcessed(bench.iterations());
}
BENCHMARK(BM_GroupPredict)->ArgName("case")->Arg(1)->Arg(2);

// Case 2 DP (controlled dynamic brake, all couplers): one dynamic-brake choice of an
// air action predicted in full (variant = 0) or from the traced prediction of another
// choice (variant = 1, GroupModel::PredictVariant; the trace is untimed), the two ways
// of [aggregation] dynamic_brake_prediction.
void BM_DpChoicePredict(benchmark::State& bench) {
  const bool variant = bench.range(0) != 0;
  const Scenario sc = LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case2_dp.toml");
  const GroupModel model(sc);
  auto schedule = Schedule(2, sc.epochs());
  const double f_max = sc.train.rheostatic_brake_max_N;
  for (auto& a : schedule) a.dynamic_brake_N.fill(0.4 * f_max);
  const auto states = TripStates(model, schedule);
  std::vector<NotchAction> other = schedule;
  for (auto& a : other) a.dynamic_brake_N.fill(0.45 * f_max);
  std::vector<GroupModel::PredictionTrace> traces(states.size());
  GroupState next;
  for (size_t k = 0; k < states.size(); ++k)
    model.Predict(states[k], schedule[k], next, &traces[k]);
  size_t k = 0;
  for (auto _ : bench) {
    const StepOutcome out = variant ? model.PredictVariant(traces[k], other[k], next)
                                    : model.Predict(states[k], other[k], next);
    benchmark::DoNotOptimize(out);
    benchmark::DoNotOptimize(next);
    if (++k == states.size()) k = 0;
  }
  bench.SetItemsProcessed(bench.iterations());
}
BENCHMARK(BM_DpChoicePredict)->ArgName("variant")->Arg(0)->Arg(1);

// The floor: a minimal straight-line decision step of the same work as the group
// model's Step (4 groups; exact zero-order-hold coupler dynamics with first-order-hold
// inputs in 4 sub-steps of 0.5 s; Davis resistance, friction φ(v), grade and curve as a
// span mean from a prefix integral, a first-order brake lag, the coupler cost and the
// speed margin per sub-step), with fixed-size Eigen matrices and no delays or pending
// commands. BM_GroupStep / BM_GroupFloor in one run is the core's distance from it.
class FloorModel {
 public:
  static constexpr int kN = 4, kZ = 2 * kN;  // 3 elongations, 4 speeds, distance
  using Z = Eigen::Matrix<double, kZ, 1>;
  using U = Eigen::Matrix<double, kN, 1>;

  explicit FloorModel(const Scenario& sc) {
    const auto& tp = sc.train;
    const auto& bp = sc.brake;
    m_ = tp.group_mass_kg();
    braked_ = tp.wagons_per_group * tp.wagon_mass_kg;
    db_ = tp.rheostatic_brake_max_N;
    len_ = tp.group_length_m();
    inv_len_ = 1.0 / len_;
    gap_ = tp.coupler_gap_m;
    train_len_ = tp.train_length_m();
    c0_ = tp.davis_c0_N_per_kg, c1_ = tp.davis_c1_Ns_per_m_kg, c2_ = tp.davis_c2_Ns2_per_m2_kg;
    fa_ = bp.friction_a, fb_ = bp.friction_b_kmh, fc_ = bp.friction_c, fd_ = bp.friction_d_kmh;
    ratio_g_ = bp.braking_ratio * kGravity_mps2;
    for (double kPa : bp.notches_kPa) coefficient_.push_back(bp.service_coefficient(kPa));
    apply_ = std::exp(-0.5 / bp.apply_time_constant_s);
    release_ = std::exp(-0.5 / bp.release_time_constant_s);
    k_ = tp.coupler_stiffness_N_per_m, d_ = tp.coupler_damping_Ns_per_m;
    // Prefix integral of grade + curve resistance on a 1 m grid, speed limit per metre.
    const Track track(sc.track);
    const int metres = static_cast<int>(std::ceil(track.length_m())) + 2;
    prefix_.assign(static_cast<size_t>(metres) + 1, 0.0);
    limit_.assign(static_cast<size_t>(metres) + 1, 0.0);
    for (int x = 0; x < metres; ++x) {
      const double q = track.mean_line_resistance_N_per_kN(x, x + 1.0);
      prefix_[static_cast<size_t>(x) + 1] = prefix_[static_cast<size_t>(x)] + q;
      limit_[static_cast<size_t>(x)] = track.speed_limit_mps_at(x + 0.5);
    }
    // Φ, Γ0, Γ1 for h = 0.5 s from the augmented exponential.
    Eigen::Matrix<double, kZ + 2 * kN, kZ + 2 * kN> a =
        Eigen::Matrix<double, kZ + 2 * kN, kZ + 2 * kN>::Zero();
    for (int i = 0; i < kN - 1; ++i) {
      a(i, kN - 1 + i) = 1.0, a(i, kN + i) = -1.0;
      a(kN - 1 + i, i) -= k_ / m_, a(kN + i, i) += k_ / m_;
      a(kN - 1 + i, kN - 1 + i) -= d_ / m_, a(kN - 1 + i, kN + i) += d_ / m_;
      a(kN + i, kN - 1 + i) += d_ / m_, a(kN + i, kN + i) -= d_ / m_;
    }
    a(kZ - 1, kN - 1) = 1.0;
    for (int g = 0; g < kN; ++g) a(kN - 1 + g, kZ + g) = 1.0 / m_, a(kZ + g, kZ + kN + g) = 1.0;
    const Eigen::MatrixXd e = (Eigen::MatrixXd(a) * 0.5).exp();
    phi_ = e.topLeftCorner<kZ, kZ>();
    g0_ = e.block<kZ, kN>(0, kZ);
    g1_ = e.block<kZ, kN>(0, kZ + kN) / 0.5;
  }

  struct State {
    Z z = Z::Zero();
    U level = U::Zero();
  };
  State Initial(double speed_mps) const {
    State s;
    s.z.segment<kN>(kN - 1).setConstant(speed_mps);
    return s;
  }

  // One decision step of 2 s; returns the cost C_t.
  double Step(const State& s, int notch, const U& w, State& next, double& margin_mps) const {
    const double target = coefficient_[static_cast<size_t>(notch)];
    next = s;
    double cost = 0.0;
    margin_mps = 1e9;
    U u0, u1, level1;
    for (int p = 0; p < 4; ++p) {
      for (int g = 0; g < kN; ++g)
        level1(g) =
            target + (next.level(g) - target) * (target > next.level(g) ? apply_ : release_);
      Inputs(next.z, next.level, w, u0);
      Z est = phi_.lazyProduct(next.z);
      est += g0_.lazyProduct(u0);
      Inputs(est, level1, w, u1);
      next.z = est;
      next.z += g1_.lazyProduct(u1 - u0);
      next.level = level1;
      for (int i = 0; i < kN - 1; ++i) {
        const double f = k_ * next.z(i) + d_ * (next.z(kN - 1 + i) - next.z(kN + i));
        cost += f * f * (0.25 / (kN - 1));
      }
      double stretch = 0.0;
      for (int g = 0; g < kN; ++g) {
        if (g > 0) stretch += next.z(g - 1);
        const double head = Head(next.z, g, stretch);
        const double lo = std::min(limit_[Metre(head)], limit_[Metre(head - len_)]);
        margin_mps = std::min(margin_mps, lo - next.z(kN - 1 + g));
      }
    }
    return cost;
  }

 private:
  double Head(const Z& z, int g, double stretch) const {
    return train_len_ + z(kZ - 1) - g * (len_ + gap_) - stretch;
  }
  size_t Metre(double x) const {
    return static_cast<size_t>(std::clamp(x, 0.0, static_cast<double>(limit_.size() - 2)));
  }
  double Prefix(double x) const {
    const double c = std::clamp(x, 0.0, static_cast<double>(prefix_.size() - 2));
    const auto i = static_cast<size_t>(c);
    return prefix_[i] + (prefix_[i + 1] - prefix_[i]) * (c - static_cast<double>(i));
  }
  void Inputs(const Z& z, const U& level, const U& w, U& u) const {
    double stretch = 0.0;
    for (int g = 0; g < kN; ++g) {
      if (g > 0) stretch += z(g - 1);
      const double v = std::max(0.0, z(kN - 1 + g));
      const double head = Head(z, g, stretch);
      const double line = (Prefix(head) - Prefix(head - len_)) * inv_len_;
      const double v_kmh = 3.6 * v;
      const double phi = fa_ * (v_kmh + fb_) / (fc_ * v_kmh + fd_);
      u(g) = -db_ - m_ * (c0_ + v * (c1_ + v * c2_)) - m_ * kGravity_mps2 * line * 1e-3 -
             phi * ratio_g_ * level(g) * braked_ + m_ * w(g);
    }
  }

  Eigen::Matrix<double, kZ, kZ> phi_;
  Eigen::Matrix<double, kZ, kN> g0_, g1_;
  double m_, braked_, db_, len_, inv_len_, gap_, train_len_, c0_, c1_, c2_, fa_, fb_, fc_, fd_,
      ratio_g_;
  double apply_, release_, k_, d_;
  std::vector<double> coefficient_, prefix_, limit_;
};

void BM_GroupFloor(benchmark::State& bench) {
  const int which = static_cast<int>(bench.range(0));
  const Scenario sc = Case(which);
  const FloorModel model(sc);
  const auto schedule = Schedule(which, sc.epochs());
  // The same trip's states, as BM_GroupStep times them.
  std::vector<FloorModel::State> states{model.Initial(kmh_to_mps(sc.trip.initial_speed_kmh))};
  FloorModel::State next;
  double margin = 0.0;
  const FloorModel::U w = FloorModel::U::Constant(0.5 * sc.trip.disturbance_max_mps2);
  for (const auto& a : schedule) {
    model.Step(states.back(), a.notch[0], FloorModel::U::Zero(), next, margin);
    states.push_back(next);
  }
  states.pop_back();
  size_t k = 0;
  for (auto _ : bench) {
    const double cost = model.Step(states[k], schedule[k].notch[0], w, next, margin);
    benchmark::DoNotOptimize(cost);
    benchmark::DoNotOptimize(next);
    benchmark::DoNotOptimize(margin);
    if (++k == states.size()) k = 0;
  }
  bench.SetItemsProcessed(bench.iterations());
}
BENCHMARK(BM_GroupFloor)->ArgName("case")->Arg(1)->Arg(2);

// One whole trip of the full model; args: case, internal step in ms, scheme (0 = the
// default 2-stage Gauss–Legendre, 1 = trapezoidal).
void BM_FullTrip(benchmark::State& bench) {
  const int which = static_cast<int>(bench.range(0));
  Scenario sc = Case(which);
  sc.sim.full_model_step_s = 1e-3 * static_cast<double>(bench.range(1));
  FullModelOptions options;
  if (bench.range(2) != 0) options.scheme = FullModelScheme::kTrapezoidal;
  const FullModel model(sc, options);
  const auto schedule = Schedule(which, sc.epochs());
  const VecN w = VecN::Constant(model.groups(), 0.5 * sc.trip.disturbance_max_mps2);
  const FullState start = model.InitialState();
  FullState s, next;
  for (auto _ : bench) {
    s = start;
    for (const auto& a : schedule) {
      model.Step(s, a, w, next);
      std::swap(s, next);
    }
    benchmark::DoNotOptimize(s);
  }
  const double trip_s = sc.epochs() * sc.trip.decision_step_s;
  bench.counters["real_time_factor"] = benchmark::Counter(
      trip_s * static_cast<double>(bench.iterations()), benchmark::Counter::kIsRate);
  bench.counters["decision_steps_per_s"] =
      benchmark::Counter(static_cast<double>(sc.epochs()) * static_cast<double>(bench.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FullTrip)
    ->ArgNames({"case", "step_ms", "trapezoidal"})
    ->Args({1, 50, 0})
    ->Args({2, 50, 0})
    ->Args({1, 100, 0})
    ->Args({1, 50, 1})
    ->Args({1, 25, 1})
    ->Args({1, 10, 1})
    ->Unit(benchmark::kMillisecond);

// Building the full model for one step size (Case 1, h = 0.05 s): vehicles, track
// stretches and the one factorization, KLU (default scheme, arg 0) or CHOLMOD (arg 1),
// with the factor copied out and checked by its residual.
void BM_FullModelBuild(benchmark::State& bench) {
  const Scenario sc = Case(1);
  FullModelOptions options;
  if (bench.range(0) != 0) options.scheme = FullModelScheme::kTrapezoidal;
  for (auto _ : bench) {
    const FullModel model(sc, options);
    benchmark::DoNotOptimize(model.step_s());
  }
}
BENCHMARK(BM_FullModelBuild)->ArgName("trapezoidal")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The reference integrator (dopri5, rel. tol 1e-9) over a whole Case 1 trip.
void BM_ReferenceTrip(benchmark::State& bench) {
  const Scenario sc = Case(1);
  const auto schedule = Schedule(1, sc.epochs());
  const bool full = bench.range(0) != 0;
  const GroupModel group(sc);
  const FullModel vehicles(sc);
  long steps = 0;
  for (auto _ : bench) {
    const ReferenceTrip trip =
        full ? ReferenceFullTrip(vehicles, schedule) : ReferenceGroupTrip(group, schedule);
    steps = trip.accepted_steps;
    benchmark::DoNotOptimize(trip);
  }
  bench.counters["rk_steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_ReferenceTrip)->ArgName("full")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hhadp

BENCHMARK_MAIN();
