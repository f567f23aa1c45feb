// Random play on both train models (OpenSpiel's RandomSimTest shape): many trips of
// uniformly random legal actions under random disturbance, with the model's and the
// rules' invariants checked after every step.
#include <gtest/gtest.h>

#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "common/brake_rules.h"
#include "common/full_model.h"
#include "common/group_model.h"
#include "common/random.h"
#include "scenario_fixtures.h"

namespace hhadp {
namespace {

GroupState View(const GroupModel&, const GroupState& s) {
  return s;
}
GroupState View(const FullModel& m, const FullState& s) {
  return m.GroupView(s);
}

// The parts of a state the model uses (GroupState's arrays are sized for kMaxGroups).
struct Parts {
  std::span<const double> speeds, elongations;
  std::span<const BrakeChannel> brakes;
};
Parts Used(const GroupModel& m, const GroupState& s) {
  const auto n = static_cast<size_t>(m.groups());
  return {{s.speed_mps.data(), n}, {s.elongation_m.data(), n - 1}, {s.brake.data(), n}};
}
Parts Used(const FullModel&, const FullState& s) {
  return {s.speed_mps, s.elongation_m, s.brake};
}

// One random trip; returns its per-epoch costs (for the determinism check).
template <class Model>
std::vector<double> RandomTrip(const Scenario& sc, const Model& m, std::uint64_t seed) {
  const BrakeRules rules(sc.rules, m.groups(), static_cast<int>(sc.brake.notches_kPa.size()),
                         sc.trip.decision_step_s);
  const RandomStream actions(seed, 7, Stream::kTest);
  const RandomStream noise(seed, 7, Stream::kDisturbance);
  RuleState rule_state;
  auto s = m.InitialState(), next = s;
  std::vector<NotchAction> allowed;
  std::vector<double> costs;
  for (int e = 0; e < sc.epochs() && s.distance_m < sc.trip.route_length_m; ++e) {
    const GroupState view = View(m, s);
    rules.Enumerate(rule_state, s.time_s, view.speed_mps, allowed);
    EXPECT_FALSE(allowed.empty()) << "no legal action at epoch " << e;
    if (allowed.empty()) break;
    const auto pick = static_cast<size_t>(actions.Uniform(static_cast<std::uint64_t>(e)) *
                                          static_cast<double>(allowed.size()));
    const NotchAction a = allowed[std::min(pick, allowed.size() - 1)];
    EXPECT_EQ(rules.Check(rule_state, a, s.time_s, view.speed_mps), Rule::kNone);
    VecN w(m.groups());
    for (int g = 0; g < m.groups(); ++g)
      w(g) = sc.trip.disturbance_max_mps2 * noise.Uniform(static_cast<std::uint64_t>(e), g);
    const StepOutcome out = m.Step(s, a, w, next);
    rules.Advance(rule_state, a, s.time_s);
    costs.push_back(out.cost_N2);
    // The step's invariants.
    EXPECT_TRUE(std::isfinite(out.cost_N2) && std::isfinite(out.min_speed_margin_mps));
    EXPECT_GE(out.cost_N2, 0.0);
    EXPECT_LE(out.cost_N2, out.peak_coupler_force_N * out.peak_coupler_force_N * (1 + 1e-12));
    EXPECT_NEAR(next.time_s, s.time_s + sc.trip.decision_step_s, 1e-9);
    const Parts p = Used(m, next);
    for (double v : p.speeds) EXPECT_TRUE(std::isfinite(v)) << v;
    for (double l : p.elongations) EXPECT_TRUE(std::isfinite(l) && std::abs(l) < 0.1) << l;
    for (const auto& ch : p.brakes) EXPECT_TRUE(ch.level >= 0.0 && ch.level <= 0.5) << ch.level;
    // Random play brakes hard and may stop the train (no release below 35 km/h): the
    // step that stalls ends the trip, every other one moves forwards.
    if (out.stalled) break;
    EXPECT_GT(next.distance_m, s.distance_m);
    for (double v : p.speeds) EXPECT_GT(v, 0.0);
    s = next;
  }
  EXPECT_GT(costs.size(), 10u) << "random play ended within 10 epochs";
  return costs;
}

struct PlayCase {
  std::string model;  // "group" or "full"
  std::string scenario;
  int seeds;
};

class RandomPlay : public ::testing::TestWithParam<PlayCase> {};

TEST_P(RandomPlay, EveryStepKeepsTheInvariantsAndIsDeterministic) {
  const PlayCase& c = GetParam();
  const Scenario sc = c.scenario == "case1" ? test::Case1() : test::Case2();
  for (std::uint64_t seed = 1; seed <= static_cast<std::uint64_t>(c.seeds); ++seed) {
    SCOPED_TRACE(c.model + " " + c.scenario + " seed " + std::to_string(seed));
    if (c.model == "group") {
      const GroupModel m(sc);
      EXPECT_EQ(RandomTrip(sc, m, seed), RandomTrip(sc, m, seed));
    } else {
      const FullModel m(sc);
      EXPECT_EQ(RandomTrip(sc, m, seed), RandomTrip(sc, m, seed));
    }
    if (HasFailure()) return;
  }
}

INSTANTIATE_TEST_SUITE_P(Models, RandomPlay,
                         ::testing::Values(PlayCase{"group", "case1", 32},
                                           PlayCase{"group", "case2", 32},
                                           PlayCase{"full", "case1", 1},
                                           PlayCase{"full", "case2", 2}),
                         [](const auto& p) { return p.param.model + "_" + p.param.scenario; });

}  // namespace
}  // namespace hhadp
