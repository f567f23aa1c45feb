#include "trainer/learning/learning_problem.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/error.h"
#include "common/random.h"
#include "common/rule_policies.h"
#include "common/simulator.h"
#include "trainer/learning/train_config.h"

namespace hhadp {

namespace {
// The scenario as the learner sees it: with aggregation.tie_groups, one notch for all
// groups (the scenario's hash is kept: tables still belong to the scenario file).
Scenario LearnerView(const Scenario& scenario, const AggregationConfig& aggregation) {
  Scenario s = scenario;
  if (aggregation.tie_groups) s.rules.same_notch_all_groups = true;
  return s;
}
}  // namespace

LearningProblem::LearningProblem(const Scenario& original, const AggregationConfig& aggregation,
                                 const LookaheadOptions& lookahead,
                                 const ControllerOptions& controller)
    : model_(LearnerView(original, aggregation)),
      rules_(model_.scenario().rules, model_.scenario().train.groups(),
             static_cast<int>(model_.scenario().brake.notches_kPa.size()),
             model_.scenario().trip.decision_step_s),
      aggregation_(aggregation, model_.scenario()),
      lookahead_(model_, lookahead),
      controller_(controller),
      controller_lookahead_(controller.speed_margin_kmh != lookahead.speed_margin_kmh ||
                                    controller.arrival_margin_s != lookahead.arrival_margin_s
                                ? std::make_unique<Lookahead>(model_, controller.Guard(lookahead))
                                : nullptr),
      horizon_(model_.scenario().epochs()),
      route_m_(model_.scenario().trip.route_length_m),
      w_max_(model_.scenario().trip.disturbance_max_mps2),
      penalty_N2_(model_.scenario().trip.violation_penalty_N2) {
  const int n = model_.groups();
  const int notches = static_cast<int>(model_.scenario().brake.notches_kPa.size());
  action_count_ = 1;
  if (model_.scenario().rules.same_notch_all_groups)
    action_count_ = notches;
  else
    for (int g = 0; g < n; ++g) action_count_ *= notches;
  db_options_ = static_cast<int>(aggregation_.dynamic_brake_levels().size());
  action_count_ *= std::max(1, db_options_);
  if (db_options_ > 0) {
    // The release-trap check eases the dynamic brake only as far as the lowest choice.
    const double least = aggregation_.dynamic_brake_levels().front() * n *
                         model_.scenario().train.rheostatic_brake_max_N;
    lookahead_.set_least_dynamic_brake_N(least);
    if (controller_lookahead_) controller_lookahead_->set_least_dynamic_brake_N(least);
  }
  const MatZN& map = model_.disturbance_map();
  for (int g = 0; g < n; ++g) {
    double gain = 0.0;
    for (int j = 0; j < n; ++j) gain += map(n - 1 + g, j) * w_max_;
    worst_gain_mps_[static_cast<size_t>(g)] = std::max(0.0, gain);
  }
}

LearningProblem::LearningProblem(const Scenario& scenario, const TrainConfig& config)
    : LearningProblem(scenario, config.aggregation, config.lookahead, config.controller) {
  set_disturbance_levels(config.disturbance_levels);
}

void LearningProblem::set_disturbance_levels(int levels) {
  if (levels < 0 || levels > 16)
    throw InputError(fmt::format("disturbance_levels = {}: must be in 0..16", levels));
  levels_ = levels;
}

VecN LearningProblem::Disturbance(std::uint64_t seed, std::uint64_t path, int epoch) const {
  const int n = model_.groups();
  if (levels_ == 0) return DrawDisturbance(scenario(), n, seed, path, epoch);
  VecN w = VecN::Zero(n);
  if (levels_ == 1 || w_max_ <= 0.0) return w;
  const RandomStream stream(seed, path, Stream::kDisturbance);
  for (int g = 0; g < n; ++g) {
    const double u =
        stream.Uniform(static_cast<std::uint64_t>(epoch), static_cast<std::uint64_t>(g));
    const int k = std::min(levels_ - 1, static_cast<int>(u * levels_));
    w(g) = w_max_ * k / (levels_ - 1);
  }
  return w;
}

std::vector<VecN> LearningProblem::DisturbanceOutcomes() const {
  HHADP_CHECK(levels_ >= 1, "a discretized disturbance (levels >= 1)");
  const int n = model_.groups();
  const int per = (levels_ == 1 || w_max_ <= 0.0) ? 1 : levels_;
  int total = 1;
  for (int g = 0; g < n; ++g) total *= per;
  std::vector<VecN> out;
  for (int code = 0; code < total; ++code) {
    VecN w = VecN::Zero(n);
    int c = code;
    for (int g = 0; g < n; ++g) {
      const int k = c % per;
      c /= per;
      w(g) = per == 1 ? 0.0 : w_max_ * k / (per - 1);
    }
    out.push_back(w);
  }
  return out;
}

double LearningProblem::LatenessCost_N2(const GroupState& s) const {
  const double remaining = std::max(0.0, route_m_ - s.distance_m);
  return penalty_N2_ * (1.0 + remaining / route_m_);
}

void LearningProblem::EvaluateCandidates(const GroupState& s, const RuleState& rs, int epoch,
                                         std::vector<NotchAction>& allowed,
                                         std::vector<Candidate>& out, bool with_lookahead) const {
  Evaluate(s, rs, epoch, allowed, out, with_lookahead ? &lookahead_ : nullptr, 0.0);
}

void LearningProblem::KeepWhenNoneSafe(const Lookahead& guard, const std::vector<Candidate>& c,
                                       size_t count, std::vector<Lookahead::Verdict>& verdicts,
                                       std::vector<char>& keep) {
  verdicts.resize(count);
  for (size_t i = 0; i < count; ++i) verdicts[i] = guard.Check(c[i].post, c[i].rules);
  Lookahead::KeepWhenNoneSafe(verdicts, keep);
  // An overspeed predicted whatever is done, with a controlled dynamic brake: brake with
  // the strongest dynamic-brake choice kept (the air notch stays free).
  int strongest = -1;
  for (size_t i = 0; i < count; ++i)
    if (keep[i] && verdicts[i].overspeed)
      strongest = std::max(strongest, static_cast<int>(c[i].action.dynamic_brake_option));
  if (strongest <= 0) return;
  for (size_t i = 0; i < count; ++i)
    if (keep[i] && verdicts[i].overspeed && c[i].action.dynamic_brake_option != strongest)
      keep[i] = 0;
}

void LearningProblem::EvaluateControllerCandidates(const GroupState& s, const RuleState& rs,
                                                   int epoch, std::vector<NotchAction>& allowed,
                                                   std::vector<Candidate>& out) const {
  const double extra_kmh =
      controller_lookahead().options().speed_margin_kmh - lookahead_.options().speed_margin_kmh;
  Evaluate(s, rs, epoch, allowed, out, &controller_lookahead(),
           kmh_to_mps(std::max(0.0, extra_kmh)));
}

void LearningProblem::Evaluate(const GroupState& s, const RuleState& rs, int epoch,
                               std::vector<NotchAction>& allowed, std::vector<Candidate>& out,
                               const Lookahead* guard, double extra_margin_mps) const {
  rules_.Enumerate(rs, s.time_s, s.speed_mps, allowed);
  ExpandDynamicBrake(s, allowed);
  if (out.size() < allowed.size()) out.resize(allowed.size());
  const int n = model_.groups();
  double gain = 0.0;
  for (int g = 0; g < n; ++g) gain = std::max(gain, worst_gain_mps_[static_cast<size_t>(g)]);
  const bool last_epoch = epoch + 1 >= horizon_;
  // Shared predictions: ExpandDynamicBrake lays the choices of each air action out in
  // one block of K; the choice in force (or the first) is traced, the others follow it.
  const auto k_options = static_cast<size_t>(std::max(1, db_options_));
  const bool shared = db_options_ > 1 && aggregation_.config().dynamic_brake_prediction ==
                                             DynamicBrakePrediction::kShared;
  const size_t traced = s.dynamic_brake_option < k_options ? s.dynamic_brake_option : 0;
  thread_local GroupModel::PredictionTrace trace;  // large: one per thread, reused
  size_t feasible = 0;
  for (size_t j = 0; j < allowed.size(); ++j) {
    // Within each block, the traced choice first.
    const size_t block = j - j % k_options;
    const size_t k = j % k_options;
    const size_t i = !shared ? j : block + (k == 0 ? traced : (k <= traced ? k - 1 : k));
    Candidate& c = out[i];
    c.action = allowed[i];
    const StepOutcome o = !shared               ? model_.Predict(s, c.action, c.post)  // Eq (22)
                          : i == block + traced ? model_.Predict(s, c.action, c.post, &trace)
                                                : model_.PredictVariant(trace, c.action, c.post);
    c.rules = rs;
    rules_.Advance(c.rules, c.action, s.time_s);
    c.terminal = c.post.distance_m >= route_m_;
    c.cell = c.terminal ? 0 : aggregation_.Index(c.post, c.rules, epoch + 1);
    c.step_cost_N2 = o.cost_N2;
    c.cost_N2 = o.cost_N2;
    const bool overspeed = o.min_speed_margin_mps - gain < 0.0;
    const bool too_close = o.min_speed_margin_mps - gain < extra_margin_mps;
    const bool late = last_epoch && !c.terminal;
    c.feasible = !overspeed && !late && !o.stalled;
    c.cost_N2 += penalty_N2_ * ((overspeed ? 1 : 0) + (late ? 1 : 0) + (o.stalled ? 1 : 0));
    c.lookahead_safe = true;
    c.close_to_limit = too_close;
    feasible += c.feasible ? 1 : 0;
  }
  size_t count = allowed.size();
  // Stable compaction keeps the enumeration order (deterministic ties).
  auto keep = [&](auto&& pred) {
    size_t k = 0;
    for (size_t i = 0; i < count; ++i)
      if (pred(out[i])) {
        if (k != i) out[k] = out[i];
        ++k;
      }
    count = k;
  };
  if (feasible > 0 && feasible < count) keep([](const Candidate& c) { return c.feasible; });
  if (extra_margin_mps > 0.0 && count > 1 && feasible > 0) {
    size_t clear = 0;
    for (size_t i = 0; i < count; ++i) clear += out[i].close_to_limit ? 0 : 1;
    if (clear > 0 && clear < count) keep([](const Candidate& c) { return !c.close_to_limit; });
  }
  if (guard != nullptr && feasible > 0 && guard->options().enabled && count > 1) {
    size_t safe = 0;
    for (size_t i = 0; i < count; ++i) {
      Candidate& c = out[i];
      c.lookahead_safe = c.terminal || guard->Safe(c.post, c.rules);
      safe += c.lookahead_safe ? 1 : 0;
    }
    if (safe > 0 && safe < count) {
      keep([](const Candidate& c) { return c.lookahead_safe; });
    } else if (safe == 0) {
      // None is safe: keep the ones that still run fastest.
      std::vector<Lookahead::Verdict> verdicts;
      std::vector<char> kept;
      KeepWhenNoneSafe(*guard, out, count, verdicts, kept);
      size_t k = 0;
      keep([&](const Candidate&) { return kept[k++] != 0; });
    }
  }
  out.resize(count);
}

double LearningProblem::prior_cost_per_m_N2() const {
  std::call_once(prior_once_, [this] {
    // The paper's LCS, or with a controlled dynamic brake the fence rule.
    RulePolicy lcs(model_.controlled_dynamic_brake() ? RuleKind::kLcsFence : RuleKind::kLcs,
                   RulePolicyOptions{});
    TripOptions o;
    o.seed = scenario().trip.seed;
    o.path_id = 0;
    o.keep_records = false;
    const TripSummary s = RunTrip(model_, lcs, o);
    prior_per_m_N2_ = s.objective_N2 / std::max(1.0, route_m_);
    GroupState start = model_.InitialState();
    start.time_s = 0.0;
    const double at_limit_s = scenario().trip.trip_time_s - aggregation_.TimeSlack_s(start);
    prior_pace_ = s.arrived && s.arrival_time_s > 0.0
                      ? std::clamp(at_limit_s / s.arrival_time_s, 0.1, 1.0)
                      : 1.0;
  });
  return prior_per_m_N2_;
}

double LearningProblem::PriorValue_N2(const GroupState& post) const {
  const double remaining = std::max(0.0, route_m_ - post.distance_m);
  double v = prior_cost_per_m_N2() * remaining;
  const double left_s = scenario().trip.trip_time_s - post.time_s;
  const double at_limit_s = left_s - aggregation_.TimeSlack_s(post);
  if (left_s * prior_pace_ < at_limit_s) v += 2.0 * penalty_N2_;
  return v;
}

int LearningProblem::ActionCode(const NotchAction& a) const {
  const int notches = static_cast<int>(scenario().brake.notches_kPa.size());
  const int db = std::max(1, db_options_);
  if (scenario().rules.same_notch_all_groups) return a.notch[0] * db + a.dynamic_brake_option;
  int code = 0;
  for (int g = model_.groups(); g-- > 0;) code = code * notches + a.notch[static_cast<size_t>(g)];
  return code * db + a.dynamic_brake_option;
}

NotchAction LearningProblem::ActionOfCode(int code) const {
  const int notches = static_cast<int>(scenario().brake.notches_kPa.size());
  const int db = std::max(1, db_options_);
  NotchAction a;
  a.dynamic_brake_option = static_cast<std::uint8_t>(code % db);
  code /= db;
  for (int g = 0; g < model_.groups(); ++g) {
    const int k = scenario().rules.same_notch_all_groups ? code : code % notches;
    a.notch[static_cast<size_t>(g)] = static_cast<std::uint8_t>(k);
    if (!scenario().rules.same_notch_all_groups) code /= notches;
  }
  return a;
}

void LearningProblem::ExpandDynamicBrake(const GroupState& s,
                                         std::vector<NotchAction>& allowed) const {
  if (db_options_ == 0) return;
  const auto& levels = aggregation_.dynamic_brake_levels();
  const double f_max = scenario().train.rheostatic_brake_max_N;
  const auto& damping = scenario().baselines.fence_mode_damping_Ns_per_m;
  // One fence per level; the commands depend on the state only, not on the notch.
  const FenceFrame frame = MakeFenceFrame(model_, s, damping);
  std::array<NotchAction, 32> fence{};
  for (int k = 0; k < db_options_; ++k) {
    FenceCommands(frame, levels[static_cast<size_t>(k)] * f_max, /*keep_total=*/true, fence[k]);
    fence[k].dynamic_brake_option = static_cast<std::uint8_t>(k);
  }
  const size_t base = allowed.size();
  const auto k_options = static_cast<size_t>(db_options_);
  allowed.resize(base * k_options);
  // In place, from the back: entry i moves to i·K .. i·K + K − 1.
  for (size_t i = base; i-- > 0;) {
    const NotchAction air = allowed[i];
    for (size_t k = k_options; k-- > 0;) {
      NotchAction& a = allowed[i * k_options + k];
      a = air;
      a.dynamic_brake_N = fence[k].dynamic_brake_N;
      a.dynamic_brake_option = fence[k].dynamic_brake_option;
    }
  }
}

std::uint64_t LearningProblem::q_cells() const {
  const std::uint64_t a = static_cast<std::uint64_t>(action_count_);
  if (aggregation_.size() > std::numeric_limits<std::uint64_t>::max() / a)
    throw InputError("Q table: more than 2^64 cells; use wider bins");
  return aggregation_.size() * a;
}

}  // namespace hhadp
