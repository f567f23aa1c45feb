#include "trainer/policies/table_policy.h"

#include <algorithm>
#include <filesystem>
#include <limits>

#include <fmt/format.h>

#include "common/error.h"
#include "common/rule_policies.h"
#include "trainer/learning/table_io.h"
#include "trainer/policies/evaluation.h"

namespace hhadp {

TablePolicy::TablePolicy(const LearningProblem& problem, const TableReader& table,
                         Algorithm algorithm, std::unique_ptr<Policy> fallback, std::string label)
    : problem_(problem),
      table_(table),
      algorithm_(algorithm),
      fallback_(std::move(fallback)),
      label_(label.empty() ? std::string(ToString(algorithm)) : std::move(label)) {
  HHADP_CHECK(fallback_ != nullptr, "a fallback policy");
  HHADP_CHECK(table.cells() == TableCells(problem, algorithm), "table sized for the problem");
}

void TablePolicy::Reset() {
  fallbacks_ = 0;
  fallback_->Reset();
}

NotchAction TablePolicy::Decide(const DecisionContext& ctx) {
  problem_.EvaluateControllerCandidates(ctx.state, ctx.rule_state, ctx.epoch, allowed_,
                                        candidates_);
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
  if (best != nullptr && ctx.Allows(best->action)) return best->action;
  ++fallbacks_;
  return fallback_->Decide(ctx);
}

LoadedTablePolicy::LoadedTablePolicy(const std::string& dir, const Scenario& scenario,
                                     std::optional<Algorithm> expect, std::string label) {
  namespace fs = std::filesystem;
  const fs::path d(dir);
  const fs::path table_path = d / "value_table.h5";
  const fs::path config_path = d / "train.toml";
  if (!fs::is_directory(d))
    throw InputError(fmt::format("policy {}: not a directory (give the --out DIR of train)", dir));
  if (!fs::is_regular_file(table_path))
    throw InputError(fmt::format("policy {}: no value_table.h5 in it", dir));
  if (!fs::is_regular_file(config_path))
    throw InputError(fmt::format("policy {}: no train.toml in it", dir));
  config_ = LoadTrainConfig(config_path.string(), scenario);
  const TableFile file = ReadTableFile(table_path.string());
  if (file.meta.scenario_hash != scenario.hash)
    throw InputError(
        fmt::format("policy {}: learned for scenario '{}' (hash {}), not for '{}' (hash {})", dir,
                    file.meta.scenario_name, file.meta.scenario_hash.substr(0, 12), scenario.name,
                    scenario.hash.substr(0, 12)));
  algorithm_ = file.meta.algorithm == "qlearning" ? Algorithm::kQLearning : Algorithm::kAdp;
  if (expect && *expect != algorithm_)
    throw InputError(fmt::format("policy {}: holds a {} table, not {}", dir, ToString(algorithm_),
                                 ToString(*expect)));
  config_.learner.algorithm = algorithm_;
  problem_ = std::make_unique<LearningProblem>(scenario, config_);
  TableOptions topt = config_.table;
  topt.bakf = false;
  table_ = LoadTable(table_path.string(), *problem_, algorithm_, topt);
  policy_ = std::make_unique<TablePolicy>(
      *problem_, *table_, algorithm_,
      std::make_unique<RulePolicy>(LearnerBaseRule(problem_->model()), RulePolicyOptions{}),
      label.empty() ? std::string(algorithm_ == Algorithm::kAdp ? "adp" : "q") : std::move(label));
}

void RegisterTablePolicies(PolicyFactory& factory) {
  auto maker = [](Algorithm alg, const char* name) {
    return [alg, name](const std::string& dir, const Scenario& sc) -> std::unique_ptr<Policy> {
      if (dir.empty()) throw InputError(fmt::format("policy '{}': give {}:DIR", name, name));
      return std::make_unique<LoadedTablePolicy>(dir, sc, alg, name);
    };
  };
  factory.Register("adp", maker(Algorithm::kAdp, "adp"),
                   "adp:DIR  ADP value table of `hhadp train --out DIR`");
  factory.Register("q", maker(Algorithm::kQLearning, "q"),
                   "q:DIR  Q-learning table of `hhadp train --algorithm qlearning --out DIR`");
}

}  // namespace hhadp
