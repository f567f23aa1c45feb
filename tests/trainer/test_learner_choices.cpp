// SimulatePath's decisions against a replay with the eager filters of
// LearningProblem::EvaluateCandidates: the lazy rule look-ahead gives the same
// greedy choices; guided paths take LCS's action.
#include <gtest/gtest.h>

#include <limits>

#include "common/error.h"
#include "common/random.h"
#include "common/rule_policies.h"
#include "trainer/learning/learner.h"

namespace hhadp {
namespace {

Scenario Case2() {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/case2.toml");
}

AggregationConfig Case2Aggregation() {
  AggregationConfig a;
  a.distance_width_m = 200.0;
  a.speed_width_kmh = 2.0;
  a.speed_min_kmh = 35.0;
  a.speed_max_kmh = 85.0;
  a.timer_width_s = 20.0;
  a.slack_width_s = 10.0;
  a.slack_min_s = -20.0;
  a.slack_max_s = 240.0;
  return a;
}

// A table with values at pseudo-random cells (so the greedy choice is not the
// cheapest immediate cost everywhere).
ValueTable ScatteredTable(const LearningProblem& p) {
  TableOptions o;
  o.storage = TableStorage::kHash;
  ValueTable t(p.aggregation().size(), o);
  const RandomStream r(99, 0, Stream::kExploration);
  for (std::uint64_t k = 0; k < 200000; ++k) {
    const auto cell =
        static_cast<std::uint64_t>(r.Uniform(k, 0) * static_cast<double>(t.cells() - 1));
    t.Set(cell, r.Uniform(k, 1) * 5e12, 1);
  }
  return t;
}

// Replays a path of SimulatePath (ADP, no exploration) with the eager filter and
// `choose(candidates, state, rules, epoch, allowed)` for the decision; returns the
// number of decisions compared and reports the first mismatch.
template <class Choose>
int Replay(const LearningProblem& p, const PathResult& r, const LearnerOptions& o,
           Choose&& choose) {
  const GroupModel& m = p.model();
  GroupState s = m.InitialState();
  RuleState rs;
  std::vector<NotchAction> allowed;
  std::vector<Candidate> cand;
  int t = 0;
  for (; t < static_cast<int>(r.actions.size()); ++t) {
    p.EvaluateCandidates(s, rs, t, allowed, cand);
    const size_t k = choose(cand, s, rs, t, allowed);
    EXPECT_EQ(cand[k].action, r.actions[static_cast<size_t>(t)]) << "epoch " << t;
    if (!(cand[k].action == r.actions[static_cast<size_t>(t)])) break;
    if (cand[k].terminal) return t + 1;
    s = cand[k].post;
    rs = cand[k].rules;
    m.ApplyDisturbance(p.Disturbance(o.seed, r.path_id / o.resample_every, t), s);
  }
  return t;
}

TEST(LearnerChoices, LazyLookaheadGivesTheEagerGreedyChoices) {
  const Scenario sc = Case2();
  const LearningProblem p(sc, Case2Aggregation());
  const ValueTable t = ScatteredTable(p);
  LearnerOptions o;
  o.exploration = ExplorationRule::kNone;
  int compared = 0, filtered = 0;
  std::vector<NotchAction> allowed2;
  std::vector<Candidate> lazy;
  for (std::uint64_t path : {3u, 4u}) {
    const PathResult r = SimulatePath(p, t, path, o, /*keep_actions=*/true);
    EXPECT_GT(r.epochs, 200);
    compared += Replay(p, r, o,
                       [&](const std::vector<Candidate>& c, const GroupState& s,
                           const RuleState& rs, int epoch, const auto&) {
                         // The guard has work to do: count epochs where it removes some.
                         p.EvaluateCandidates(s, rs, epoch, allowed2, lazy, false);
                         filtered += c.size() < lazy.size() ? 1 : 0;
                         size_t best = 0;
                         double best_score = std::numeric_limits<double>::infinity();
                         for (size_t i = 0; i < c.size(); ++i) {
                           const double v =
                               c[i].terminal ? c[i].cost_N2 : c[i].cost_N2 + t.value(c[i].cell);
                           if (v < best_score) {
                             best_score = v;
                             best = i;
                           }
                         }
                         return best;
                       });
  }
  EXPECT_GT(compared, 400);
  EXPECT_GT(filtered, 10);
}

TEST(LearnerChoices, GuidedPathsTakeTheLcsAction) {
  const Scenario sc = Case2();
  const LearningProblem p(sc, Case2Aggregation());
  const ValueTable t = ScatteredTable(p);
  LearnerOptions o;
  o.guide = GuideRule::kLcs;
  o.guided_paths = 5;
  RulePolicy lcs(RuleKind::kLcs, RulePolicyOptions{});
  const PathResult r = SimulatePath(p, t, 2, o, true);
  EXPECT_EQ(r.explored_steps, 0);
  EXPECT_GT(r.guided_steps, 0);
  EXPECT_TRUE(r.arrived);
  int lcs_changes = 0;
  const int compared =
      Replay(p, r, o,
             [&](const std::vector<Candidate>& c, const GroupState& s, const RuleState& rs,
                 int epoch, const auto& allowed) {
               const DecisionContext ctx{p.model(), p.rules(), s, rs, epoch, allowed};
               const NotchAction a = lcs.Decide(ctx);
               for (size_t i = 0; i < c.size(); ++i)
                 if (c[i].action == a) {
                   lcs_changes += a.notch[0] != rs.group[0].notch ? 1 : 0;
                   return i;
                 }
               ADD_FAILURE() << "LCS chose an action the filters removed";
               return size_t{0};
             });
  EXPECT_EQ(compared, static_cast<int>(r.actions.size()));
  EXPECT_GE(lcs_changes, 4);  // LCS cycles the brake on Case 2 (apply, release, twice)
  // Path 5 is past guided_paths: greedy again (it differs from LCS on this table).
  const PathResult g = SimulatePath(p, t, 5, o, true);
  EXPECT_EQ(g.guided_steps, 0);
  LearnerOptions bad = o;
  bad.guide = GuideRule::kNone;
  EXPECT_THROW(bad.Validate(), InputError);
}

TEST(LearnerChoices, TiedGroupsGiveEveryGroupTheSameNotch) {
  const Scenario sc = Case2();
  ASSERT_FALSE(sc.rules.same_notch_all_groups);  // the scenario allows per-group notches
  AggregationConfig a = Case2Aggregation();
  a.tie_groups = true;
  const LearningProblem p(sc, a);
  EXPECT_EQ(p.action_count(), 3);
  EXPECT_EQ(p.scenario().hash, sc.hash);  // tables still belong to the scenario file
  EXPECT_EQ(p.aggregation().Summary().find("notch_g2"), std::string::npos);
  const LearningProblem free(sc, Case2Aggregation());
  EXPECT_EQ(free.action_count(), 81);
  EXPECT_LT(p.aggregation().size() * 100, free.aggregation().size());
  LearnerOptions o;
  o.epsilon = 1.0;  // every decision with a choice is random
  o.exploration = ExplorationRule::kEpsilonGreedy;
  ValueTable t(p.aggregation().size(), TableOptions{});
  const PathResult r = SimulatePath(p, t, 7, o, true);
  EXPECT_GT(r.explored_steps, 2);
  int applied = 0;
  for (const NotchAction& act : r.actions) {
    for (int g = 1; g < 4; ++g) EXPECT_EQ(act.notch[static_cast<size_t>(g)], act.notch[0]);
    applied += act.notch[0] != 0 ? 1 : 0;
  }
  EXPECT_GT(applied, 0);
  // The signature differs, so a tied table does not load as a per-group one.
  EXPECT_NE(p.aggregation().Signature(sc), free.aggregation().Signature(sc));
}

}  // namespace
}  // namespace hhadp
