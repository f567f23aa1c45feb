#include "trainer/policies/convergence.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp {

ConvergenceMonitor::ConvergenceMonitor(const LearningProblem& problem, Algorithm algorithm,
                                       const ConvergenceOptions& options, std::uint64_t iterations)
    : problem_(problem),
      algorithm_(algorithm),
      opt_(options),
      every_(options.convergence_every_paths > 0 ? options.convergence_every_paths
                                                 : std::max<std::uint64_t>(1, iterations / 40)),
      trips_(GreedyTrips(problem.scenario(), options.convergence_trips)),
      next_(every_) {}

bool ConvergenceMonitor::Offer(const ValueTable& table, std::uint64_t paths, bool final) {
  if (stopped_) return false;
  if (paths >= next_ || (final && paths != last_checked_ && paths > 0)) {
    Check(table, paths);
    last_checked_ = paths;
    while (next_ <= paths) next_ += every_;
    if (opt_.until_converged && converged()) stopped_ = true;
  }
  return !stopped_;
}

void ConvergenceMonitor::Check(const ValueTable& table, std::uint64_t paths) {
  const GreedyRun run = RunGreedy(problem_, table, algorithm_, trips_, false);
  ConvergenceCheck c;
  c.paths = paths;
  c.greedy_objective_N2 = run.check.objective_mean_N2;
  c.greedy_legal = BreaksNoRule(run.check);
  c.latest_arrival_s = run.check.latest_arrival_s;

  // Policy: the most chosen action per cell (lowest code on a tie), against the last check.
  std::unordered_map<std::uint64_t, int> policy;
  for (const auto& [cell, counts] : run.decisions) {
    int best = -1;
    long most = -1;
    for (const auto& [code, n] : counts)
      if (n > most) {
        most = n;
        best = code;
      }
    policy[cell] = best;
  }
  if (!checks_.empty()) {
    long common = 0, changed = 0;
    for (const auto& [cell, a] : policy) {
      const auto it = policy_.find(cell);
      if (it == policy_.end()) continue;
      ++common;
      changed += it->second != a ? 1 : 0;
    }
    c.policy_change = common > 0 ? static_cast<double>(changed) / static_cast<double>(common) : 1.0;
    double d2 = 0.0, v2 = 0.0;
    for (const CellEntry& e : values_) {
      const double now = table.value(e.cell);
      d2 += (now - e.value) * (now - e.value);
      v2 += now * now;
    }
    c.value_change = v2 > 0.0 ? std::sqrt(d2 / v2) : (d2 > 0.0 ? 1.0 : 0.0);
    const ConvergenceCheck& prev = checks_.back();
    const double scale = std::max(std::abs(c.greedy_objective_N2), 1e-300);
    const double cost_change = std::abs(c.greedy_objective_N2 - prev.greedy_objective_N2) / scale;
    c.passed = c.greedy_legal && cost_change <= opt_.cost_tolerance &&
               c.policy_change <= opt_.policy_tolerance;
  }
  policy_ = std::move(policy);
  table.Visited(values_);
  checks_.push_back(c);
}

bool ConvergenceMonitor::converged() const {
  int streak = 0;
  for (auto it = checks_.rbegin(); it != checks_.rend() && it->passed; ++it) ++streak;
  return streak >= opt_.convergence_window;
}

std::uint64_t ConvergenceMonitor::converged_at_path() const {
  if (!converged()) return 0;
  auto it = checks_.rbegin();
  while (it != checks_.rend() && it->passed) ++it;
  return (it.base())->paths;  // the first check of the final passing run
}

ConvergenceReport ConvergenceMonitor::Report() const {
  ConvergenceReport r;
  r.converged = converged();
  r.converged_at_path = converged_at_path();
  r.checks = static_cast<int>(checks_.size());
  r.every_paths = every_;
  r.trips = trips_;
  r.stopped_when_converged = stopped_;
  if (!checks_.empty()) {
    r.last_greedy_objective_kN2 = checks_.back().greedy_objective_N2 * 1e-6;
    r.last_policy_change = checks_.back().policy_change;
    r.last_value_change = checks_.back().value_change;
  }
  return r;
}

std::string ConvergenceMonitor::Status() const {
  if (checks_.empty()) return "convergence: no test yet";
  if (converged()) return fmt::format("converged at path {}", converged_at_path());
  const ConvergenceCheck& c = checks_.back();
  return fmt::format("not converged: greedy {:.5g} kN²{}, policy change {:.1f}%",
                     c.greedy_objective_N2 * 1e-6, c.greedy_legal ? "" : " (breaks a rule)",
                     100.0 * c.policy_change);
}

void WriteGreedyChecksCsv(const std::string& path, const std::vector<ConvergenceCheck>& checks) {
  std::ofstream f(path);
  if (!f) throw InputError(fmt::format("{}: cannot write", path));
  f << "paths,greedy_objective_kN2,greedy_legal,latest_arrival_s,policy_change,value_change,"
       "passed\n";
  for (const ConvergenceCheck& c : checks)
    f << fmt::format("{},{},{},{},{},{},{}\n", c.paths, c.greedy_objective_N2 * 1e-6,
                     c.greedy_legal ? 1 : 0, c.latest_arrival_s, c.policy_change, c.value_change,
                     c.passed ? 1 : 0);
  f.flush();
  if (!f) throw InputError(fmt::format("{}: write failed", path));
}

}  // namespace hhadp
