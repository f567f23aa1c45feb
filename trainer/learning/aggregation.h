#pragma once
// State aggregation for the lookup-table value function (MODEL.md §6, paper
// "Post-decision state variable" and Remark 3): maps a post-decision state S^x_t
// (Eq 22: GroupState after Predict, RuleState after Advance, the next epoch) to
// one cell of a mixed-radix table. Which features enter and their bin widths come
// from the [aggregation] table of a training file (see docs/LEARNING.md).
//
// Every axis is a set of uniform bins [lo + k·width, lo + (k+1)·width), clamped at
// both ends (a value below lo falls in bin 0, above the top in the last bin), or a
// categorical axis (notch index). Internally all quantities are SI; export converts
// to the units named in the axis description.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/brake_rules.h"
#include "common/enum_names.h"
#include "common/group_model.h"
#include "common/name_value.h"
#include "common/scenario.h"

namespace hhadp {

enum class Feature : std::uint8_t {
  kEpoch,         // decision epoch of the next decision (t+1 for S^x_t)
  kDistance,      // lead head travelled, m
  kGroupSpeed,    // speed of one group (group 0 = lead), m/s
  kNotch,         // notch in force for one group (categorical)
  kRuleTimer,     // per group: applied → time since the last change, clamped at τ;
                  // released → time since the last braked epoch, clamped at σ (s)
  kTimeSlack,     // remaining trip time minus the time the rest of the route takes at
                  // the speed limit over the train: (T − t) − Σ ds / v_lim, s
  kDynamicBrake,  // the learner's dynamic-brake choice in force (categorical; controlled
                  // dynamic brake only)
};
inline constexpr EnumNameTable<Feature, 7> kFeatureNames{
    {{Feature::kEpoch, "epoch"},
     {Feature::kDistance, "distance"},
     {Feature::kGroupSpeed, "speed"},
     {Feature::kNotch, "notch"},
     {Feature::kRuleTimer, "timer"},
     {Feature::kTimeSlack, "slack"},
     {Feature::kDynamicBrake, "dynamic_brake"}}};
constexpr const auto& EnumNames(Feature) {
  return kFeatureNames;
}

// How LearningProblem predicts the dynamic-brake choices that share an air action:
// each in full, or one in full and the others from it (GroupModel::PredictVariant).
enum class DynamicBrakePrediction { kExact, kShared };
inline constexpr EnumNameTable<DynamicBrakePrediction, 2> kDynamicBrakePredictionNames{
    {{DynamicBrakePrediction::kExact, "exact"}, {DynamicBrakePrediction::kShared, "shared"}}};
constexpr const auto& EnumNames(DynamicBrakePrediction) {
  return kDynamicBrakePredictionNames;
}

// The [aggregation] settings of a training file. A width of 0 switches a feature off.
struct AggregationConfig {
  int epoch_width = 0;              // epochs per bin
  double distance_width_m = 100.0;  // lead head distance bins
  double speed_width_kmh = 0.5;     // group speed bins
  double speed_min_kmh = 30.0;      // bins cover [min, max]; values outside are clamped
  double speed_max_kmh = 85.0;
  bool notch = true;           // notch per group (per train when groups are tied)
  double timer_width_s = 2.0;  // rule timer bins
  // Time slack bins over [slack_min_s, slack_max_s] (0 = off): makes lateness
  // attributable without the epoch axis (docs/LEARNING.md "Time slack").
  double slack_width_s = 0.0;
  double slack_min_s = -20.0;
  double slack_max_s = 120.0;
  // The learner gives every group the same notch (a restriction of the policy class,
  // not of the scenario): LearningProblem sees the scenario with
  // rules.same_notch_all_groups = true, so the groups' rule states stay identical and
  // one notch and one timer axis describe them (docs/LEARNING.md "Tied groups").
  bool tie_groups = false;
  // With train.dynamic_brake = "controlled": the learner's dynamic-brake choices, as
  // base levels (fractions of F_max) that each epoch's action pairs with the air notch.
  // The total n·base is split among the locomotives as close as the envelopes allow to
  // the fence (base plus the group's line force minus the train's mean) plus the damper
  // of the scenario's baselines.fence_mode_damping_Ns_per_m on the group chain's slowest
  // modes (FenceFrame; FenceCommands with keep_total): lcs_fence_damped's targets. The
  // choice in force is a categorical axis (docs/LEARNING.md "Distributed power").
  std::vector<double> dynamic_brake_levels = {0.2, 0.3, 0.4, 0.5, 0.7, 1.0};
  // "shared": per air action, the choice in force (or the first) is predicted in full
  // and the others from its sub-steps by the linear response to their difference in
  // dynamic-brake force (docs/LEARNING.md "Shared predictions"); "exact": each in full.
  DynamicBrakePrediction dynamic_brake_prediction = DynamicBrakePrediction::kExact;

