#pragma once
// A learned table as a driving policy (paper "online part": look the action up in
// the table). At each decision it evaluates the legal actions exactly as the
// learner does (LearningProblem::EvaluateCandidates: Eq 22 prediction, feasibility
// filter) and picks the greedy one: ADP argmin C_t + V̄(S^x_t), Q-learning argmin
// Q(s_t, x). Candidates whose cell was never visited in training are skipped
// (their V̄ = 0 is no estimate); if no candidate is left (all unvisited, or the
// allowed set differs), the fallback policy (LearnerBaseRule) decides and the
// decision is counted in fallbacks().
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/policy.h"
#include "common/scenario.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/train_config.h"

namespace hhadp {

class TablePolicy : public Policy {
 public:
  TablePolicy(const LearningProblem& problem, const TableReader& table, Algorithm algorithm,
              std::unique_ptr<Policy> fallback, std::string label = "");
  std::string name() const override { return label_; }
  void Reset() override;
  NotchAction Decide(const DecisionContext& ctx) override;
  long fallbacks() const override { return fallbacks_; }

 private:
  const LearningProblem& problem_;
  const TableReader& table_;
  Algorithm algorithm_;
  std::unique_ptr<Policy> fallback_;
  std::string label_;
  long fallbacks_ = 0;
  std::vector<NotchAction> allowed_;
  std::vector<Candidate> candidates_;
};

// A policy directory of `hhadp train` (value_table.h5 + train.toml) loaded for a
// scenario: owns its problem and table. Loading refuses a table learned for another
// scenario (hash), another aggregation or another algorithm than `expect` with a
// one-line InputError naming the directory and the mismatch.
class LoadedTablePolicy : public Policy {
 public:
  LoadedTablePolicy(const std::string& dir, const Scenario& scenario,
                    std::optional<Algorithm> expect, std::string label = "");
  std::string name() const override { return policy_->name(); }
  void Reset() override { policy_->Reset(); }
  NotchAction Decide(const DecisionContext& ctx) override { return policy_->Decide(ctx); }
  long fallbacks() const override { return policy_->fallbacks(); }

  const LearningProblem& problem() const { return *problem_; }
  const ValueTable& table() const { return *table_; }
  const TrainConfig& config() const { return config_; }
  Algorithm algorithm() const { return algorithm_; }

 private:
  TrainConfig config_;
  Algorithm algorithm_ = Algorithm::kAdp;
  std::unique_ptr<LearningProblem> problem_;
  std::unique_ptr<ValueTable> table_;
  std::unique_ptr<TablePolicy> policy_;
};

class PolicyFactory;
// Adds "adp:DIR" and "q:DIR" (LoadedTablePolicy, LearnerBaseRule fallback) to `factory`.
void RegisterTablePolicies(PolicyFactory& factory);

}  // namespace hhadp
