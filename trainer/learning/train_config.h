#pragma once
// A training file (TOML, e.g. scenarios/train/case1.train.toml): the aggregation,
// the learner options, the table storage and the disturbance model. Every key is
// optional; missing keys keep DefaultTrainConfig(scenario). Unknown keys and bad
// values are InputErrors naming the file, key and value. Keys: docs/LEARNING.md.
#include <string>

#include "common/json_archive.h"
#include "common/scenario.h"
#include "trainer/learning/aggregation.h"
#include "trainer/learning/convergence_options.h"
#include "trainer/learning/learner.h"
#include "trainer/learning/lookahead.h"
#include "trainer/learning/value_table.h"

namespace hhadp {

struct TrainConfig {
  AggregationConfig aggregation;
  LearnerOptions learner;
  TableOptions table;
  int disturbance_levels = 0;      // 0: continuous U[0, w_max] (MODEL.md §3)
  LookaheadOptions lookahead;      // rule look-ahead guard (trainer/learning/lookahead.h)
  ControllerOptions controller;    // the online controller's margins
  ConvergenceOptions convergence;  // the convergence test (trainer/policies/convergence.h)

  // Throws InputError "<where>: <key> = <value>: <why>" on the first bad field.
  void Validate(const std::string& where) const;

  // The training file's tables and keys (common/name_value.h).
  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(aggregation));
    a->Visit(HHADP_NVP(learner));
    a->Visit(HHADP_NVP(table));
    a->Visit(HHADP_NVP(convergence));
    a->Section("problem", [this](auto* p) {
      p->Visit(HHADP_NVP(disturbance_levels));
      lookahead.Serialize(p);
    });
    a->Visit(HHADP_NVP(controller));
  }
};

// Defaults per scenario: groups tied to one notch (Case 1) aggregate
// distance × lead speed × notch × timer; per-group notches (Case 2) add every
// group's notch and timer, coarser bins, and a hash table.
TrainConfig DefaultTrainConfig(const Scenario& scenario);
TrainConfig ParseTrainConfig(const std::string& toml_text, const std::string& where,
                             const Scenario& scenario);
TrainConfig LoadTrainConfig(const std::string& path, const Scenario& scenario);
// The configuration as a training TOML file that ParseTrainConfig reads back exactly
// (what a coordinator sends its workers in the run announcement).
std::string TrainConfigToToml(const TrainConfig& config);

}  // namespace hhadp
