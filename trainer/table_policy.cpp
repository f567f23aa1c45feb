#include "trainer/table_policy.h"

#include <algorithm>
#include <limits>

#include "common/error.h"

namespace hhadp {

TablePolicy::TablePolicy(const LearningProblem& problem, const TableReader& table,
                         Algorithm algorithm, std::unique_ptr<Policy> fallback, std::string label)
    : problem_(problem),
      table_(table),
      algorithm_(algorithm),
      fallback_(std::move(fallback)),
      label_(label.empty() ? std::string(AlgorithmName(algorithm)) : std::move(label)) {
  HHADP_CHECK(fallback_ != nullptr, "a fallback policy");
  HHADP_CHECK(table.cells() == TableCells(problem, algorithm), "table sized for the problem");
}

void TablePolicy::Reset() {
  fallbacks_ = 0;
  fallback_->Reset();
}

NotchAction TablePolicy::Decide(const DecisionContext& ctx) {
  problem_.EvaluateCandidates(ctx.state, ctx.rule_state, ctx.epoch, allowed_, candidates_);
  const std::uint64_t state_cell =
      algorithm_ == Algorithm::kAdp
          ? 0
          : problem_.aggregation().Index(ctx.state, ctx.rule_state, ctx.epoch);
  const Candidate* best = nullptr;
  double best_score = std::numeric_limits<double>::infinity();
  for (const Candidate& c : candidates_) {
    double score;
    if (algorithm_ == Algorithm::kAdp) {
      if (c.terminal) {
        score = c.cost_N2;
      } else {
        if (table_.visits(c.cell) == 0) continue;
        score = c.cost_N2 + table_.value(c.cell);
      }
    } else {
      const std::uint64_t q = problem_.QCell(state_cell, c.action);
      if (table_.visits(q) == 0) continue;
      score = table_.value(q);
    }
    if (score < best_score) {
      best_score = score;
      best = &c;
    }
  }
  if (best != nullptr &&
      std::find(ctx.allowed.begin(), ctx.allowed.end(), best->action) != ctx.allowed.end())
    return best->action;
  ++fallbacks_;
  return fallback_->Decide(ctx);
}

}  // namespace hhadp
