#pragma once
// The convergence test of a training run (docs/LEARNING.md "Convergence"). Every
// `convergence_every_paths` applied paths the monitor drives the table's greedy policy
// over a fixed evaluation set (the greedy trips of trainer/policies/greedy_check.h) and records
//   - the greedy trips' mean objective and whether they broke any rule (late included);
//   - the policy change: the share of pre-decision cells met by both this check's and the
//     previous check's trips whose most chosen action differs;
//   - the value change: the RMS change of the values of the cells visited at the previous
//     check, relative to their RMS value.
// A check passes when the trips are legal, their objective moved by at most
// `cost_tolerance` (relative) and the policy change is at most `policy_tolerance`.
// The run is converged at path P when every check from P on passed and there are at
// least `convergence_window` of them; with `until_converged` training stops there.
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/name_value.h"
#include "trainer/learning/convergence_options.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/value_table.h"
#include "trainer/policies/greedy_check.h"

namespace hhadp {

struct ConvergenceCheck {
  std::uint64_t paths = 0;
  double greedy_objective_N2 = 0.0;  // mean over the evaluation set
  bool greedy_legal = false;         // no rule broken, on time, under every limit
  double latest_arrival_s = 0.0;
  double policy_change = 1.0;  // share of common cells whose greedy action changed
  double value_change = 1.0;   // relative RMS change of the values
  bool passed = false;
};

// What summary.json "convergence" holds.
struct ConvergenceReport {
  bool converged = false;
  std::uint64_t converged_at_path = 0;  // first path of the final run of passing checks
  int checks = 0;
  std::uint64_t every_paths = 0;
  int trips = 0;
  double last_greedy_objective_kN2 = 0.0;
  double last_policy_change = 1.0;
  double last_value_change = 1.0;
  bool stopped_when_converged = false;

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(converged));
    a->Visit(HHADP_NVP(converged_at_path));
    a->Visit(HHADP_NVP(checks));
    a->Visit(HHADP_NVP(every_paths));
    a->Visit(HHADP_NVP(trips));
    a->Visit(HHADP_NVP(last_greedy_objective_kN2));
    a->Visit(HHADP_NVP(last_policy_change));
    a->Visit(HHADP_NVP(last_value_change));
    a->Visit(HHADP_NVP(stopped_when_converged));
  }
};

class ConvergenceMonitor {
 public:
  ConvergenceMonitor(const LearningProblem& problem, Algorithm algorithm,
                     const ConvergenceOptions& options, std::uint64_t iterations);

  // Called with the table after `paths_applied` paths; runs a check when one is due
  // (and always at `final`). Returns false once training should stop (until_converged).
  bool Offer(const ValueTable& table, std::uint64_t paths_applied, bool final = false);

  bool converged() const;
  std::uint64_t converged_at_path() const;
  const std::vector<ConvergenceCheck>& checks() const { return checks_; }
  ConvergenceReport Report() const;
  // One line for the progress display: "converged at path P" or the last check.
  std::string Status() const;

 private:
  void Check(const ValueTable& table, std::uint64_t paths);

  const LearningProblem& problem_;
  Algorithm algorithm_;
  ConvergenceOptions opt_;
  std::uint64_t every_;
  int trips_;
  std::uint64_t next_ = 0;
  std::uint64_t last_checked_ = 0;
  bool stopped_ = false;
  std::vector<ConvergenceCheck> checks_;
  std::unordered_map<std::uint64_t, int> policy_;  // cell -> most chosen action code
  std::vector<CellEntry> values_;                  // visited cells at the last check
};

// greedy_checks.csv: one row per check (docs/FORMATS.md).
void WriteGreedyChecksCsv(const std::string& path, const std::vector<ConvergenceCheck>& checks);

}  // namespace hhadp
