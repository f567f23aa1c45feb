// The rule look-ahead guard (trainer/learning/lookahead.h) on Case 1 (−12‰, limit 80 km/h,
// σ = 130 s, τ = 60 s, minimum release speed 35 km/h) against the full group model.
#include <gtest/gtest.h>

#include <algorithm>

#include "common/error.h"
#include "common/units.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/lookahead.h"

namespace hhadp {
namespace {

Scenario Case1() {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case1.toml");
}

// All groups at `speed_kmh`, brakes developed at notch `notch` (commanded `since_s`
// before now), or released since `since_s` (last braked epoch) when notch = 0.
void Prepare(const GroupModel& m, double speed_kmh, int notch, double since_s, GroupState& s,
             RuleState& r) {
  s = m.InitialState();
  s.time_s = 150.0;  // on schedule: 7 km to go in 400 s
  s.distance_m = 3000.0;
  const double beta = notch == 0 ? 0.0
                                 : m.scenario().brake.service_coefficient(
                                       m.scenario().brake.notches_kPa[static_cast<size_t>(notch)]);
  for (int g = 0; g < m.groups(); ++g) {
    const auto gi = static_cast<size_t>(g);
    s.speed_mps[gi] = kmh_to_mps(speed_kmh);
    s.brake[gi].level = beta;
    s.brake[gi].target = beta;
    s.commanded_notch[gi] = static_cast<std::uint8_t>(notch);
    r.group[gi].notch = static_cast<std::uint8_t>(notch);
    r.group[gi].notch_since_s = s.time_s - since_s;
    r.group[gi].last_braked_epoch_s = notch == 0 ? s.time_s - since_s : s.time_s;
  }
}

// Ground truth with the group model: hold `notch` until the hold ends, then release
// (false if the speed is below the minimum release speed then); or stay released
// until σ ends, then apply the deepest notch (false if the limit is ever exceeded).
bool HoldThenReleaseWorks(const GroupModel& m, GroupState s, double hold_left_s, int notch) {
  NotchAction a;
  for (int g = 0; g < m.groups(); ++g)
    a.notch[static_cast<size_t>(g)] = static_cast<std::uint8_t>(notch);
  GroupState next;
  for (double t = 0.0; t < hold_left_s - 1e-9; t += m.decision_step_s()) {
    m.Predict(s, a, next);
    s = next;
  }
  return s.speed_mps[0] >= kmh_to_mps(m.scenario().rules.min_release_speed_kmh);
}
bool CoastThenBrakeWorks(const GroupModel& m, GroupState s, double locked_s) {
  const auto deepest = static_cast<std::uint8_t>(m.scenario().brake.notches_kPa.size() - 1);
  NotchAction a;  // released
  GroupState next;
  for (double t = 0.0; t < locked_s + 60.0; t += m.decision_step_s()) {
    if (t >= locked_s)
      for (int g = 0; g < m.groups(); ++g) a.notch[static_cast<size_t>(g)] = deepest;
    const StepOutcome o = m.Predict(s, a, next);
    if (o.min_speed_margin_mps < 0.0) return false;
    s = next;
  }
  return true;
}

TEST(Lookahead, ReleaseTrapAgreesWithTheGroupModel) {
  const Scenario sc = Case1();
  const GroupModel m(sc);
  const Lookahead guard(m, LookaheadOptions{});
  for (double v : {40.0, 45.0, 50.0, 55.0, 65.0, 75.0}) {
    for (int notch : {1, 2}) {
      GroupState s;
      RuleState r;
      Prepare(m, v, notch, 0.0, s, r);  // just applied: 60 s of hold ahead
      const bool trap = guard.Check(s, r).release_trap;
      const bool works = HoldThenReleaseWorks(m, s, sc.rules.min_hold_s, notch);
      // The guard keeps a 1 km/h margin: it may call a marginal case a trap, never the reverse.
      if (works && !trap) continue;
      if (!works) {
        EXPECT_TRUE(trap) << v << " km/h, notch " << notch;
        continue;
      }
      GroupState s2;
      RuleState r2;
      Prepare(m, v - 3.0, notch, 0.0, s2, r2);
      EXPECT_FALSE(HoldThenReleaseWorks(m, s2, sc.rules.min_hold_s, notch))
          << "guard too cautious at " << v << " km/h, notch " << notch;
    }
  }
  // Both answers occur on this grid, so the test can fail either way.
  GroupState lo, hi;
  RuleState rlo, rhi;
  Prepare(m, 40.0, 2, 0.0, lo, rlo);
  Prepare(m, 75.0, 1, 0.0, hi, rhi);
  EXPECT_TRUE(guard.Check(lo, rlo).release_trap);
  EXPECT_FALSE(guard.Check(hi, rhi).release_trap);
}

TEST(Lookahead, OverspeedAfterReleaseAgreesWithTheGroupModel) {
  const Scenario sc = Case1();
  const GroupModel m(sc);
  const Lookahead guard(m, LookaheadOptions{});
  int agree = 0, total = 0;
  for (double v : {45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0}) {
    GroupState s;
    RuleState r;
    Prepare(m, v, 0, 0.0, s, r);  // just released: σ = 130 s before any application
    const bool overspeed = guard.Check(s, r).overspeed;
    const bool works = CoastThenBrakeWorks(m, s, sc.rules.air_filled_time_s);
    ++total;
    agree += overspeed == !works ? 1 : 0;
    if (!works) {
      EXPECT_TRUE(overspeed) << v << " km/h released";  // never misses a certain overspeed
    }
  }
  EXPECT_GE(agree, total - 1);  // at most the marginal speed differs (0.5 km/h margin)
  GroupState s;
  RuleState r;
  Prepare(m, 45.0, 0, 0.0, s, r);
  EXPECT_FALSE(guard.Check(s, r).overspeed);
  Prepare(m, 75.0, 0, 0.0, s, r);
  EXPECT_TRUE(guard.Check(s, r).overspeed);
  // Released long ago (free to apply at once): no certain overspeed at 75 km/h.
  Prepare(m, 75.0, 0, 500.0, s, r);
  EXPECT_FALSE(guard.Check(s, r).overspeed);
}

TEST(Lookahead, ArrivalCheckFlagsOnlyStatesThatCannotArriveOnTime) {
  const Scenario sc = Case1();  // 10 km in 550 s
  const GroupModel m(sc);
  const Lookahead guard(m, LookaheadOptions{});
  GroupState s;
  RuleState r;
  Prepare(m, 70.0, 0, 500.0, s, r);  // 7 km to go in 400 s
  const Lookahead::Verdict on_time = guard.Check(s, r);
  EXPECT_FALSE(on_time.late);
  EXPECT_LT(on_time.fastest_arrival_s, sc.trip.trip_time_s - 5.0);
  EXPECT_GT(on_time.fastest_arrival_s, s.time_s + 7000.0 / kmh_to_mps(80.0));
  s.time_s = 450.0;  // 7 km in 100 s: impossible under the limits
  const Lookahead::Verdict late = guard.Check(s, r);
  EXPECT_TRUE(late.late);
  EXPECT_FALSE(late.safe());
  LookaheadOptions off;
  off.arrival = false;
  EXPECT_FALSE(Lookahead(m, off).Check(s, r).late);
  // None safe: keep those only late, and of them the earliest (within 0.5 s).
  std::vector<Lookahead::Verdict> v(4);
  v[0].overspeed = true;
  v[0].fastest_arrival_s = 400.0;
  v[1].late = true;
  v[1].fastest_arrival_s = 560.0;
  v[2].late = true;
  v[2].fastest_arrival_s = 560.3;
  v[3].late = true;
  v[3].fastest_arrival_s = 580.0;
  std::vector<char> keep;
  Lookahead::KeepWhenNoneSafe(v, keep);
  EXPECT_EQ(keep, (std::vector<char>{0, 1, 1, 0}));
  for (auto& x : v) x.overspeed = true;  // all break the overspeed check: keep all
  Lookahead::KeepWhenNoneSafe(v, keep);
  EXPECT_EQ(keep, (std::vector<char>{1, 1, 1, 1}));
}

TEST(Lookahead, TheControllerGuardHasItsOwnSpeedMargin) {
  const Scenario sc = Case1();
  AggregationConfig agg;
  LookaheadOptions o;
  ControllerOptions c;
  const LearningProblem same(sc, agg, o, c);
  EXPECT_EQ(&same.controller_lookahead(), &same.lookahead());
  c.speed_margin_kmh = 1.5;
  const LearningProblem wider(sc, agg, o, c);
  EXPECT_EQ(wider.lookahead().options().speed_margin_kmh, 1.0);
  EXPECT_EQ(wider.controller_lookahead().options().speed_margin_kmh, 1.5);
  // A state between the two margins: safe for training, not for the controller.
  GroupState s;
  RuleState r;
  int unsafe_only_for_controller = 0;
  for (double v = 60.0; v <= 80.0; v += 0.25) {
    Prepare(wider.model(), v, 0, 500.0, s, r);
    const bool train_safe = !wider.lookahead().Check(s, r).overspeed;
    const bool ctl_safe = !wider.controller_lookahead().Check(s, r).overspeed;
    EXPECT_TRUE(train_safe || !ctl_safe) << v;  // the wider margin is never less careful
    unsafe_only_for_controller += train_safe && !ctl_safe;
  }
  EXPECT_GT(unsafe_only_for_controller, 0);
  c.speed_margin_kmh = -1.0;
  EXPECT_THROW(c.Validate(), InputError);
}

TEST(Lookahead, TheControllerKeepsItsMarginInTheOneStepCheck) {
  const Scenario sc = Case1();
  AggregationConfig agg;
  ControllerOptions wide;
  wide.speed_margin_kmh = 3.0;
  const LearningProblem p(sc, agg, {}, wide);
  GroupState s;
  RuleState r;
  std::vector<NotchAction> allowed;
  std::vector<Candidate> train, control;
  int fewer = 0;
  for (double v = 60.0; v <= 80.0; v += 0.25)
    for (int notch : {0, 1}) {
      Prepare(p.model(), v, notch, 500.0, s, r);
      p.EvaluateCandidates(s, r, 75, allowed, train);
      p.EvaluateControllerCandidates(s, r, 75, allowed, control);
      ASSERT_FALSE(control.empty());
      // A candidate within the extra margin of a limit stays only if all are.
      const bool any_clear = std::any_of(control.begin(), control.end(),
                                         [](const Candidate& c) { return !c.close_to_limit; });
      if (any_clear) {
        for (const Candidate& c : control) EXPECT_FALSE(c.close_to_limit) << v;
      }
      fewer += control.size() < train.size();
    }
  EXPECT_GT(fewer, 0);  // the wider margin removes some candidates somewhere
}

TEST(Lookahead, CandidatesKeepOnlyGuardedActionsWhenOneExists) {
  const Scenario sc = Case1();
  AggregationConfig agg;
  LearningProblem with(sc, agg);
  LookaheadOptions off;
  off.enabled = false;
  LearningProblem without(sc, agg, off);
  GroupState s;
  RuleState r;
  // Applied 50 kPa for 100 s at 72 km/h: release allowed, but coasting σ = 130 s from
  // 72 km/h on −12‰ overspeeds, so the guard keeps only "hold" and "deeper".
  Prepare(with.model(), 72.0, 1, 100.0, s, r);
  std::vector<NotchAction> allowed;
  std::vector<Candidate> a, b;
  with.EvaluateCandidates(s, r, 100, allowed, a);
  without.EvaluateCandidates(s, r, 100, allowed, b);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_LT(a.size(), b.size());
  for (const Candidate& c : a) {
    EXPECT_NE(c.action.notch[0], 0) << "release kept";
    EXPECT_TRUE(c.lookahead_safe);
  }
  LookaheadOptions bad;
  bad.disturbance_fraction = 2.0;
  EXPECT_THROW(bad.Validate(), InputError);
}

// The controller's arrival margin replaces the training one in the controller's guard
// only; outside [0, 600] it is refused.
TEST(Lookahead, TheControllersArrivalMarginIsItsOwn) {
  const Scenario sc = Case1();
  LookaheadOptions o;
  o.arrival_margin_s = 0.0;
  ControllerOptions c;
  c.speed_margin_kmh = o.speed_margin_kmh;
  c.arrival_margin_s = 0.0;
  const LearningProblem same(sc, AggregationConfig{}, o, c);
  EXPECT_EQ(&same.controller_lookahead(), &same.lookahead());
  c.arrival_margin_s = 3.0;
  const LearningProblem own(sc, AggregationConfig{}, o, c);
  EXPECT_EQ(own.controller_lookahead().options().arrival_margin_s, 3.0);
  EXPECT_EQ(own.lookahead().options().arrival_margin_s, 0.0);
  c.arrival_margin_s = -2.0;
  EXPECT_THROW(c.Validate(), InputError);
  c.arrival_margin_s = 601.0;
  EXPECT_THROW(c.Validate(), InputError);
}

}  // namespace
}  // namespace hhadp