  void Validate(const std::string& where) const;  // throws InputError naming the key

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(epoch_width));
    a->Visit(HHADP_NVP(distance_width_m));
    a->Visit(HHADP_NVP(speed_width_kmh));
    a->Visit(HHADP_NVP(speed_min_kmh));
    a->Visit(HHADP_NVP(speed_max_kmh));
    a->Visit(HHADP_NVP(notch));
    a->Visit(HHADP_NVP(timer_width_s));
    a->Visit(HHADP_NVP(slack_width_s));
    a->Visit(HHADP_NVP(slack_min_s));
    a->Visit(HHADP_NVP(slack_max_s));
    a->Visit(HHADP_NVP(tie_groups));
    a->Visit(HHADP_NVP(dynamic_brake_levels));
    a->Visit(HHADP_NVP(dynamic_brake_prediction));
  }
};

struct Axis {
  Feature feature = Feature::kEpoch;
  int index = 0;       // group the axis reads
  double lo = 0.0;     // SI
  double width = 1.0;  // SI
  std::uint32_t bins = 1;
  double cap = 0.0;            // timers: τ (applied) or σ (released) clamp; unused otherwise
  std::vector<double> levels;  // dynamic brake: the choices' base levels
  std::string name() const;    // e.g. "speed_g1", "timer_g1"
  std::string unit() const;    // export unit: "epoch", "m", "km/h", "kN", "kPa", "s"
  // Bin edges in the export unit (bins + 1 values); notch axes give the notch values.
  std::vector<double> edges_export(const Scenario& scenario) const;
};

class Aggregation {
 public:
  Aggregation(const AggregationConfig& config, const Scenario& scenario);

  // Cell of a post-decision state: `state` after Predict (time = t+Δt), `rules`
  // after Advance at t, `epoch` = t+1. Also used for pre-decision states (Q-learning).
  std::uint64_t Index(const GroupState& state, const RuleState& rules, int epoch) const;
  // Time slack of a state (Feature::kTimeSlack), s; positive = ahead of the limit run.
  double TimeSlack_s(const GroupState& state) const;
  // Bin per axis of a state (same order as axes()).
  void Bins(const GroupState& state, const RuleState& rules, int epoch,
            std::vector<std::uint32_t>& bins) const;
  std::uint64_t Compose(const std::vector<std::uint32_t>& bins) const;
  std::vector<std::uint32_t> Decompose(std::uint64_t cell) const;

  const std::vector<Axis>& axes() const { return axes_; }
  const AggregationConfig& config() const { return config_; }
  std::uint64_t size() const { return size_; }  // total cells (product of bins)
  bool per_group_rules() const { return per_group_rules_; }
  // The learner's dynamic-brake choices (empty unless the dynamic brake is controlled).
  const std::vector<double>& dynamic_brake_levels() const { return db_levels_; }
  // Self-describing description (axes with names, units, edges) for export and for
  // checking that a loaded table was built with this aggregation.
  nlohmann::json Describe(const Scenario& scenario) const;
  std::string Signature(const Scenario& scenario) const;  // Describe() dumped compactly
  std::string Summary() const;  // one line: "epoch(138) x speed_g1(110) x ... = N cells"

 private:
  std::uint32_t Bin(const Axis& a, const GroupState& s, const RuleState& r, int epoch) const;
  void BuildTimeToGoAtLimit(const Scenario& scenario);

  AggregationConfig config_;
  std::vector<Axis> axes_;
  std::vector<std::uint64_t> stride_;
  std::uint64_t size_ = 1;
  bool per_group_rules_ = true;
  std::vector<double> db_levels_;
  double hold_cap_s_ = 0.0;  // τ
  double fill_cap_s_ = 0.0;  // σ
  // Time slack: T, and the time at the limit from distance k·slack_step_m_ to the route end.
  double trip_time_s_ = 0.0;
  double slack_step_m_ = 10.0;
  std::vector<double> time_to_go_at_limit_s_;
};

}  // namespace hhadp
