#pragma once
// A driving policy: maps the decision context to one notch per group. A small
// interface with many implementations: ADP table, Q table, LCS, ICS, schedule.
#include <memory>
#include <string>
#include <vector>

#include "common/brake_rules.h"
#include "common/group_model.h"

namespace hhadp {

class FullModel;
struct FullState;

struct DecisionContext {
  const GroupModel& model;  // the group-level model (look-ahead, limits)
  const BrakeRules& rules;
  const GroupState& state;  // group-level view of the train now
  const RuleState& rule_state;
  int epoch = 0;
  const std::vector<NotchAction>& allowed;  // legal joint actions now (never empty)
  // On a trip of the 220-vehicle model: that model and the train's full state (what a
  // controller with the whole train's state could use); null on the group model.
  const FullModel* full_model = nullptr;
  const FullState* full_state = nullptr;

  // Whether `a`'s notches are among the legal ones (the rules judge notches only).
  bool Allows(const NotchAction& a) const {
    for (const NotchAction& legal : allowed)
      if (legal.SameNotches(a, model.groups())) return true;
    return false;
  }
};

// Every locomotive's command at its envelope at its group's speed (a controlled dynamic
// brake held as high as it goes); nothing when the model holds F_max itself ("max").
inline void EnvelopeCommands(const DecisionContext& ctx, NotchAction& a) {
  if (!ctx.model.controlled_dynamic_brake()) return;
  const auto& tp = ctx.model.scenario().train;
  for (int g = 0; g < ctx.model.groups(); ++g)
    a.dynamic_brake_N[static_cast<size_t>(g)] =
        tp.dynamic_brake_envelope_N(ctx.state.speed_mps[static_cast<size_t>(g)]);
}

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  // Called before each trip.
  virtual void Reset() {}
  // Chosen action; must be one of ctx.allowed unless the policy wants the
  // simulator to report the rule it breaks (fixed schedules).
  virtual NotchAction Decide(const DecisionContext& ctx) = 0;
  // Decisions that fell back to a default rule (a state outside a table).
  virtual long fallbacks() const { return 0; }
  // True for a policy that decides from the full train's state (DecisionContext::
  // full_state) and so drives only trips of the full model.
  virtual bool needs_full_model() const { return false; }
};

// A fixed notch schedule: one action per epoch (the last one repeats).
class SchedulePolicy : public Policy {
 public:
  explicit SchedulePolicy(std::vector<NotchAction> per_epoch, std::string label = "schedule")
      : per_epoch_(std::move(per_epoch)), label_(std::move(label)) {}
  std::string name() const override { return label_; }
  NotchAction Decide(const DecisionContext& ctx) override {
    NotchAction a;
    if (!per_epoch_.empty())
      a = per_epoch_[std::min(per_epoch_.size() - 1, static_cast<size_t>(ctx.epoch))];
    EnvelopeCommands(ctx, a);  // a schedule has no dynamic-brake column
    return a;
  }

 private:
  std::vector<NotchAction> per_epoch_;
  std::string label_;
};

// Reads a schedule CSV: header `epoch,notch_g1,...,notch_gN` with the notch given
// as pressure reduction in kPa (0 = release); or `time_s,...` rows that hold until
// the next row. Throws InputError naming the file, line and column on bad input
// (unknown notch, wrong column count, unsorted rows).
std::vector<NotchAction> LoadScheduleCsv(const std::string& path, const Scenario& scenario);

}  // namespace hhadp
