#pragma once
// Algorithm 1 of the paper (ADP around post-decision states) and Q-learning, split
// into the two halves a distributed trainer needs:
//   SimulatePath      — one forward pass against a read-only table snapshot; a pure
//                       function of (problem, snapshot, path id, options);
//   ApplyObservations — the stepsize updates of that pass, in its order.
// Train() is the serial loop of the two: applying after every path is exactly
// Algorithm 1 (every decision of iteration n uses V̄^{n−1}).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/name_value.h"
#include "trainer/learning/learning_problem.h"
#include "trainer/learning/value_table.h"

namespace hhadp {

class DecisionMemo;

enum class Algorithm { kAdp, kQLearning };
enum class StepsizeRule {
  kHarmonic,  // α = a / (a + n' − 1), Eq (25)
  kOneOverN,  // α = 1 / n'
  kConstant,  // α = constant_alpha
  kBakf,      // bias-adjusted Kalman filter (George & Powell 2006)
};
enum class ExplorationRule {
  kVisitDecay,     // η = κ / n'(S, x), n' of the greedy post-decision cell (≥ 1)
  kEpsilonGreedy,  // η = ε fixed
  kNone,
};
// Value of a cell before its first observation (only the greedy choice reads it: the
// first update has α = 1 under every stepsize rule).
enum class InitialValueRule {
  kZero,       // V̄^0 = 0 (Algorithm 1 step 1)
  kHeuristic,  // LearningProblem::PriorValue_N2 (docs/LEARNING.md "Initial values")
};
// Behaviour policy of guided paths (docs/LEARNING.md "Guided paths"): on those paths
// the action taken is the guide's, not the greedy one (the observations are Algorithm
// 1's, v̂ = min_x C_t + V̄(S^x)); the guide's action must be a remaining candidate,
// otherwise the greedy action is taken.
enum class GuideRule {
  kNone,
  kLcs,  // common/rule_policies.h, tuned defaults
};
inline constexpr EnumNameTable<Algorithm, 2> kAlgorithmNames{
    {{Algorithm::kAdp, "adp"}, {Algorithm::kQLearning, "qlearning"}}};
constexpr const auto& EnumNames(Algorithm) {
  return kAlgorithmNames;
}
inline constexpr EnumNameTable<StepsizeRule, 4> kStepsizeNames{
    {{StepsizeRule::kHarmonic, "harmonic"},
     {StepsizeRule::kOneOverN, "one_over_n"},
     {StepsizeRule::kConstant, "constant"},
     {StepsizeRule::kBakf, "bakf"}}};
constexpr const auto& EnumNames(StepsizeRule) {
  return kStepsizeNames;
}
inline constexpr EnumNameTable<ExplorationRule, 3> kExplorationNames{
    {{ExplorationRule::kVisitDecay, "visit_decay"},
     {ExplorationRule::kEpsilonGreedy, "epsilon_greedy"},
     {ExplorationRule::kNone, "none"}}};
constexpr const auto& EnumNames(ExplorationRule) {
  return kExplorationNames;
}
inline constexpr EnumNameTable<InitialValueRule, 2> kInitialValueNames{
    {{InitialValueRule::kZero, "zero"}, {InitialValueRule::kHeuristic, "heuristic"}}};
constexpr const auto& EnumNames(InitialValueRule) {
  return kInitialValueNames;
}
inline constexpr EnumNameTable<GuideRule, 2> kGuideNames{
    {{GuideRule::kNone, "none"}, {GuideRule::kLcs, "lcs"}}};
constexpr const auto& EnumNames(GuideRule) {
  return kGuideNames;
}

struct LearnerOptions {
  Algorithm algorithm = Algorithm::kAdp;
  std::uint64_t iterations = 200000;  // paper: N = 2e5
  std::uint64_t seed = 1;
  // A new disturbance sample path every this many iterations (paper Case 2: 1000):
  // the disturbance of path p is keyed by (seed, p / resample_every).
  std::uint64_t resample_every = 1;
  StepsizeRule stepsize = StepsizeRule::kHarmonic;
  double harmonic_a = 5.0;  // paper: a = 5
  double constant_alpha = 0.1;
  ExplorationRule exploration = ExplorationRule::kVisitDecay;
  double kappa = 0.2;  // paper: κ = 0.2
  double epsilon = 0.05;
  InitialValueRule initial_value = InitialValueRule::kZero;
  // The first guided_paths iterations (path ids first_path_id ..) follow `guide`
  // instead of the greedy policy, with no exploration: a warm start of the table
  // with the values along the guide's trajectories (departure from Algorithm 1).
  GuideRule guide = GuideRule::kNone;
  std::uint64_t guided_paths = 0;
  // Not training-file keys (Serialize leaves them out): set by code, tests and benchmarks.
  std::uint64_t first_path_id = 0;   // path ids are first_path_id + iteration
  int moving_average_window = 1000;  // of the convergence curve
  // Memory for the decision memo of each training loop (trainer/learning/decision_memo.h):
  // an exact cache of the work at states that sample paths revisit. 0: off.
  std::uint64_t decision_memo_mb = 256;
  std::size_t decision_memo_bytes() const { return decision_memo_mb << 20; }
  void Validate() const;  // throws InputError naming the field

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(algorithm));
    a->Visit(HHADP_NVP(iterations));
    a->Visit(HHADP_NVP(seed));
    a->Visit(HHADP_NVP(resample_every));
    a->Visit(HHADP_NVP(stepsize));
    a->Visit(HHADP_NVP(harmonic_a));
    a->Visit(HHADP_NVP(constant_alpha));
    a->Visit(HHADP_NVP(exploration));
    a->Visit(HHADP_NVP(kappa));
    a->Visit(HHADP_NVP(epsilon));
    a->Visit(HHADP_NVP(initial_value));
    a->Visit(HHADP_NVP(guide));
    a->Visit(HHADP_NVP(guided_paths));
  }
};

