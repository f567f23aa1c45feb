#pragma once
// Exact dynamic program over the aggregated model (MODEL.md §7), the oracle that
// proves ADP converges to the optimum on a small instance.
//
// The aggregated MDP, precisely:
//  - States are the aggregation cells of post-decision states (Eq 22). The cell must
//    include the epoch with width 1, so that the MDP is layered in time (acyclic).
//  - Each reachable cell c has a representative state rep(c) = (GroupState,
//    RuleState): the first state mapped to c in a breadth-first enumeration from
//    S_0 that visits the outcomes and candidates in their fixed order.
//  - The disturbance is discretized: w_g uniform on L levels {0, …, w_max},
//    independent per group (LearningProblem::set_disturbance_levels), L^n outcomes
//    of equal probability.
//  - From c, outcome w gives the pre-decision state S = Eq 23 (rep(c), w); if S has
//    arrived its value is 0, at epoch N it pays the lateness cost; otherwise the
//    choices are LearningProblem::EvaluateCandidates(S) (legal, feasibility-filtered
//    actions), each with cost C (w = 0 prediction, with penalties) and next cell
//    agg(S^x) (value 0 when the prediction reaches the route).
//  - Bellman: V(c) = E_w[ min_x C(S, x) + V(c') ], V_0(S_0) = min_x C(S_0, x) + V(c').
// Training ADP with LearningProblem::set_mdp(mdp) snaps every post-decision state to
// rep(cell) before the disturbance, so ADP samples exactly this MDP.
#include <cstdint>
#include <functional>
#include <memory>
#include <unordered_map>
#include <vector>

#include "trainer/learning/learning_problem.h"
#include "trainer/learning/value_table.h"

namespace hhadp {

struct MdpState {
  GroupState state;  // post-decision representative
  RuleState rules;
  int epoch = 0;  // epoch of the next decision
  std::uint64_t cell = 0;
};

struct MdpOptions {
  std::uint64_t max_states = 2'000'000;  // InputError beyond (instance too large)
  // Called every `progress_every` expanded states with (expanded, reached so far).
  std::uint64_t progress_every = 1000;
  std::function<void(std::size_t expanded, std::size_t reached)> progress;
};

class AggregatedMdp {
 public:
  struct Choice {
    double cost_N2 = 0.0;
    std::int64_t next = -1;  // index of the next state, −1 = terminal (V = 0)
    std::uint64_t cell = 0;
  };
  struct Outcome {
    double probability = 0.0;
    bool terminal = false;           // pre-decision state arrived or late
    double terminal_value_N2 = 0.0;  // 0 (arrived) or the lateness cost
    std::uint32_t first_choice = 0;
    std::uint32_t choices = 0;
  };

  // Enumerates the reachable MDP (the problem's disturbance levels must be ≥ 1).
  static std::shared_ptr<AggregatedMdp> Build(const LearningProblem& problem,
                                              const MdpOptions& options = {});

  std::size_t size() const { return states_.size(); }
  const MdpState& state(std::size_t i) const { return states_[i]; }
  // rep(cell); throws std::logic_error for a cell the enumeration never reached.
  const MdpState& Representative(std::uint64_t cell) const;
  std::int64_t Find(std::uint64_t cell) const;  // −1 if not reached
  std::size_t transitions() const { return choices_.size(); }

  // Optimal values by backward induction (layered by epoch): V per state and V_0(S_0).
  struct Solution {
    std::vector<double> value_N2;  // per state
    double initial_value_N2 = 0.0;
    std::size_t initial_choice = 0;  // index into root choices
  };
  Solution Solve() const;
  // Exact expected cost of the policy that is greedy w.r.t. `table` (argmin of
  // C + V̄(c'), first minimum, as SimulatePath's exploitation step).
  double EvaluateGreedy(const TableReader& table) const;
  // Writes the optimal values into a table (cells of reached states).
  void Export(const Solution& solution, ValueTable& table) const;

 private:
  std::vector<MdpState> states_;
  std::unordered_map<std::uint64_t, std::int64_t> index_;
  std::vector<std::uint32_t> first_outcome_;  // per state, outcomes_[first .. first + per)
  std::uint32_t outcomes_per_state_ = 1;
  std::vector<Outcome> outcomes_;
  std::vector<Choice> choices_;
  std::vector<Choice> root_;  // choices at S_0
};

}  // namespace hhadp
