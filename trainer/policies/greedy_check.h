#pragma once
// What a learned table's greedy policy does: its trips on the group model (the check
// of every training run and of its convergence test) and the greedy action per
// pre-decision cell it met (policy.csv).
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "common/name_value.h"
#include "common/simulator.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/value_table.h"

namespace hhadp {

// What the greedy trips with the learned table did (also in summary.json "greedy").
struct GreedyCheck {
  int trips = 0;
  double objective_mean_N2 = 0.0;
  double objective_max_N2 = 0.0;
  double objective_min_N2 = 0.0;
  long rule_violations = 0;  // any rule, speed limit and lateness included
  int speed_violation_epochs = 0;
  double latest_arrival_s = 0.0;
  long fallbacks = 0;
  std::vector<double> notch_share;  // per notch of the scenario, mean over trips

  // summary.json's "greedy" object, in kN².
  template <class A>
  void Serialize(A* a) {
    double mean_kN2 = objective_mean_N2 * 1e-6, max_kN2 = objective_max_N2 * 1e-6,
           min_kN2 = objective_min_N2 * 1e-6;
    a->Visit(HHADP_NVP(trips));
    a->Visit(MakeNameValue("objective_mean_kN2", &mean_kN2));
    a->Visit(MakeNameValue("objective_max_kN2", &max_kN2));
    a->Visit(MakeNameValue("objective_min_kN2", &min_kN2));
    a->Visit(HHADP_NVP(rule_violations));
    a->Visit(HHADP_NVP(speed_violation_epochs));
    a->Visit(HHADP_NVP(latest_arrival_s));
    a->Visit(HHADP_NVP(fallbacks));
    a->Visit(HHADP_NVP(notch_share));
  }
};

// The greedy trips of one table: the check, trip 0's records (when asked) and how often
// each joint action was chosen in each pre-decision cell.
struct GreedyRun {
  GreedyCheck check;
  TripSummary first;                                       // trip 0, with records
  std::map<std::uint64_t, std::map<int, long>> decisions;  // cell -> action code -> count
};

// `trips` greedy trips on disturbance paths 0.. of the scenario's seed.
GreedyRun RunGreedy(const LearningProblem& problem, const TableReader& table, Algorithm algorithm,
                    int trips, bool keep_first_trip);
GreedyCheck RunGreedyTrips(const LearningProblem& problem, const TableReader& table,
                           Algorithm algorithm, int trips);
// The greedy trips of a check: `eval_trips` if > 0, else 1 without disturbance and 20 with.
int GreedyTrips(const Scenario& scenario, int eval_trips);
// No rule broken, no epoch over a speed limit, in any trip.
bool BreaksNoRule(const GreedyCheck& check);

}  // namespace hhadp