// v̂ observed for a cell: ADP: (cell of S^x_{t−1}, v̂_t = min_x C_t + V̄(S^x_t));
// Q-learning: (cell of (s_{t−1}, x_{t−1}), C_{t−1} + min_x Q(s_t, x)).
struct Observation {
  std::uint64_t cell = 0;
  double value_N2 = 0.0;
  bool operator==(const Observation&) const = default;
};

struct PathResult {
  std::uint64_t path_id = 0;
  std::vector<Observation> observations;  // in epoch order
  double objective_N2 = 0.0;              // Σ C_t of the actions taken (w = 0 prediction, Eq 22)
  double penalty_N2 = 0.0;                // Σ penalties of the actions taken and of a late end
  double initial_value_N2 = 0.0;          // v̂_0: the table's estimate of V_0(S_0)
  int epochs = 0;
  int explored_steps = 0;     // decisions taken at random
  int guided_steps = 0;       // decisions taken by the guide (LearnerOptions::guide)
  int forced_violations = 0;  // decisions where no action was feasible
  bool arrived = false;
  double end_time_s = 0.0;
  std::vector<NotchAction> actions;  // taken per epoch (only with keep_actions)
};

// Stepsize α for the n'-th observation of a cell (n' ≥ 1, counting this one).
// BAKF reads and updates `bakf` with the error V̄^{n−1} − v̂^n.
double Stepsize(const LearnerOptions& options, std::uint32_t visits, BakfState* bakf, double error);
// Exploration probability at a state whose greedy cell has `greedy_visits` visits.
double ExplorationRate(const LearnerOptions& options, std::uint32_t greedy_visits);

// With `memo` (built for `problem`), decisions at states it holds reuse their
// candidates and look-ahead verdicts; the result is the same with or without it.
PathResult SimulatePath(const LearningProblem& problem, const TableReader& snapshot,
                        std::uint64_t path_id, const LearnerOptions& options,
                        bool keep_actions = false, DecisionMemo* memo = nullptr);
// Applies a path's observations in order: visits += 1, V̄ ← (1 − α) V̄ + α v̂ (Algorithm
// 1 step 11); a cell seen twice in one path is updated twice. Bumps the version once.
void ApplyObservations(ValueTable& table, const PathResult& result, const LearnerOptions& options);
// Applies observations merged per cell (wire::ObservationBatch::merged_*): cell i as
// counts[i] observations of values[i], one after the other, each with its own stepsize.
// Visit counts grow as with the observations themselves; the version is not bumped.
void ApplyMergedObservations(ValueTable& table, std::span<const std::uint64_t> cells,
                             std::span<const double> values, std::span<const std::uint32_t> counts,
                             const LearnerOptions& options);

// The table's greedy estimate of V_0(S_0) (ADP: min_x C_0 + V̄(S^x_0); Q: min_x Q(s_0, x)).
double InitialValue(const LearningProblem& problem, const TableReader& table,
                    const LearnerOptions& options);
// Cells the table needs for this problem and algorithm.
std::uint64_t TableCells(const LearningProblem& problem, Algorithm algorithm);

struct TrainingProgress {
  std::uint64_t iteration = 0;  // completed
  double objective_N2 = 0.0;    // of the last path
  double moving_average_N2 = 0.0;
  double elapsed_s = 0.0;
  std::uint64_t cells_touched = 0;
};
// Called every `every` iterations; return false to stop early.
struct ProgressCallback {
  std::uint64_t every = 1000;
  std::function<bool(const TrainingProgress&)> fn;
};

struct TrainingSummary {
  std::uint64_t iterations = 0;
  double wall_time_s = 0.0;
  double paths_per_s = 0.0;
  double epochs_per_s = 0.0;
  std::vector<double> objective_N2;       // per iteration (Σ C_t of the path)
  std::vector<double> moving_average_N2;  // trailing mean over the window
  std::uint64_t explored_steps = 0;
  std::uint64_t forced_violations = 0;
  std::uint64_t cells_touched = 0;
  std::uint64_t table_cells = 0;
  std::size_t table_bytes = 0;
  double bytes_per_entry = 0.0;
  bool dense = true;
  std::uint64_t version = 0;
  double initial_value_N2 = 0.0;  // InitialValue() after training
  // The decision memo (trainer/learning/decision_memo.h): lookups, those it answered, its memory
  // at the end, and whether it stayed on.
  std::uint64_t memo_lookups = 0;
  std::uint64_t memo_hits = 0;
  std::size_t memo_bytes = 0;
  bool memo_active = false;
  std::string Format() const;
};

TrainingSummary Train(const LearningProblem& problem, const LearnerOptions& options,
                      ValueTable& table, const ProgressCallback& progress = {});

}  // namespace hhadp
