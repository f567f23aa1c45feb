#pragma once
// The settings of a training run's convergence test ([convergence] of a training file;
// the test itself: trainer/policies/convergence.h, docs/LEARNING.md "Convergence").
#include <cstdint>

#include "common/name_value.h"

namespace hhadp {

struct ConvergenceOptions {
  std::uint64_t convergence_every_paths = 0;  // 0: iterations / 40 (at least 1)
  int convergence_trips = 0;                  // 0: 1 without disturbance, 20 with
  int convergence_window = 3;                 // passing checks in a row
  double cost_tolerance = 0.01;               // relative change of the greedy objective
  double policy_tolerance = 0.05;             // share of cells whose greedy action changed
  bool until_converged = false;               // stop when converged (iterations: the budget)
  void Validate() const;                      // throws InputError naming the key

  template <class A>
  void Serialize(A* a) {
    a->Visit(Doc(HHADP_NVP(convergence_every_paths),
                 "Convergence test every N paths (0: iterations / 40)"));
    a->Visit(Doc(HHADP_NVP(convergence_trips),
                 "Greedy trips of the convergence test (0: 1 without disturbance, 20 with)"));
    a->Visit(Doc(HHADP_NVP(convergence_window), "Passing tests in a row that mean converged"));
    a->Visit(Doc(HHADP_NVP(cost_tolerance),
                 "Convergence: largest relative change of the greedy trips' objective"));
    a->Visit(Doc(HHADP_NVP(policy_tolerance),
                 "Convergence: largest share of cells whose greedy action changed"));
    a->Visit(Doc(HHADP_NVP(until_converged),
                 "Stop as soon as converged; iterations is then the budget"));
  }
};

}  // namespace hhadp
