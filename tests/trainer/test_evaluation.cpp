#include "trainer/policies/evaluation.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "common/error.h"
#include "trainer/policies/registry.h"

namespace hhadp {
namespace {

Scenario Case(const char* name) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name);
}

// Releases every group always (a policy a learner might register).
class ReleasePolicy : public Policy {
 public:
  std::string name() const override { return "release"; }
  NotchAction Decide(const DecisionContext&) override { return NotchAction{}; }
};

TEST(PolicyFactory, BuiltinsAndUnknownSpec) {
  const Scenario sc = Case("case1.toml");
  const PolicyFactory f = StandardPolicies();
  EXPECT_EQ(f.Make("lcs", sc)->name(), "lcs");
  EXPECT_EQ(f.Make("ics", sc)->name(), "ics");
  try {
    f.Make("dqn:/nowhere", sc);
    FAIL() << "unknown prefix accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown policy 'dqn:/nowhere'"), std::string::npos) << what;
    EXPECT_NE(what.find("schedule:FILE"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos);
  }
  // adp: is registered by the learning code; a missing table directory is an input error.
  EXPECT_THROW(f.Make("adp:/nowhere", sc), InputError);
  EXPECT_THROW(f.Make("lcs:extra", sc), InputError);
  EXPECT_THROW(f.Make("schedule:/no/such/file.csv", sc), InputError);
  EXPECT_THROW(f.Make("schedule", sc), InputError);
}

TEST(PolicyFactory, SchedulePolicyFromFile) {
  const Scenario sc = Case("case1.toml");
  const auto p = StandardPolicies().Make(
      std::string("schedule:") + HHADP_SOURCE_DIR + "/scenarios/case1_schedule.csv", sc);
  EXPECT_EQ(p->name(), "schedule");
}

TEST(PolicyFactory, LearnersRegisterNewPrefixes) {
  PolicyFactory f;
  RegisterRulePolicies(f);
  std::string seen;
  f.Register(
      "const",
      [&seen](const std::string& arg, const Scenario&) -> std::unique_ptr<Policy> {
        seen = arg;
        return std::make_unique<ReleasePolicy>();
      },
      "const:ARG");
  EXPECT_TRUE(f.Has("const"));
  EXPECT_EQ(f.Make("const:a:b", Case("case1.toml"))->name(), "release");
  EXPECT_EQ(seen, "a:b");  // split at the first ':' only
}

TEST(PolicySpecs, SplitAndLabel) {
  EXPECT_EQ(SplitPolicySpecs("lcs, ics,schedule:a.csv"),
            (std::vector<std::string>{"lcs", "ics", "schedule:a.csv"}));
  EXPECT_THROW(SplitPolicySpecs("lcs,,ics"), InputError);
  EXPECT_THROW(SplitPolicySpecs(""), InputError);
  EXPECT_EQ(PolicyLabels({"lcs", "schedule:runs/a b.csv", "lcs", "adp:out/case2/"}),
            (std::vector<std::string>{"lcs", "schedule-a_b", "lcs-2", "adp-case2"}));
}

TEST(Evaluation, ModelChoice) {
  EXPECT_EQ(ParseEvaluationModel("group"), EvaluationModel::kGroup);
  EXPECT_EQ(ParseEvaluationModel("full"), EvaluationModel::kFull);
  EXPECT_THROW(ParseEvaluationModel("rigid"), InputError);
  EvaluationOptions o;
  o.runs = 1;
  o.model = EvaluationModel::kFull;
  const EvaluationResult full = Evaluate(Case("case1.toml"), {"lcs"}, StandardPolicies(), o);
  o.model = EvaluationModel::kGroup;
  const EvaluationResult group = Evaluate(Case("case1.toml"), {"lcs"}, StandardPolicies(), o);
  ASSERT_EQ(full.methods.size(), 1u);
  EXPECT_EQ(full.methods[0].runs, 1);
  // The 220-vehicle model sees the locomotive-vs-wagon forces the 4 groups hide.
  EXPECT_GT(full.methods[0].mean_peak_coupler_N, group.methods[0].mean_peak_coupler_N);
}

TEST(Evaluation, SummarizeStatistics) {
  std::vector<EvaluationRun> runs(3);
  const double objective[] = {1e9, 2e9, 6e9};
  for (int i = 0; i < 3; ++i) {
    runs[i].objective_N2 = objective[i];
    runs[i].peak_coupler_N = 1e5 * (i + 1);
    runs[i].arrival_time_s = 500.0 + 100.0 * i;
    runs[i].arrived = true;
    runs[i].speed_violation_epochs = i == 1 ? 4 : 0;
  }
  const MethodStatistics m = Summarize("x", "x", runs, 650.0);
  EXPECT_DOUBLE_EQ(m.mean_objective_N2, 3e9);
  EXPECT_DOUBLE_EQ(m.max_objective_N2, 6e9);
  EXPECT_DOUBLE_EQ(m.min_objective_N2, 1e9);
  EXPECT_NEAR(m.std_objective_N2, std::sqrt(7e18), 1e3);
  EXPECT_DOUBLE_EQ(m.max_peak_coupler_N, 3e5);
  EXPECT_EQ(m.runs_with_speed_violation, 1);
  EXPECT_EQ(m.speed_violation_epochs, 4);
  EXPECT_EQ(m.late_runs, 1);  // 700 s > T = 650 s
  EXPECT_DOUBLE_EQ(m.max_arrival_time_s, 700.0);
}

TEST(Evaluation, CommonPathsDisjointFromTraining) {
  const Scenario sc = Case("case2.toml");
  EvaluationOptions o;
  o.runs = 3;
  o.seed = 11;
  const EvaluationResult r = Evaluate(sc, {"lcs", "lcs"}, StandardPolicies(), o);
  ASSERT_EQ(r.methods.size(), 2u);
  ASSERT_EQ(r.runs.size(), 6u);
  EXPECT_EQ(r.methods[0].method, "lcs");
  EXPECT_EQ(r.methods[1].method, "lcs-2");
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(r.runs[k].path_id, kEvaluationPathBase + k);
    EXPECT_GE(r.runs[k].path_id, std::uint64_t{1} << 40);
    // Same policy, same paths: identical trips.
    EXPECT_DOUBLE_EQ(r.runs[k].objective_N2, r.runs[k + 3].objective_N2);
  }
  // Case 2 is stochastic: different paths give different objectives.
  EXPECT_NE(r.runs[0].objective_N2, r.runs[1].objective_N2);
  EXPECT_GT(r.methods[0].max_objective_N2, r.methods[0].min_objective_N2);
  ASSERT_EQ(r.first_trips.size(), 2u);
  EXPECT_FALSE(r.first_trips[0].records.empty());
  EXPECT_EQ(r.first_trips[0].policy, "lcs");
}

}  // namespace
}  // namespace hhadp
