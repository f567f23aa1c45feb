// Speed of the train models (docs/PERFORMANCE.md "Train models"):
//   group model decision steps per second (Step and Predict, Case 1 and Case 2);
//   full 220-vehicle model, whole trips (Case 1: 550 s = 275 decision steps) per step size
//   (the stage matrix is factorized by KLU / CHOLMOD once, in the constructor, untimed
//   there; the construction itself is BM_FullModelBuild);
//   the reference integrator's whole trips, for scale.
// Run: build/bench/hhadp_bench_models --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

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
