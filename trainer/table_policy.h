#pragma once
// A learned table as a driving policy (paper "online part": look the action up in
// the table). At each decision it evaluates the legal actions exactly as the
// learner does (LearningProblem::EvaluateCandidates: Eq 22 prediction, feasibility
// filter) and picks the greedy one: ADP argmin C_t + V̄(S^x_t), Q-learning argmin
// Q(s_t, x). Candidates whose cell was never visited in training are skipped
// (their V̄ = 0 is no estimate); if no candidate is left (all unvisited, or the
// allowed set differs), the fallback policy (LCS by default) decides and the
// decision is counted in fallbacks().
#include <memory>
#include <vector>

#include "common/policy.h"
#include "trainer/learner.h"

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

}  // namespace hhadp
