#include "trainer/learning/learner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include <fmt/format.h>

#include "common/error.h"
#include "common/random.h"
#include "common/rule_policies.h"
#include "trainer/learning/decision_memo.h"
#include "trainer/learning/exact_dp.h"

namespace hhadp {
namespace {

constexpr double kBakfNuTarget = 0.05;  // McClain target of BAKF's bias/variance smoothing

}  // namespace

void LearnerOptions::Validate() const {
  auto fail = [](const std::string& key, double v, const char* why) {
    throw InputError(fmt::format("learner.{} = {}: {}", key, v, why));
  };
  if (iterations < 1) fail("iterations", static_cast<double>(iterations), "must be >= 1");
  if (resample_every < 1)
    fail("resample_every", static_cast<double>(resample_every), "must be >= 1");
  if (!(harmonic_a > 0)) fail("harmonic_a", harmonic_a, "must be > 0");
  if (!(constant_alpha > 0 && constant_alpha <= 1))
    fail("constant_alpha", constant_alpha, "must be in (0, 1]");
  if (!(kappa >= 0 && kappa <= 1)) fail("kappa", kappa, "must be in [0, 1]");
  if (!(epsilon >= 0 && epsilon <= 1)) fail("epsilon", epsilon, "must be in [0, 1]");
  if (guide == GuideRule::kNone && guided_paths > 0)
    fail("guided_paths", static_cast<double>(guided_paths), "needs learner.guide (e.g. \"lcs\")");
  if (moving_average_window < 1)
    fail("moving_average_window", moving_average_window, "must be >= 1");
  if (decision_memo_mb > 65536)
    fail("decision_memo_mb", static_cast<double>(decision_memo_mb), "must be in [0, 65536]");
}

double Stepsize(const LearnerOptions& o, std::uint32_t n, BakfState* bakf, double error) {
  const double nd = std::max(1.0, static_cast<double>(n));
  switch (o.stepsize) {
    case StepsizeRule::kHarmonic:
      return o.harmonic_a / (o.harmonic_a + nd - 1.0);  // Eq (25)
    case StepsizeRule::kOneOverN:
      return 1.0 / nd;
    case StepsizeRule::kConstant:
      return n <= 1 ? 1.0 : o.constant_alpha;
    case StepsizeRule::kBakf: {
      HHADP_CHECK(bakf != nullptr, "BAKF needs per-cell state (TableOptions::bakf)");
      // George & Powell (2006), Powell ADP §11.4: with ε = V̄^{n−1} − v̂^n,
      //   β̄ ← (1−ν) β̄ + ν ε,  δ̄ ← (1−ν) δ̄ + ν ε²,  σ̄² = (δ̄ − β̄²) / (1 + λ),
      //   α = 1 − σ̄² / δ̄,     λ ← (1−α)² λ + α²,     ν ← ν / (1 + ν − ν̄) (McClain).
      if (n <= 1) {
        *bakf = BakfState{};
        bakf->lambda = 1.0;  // α_1 = 1
        return 1.0;
      }
      BakfState& b = *bakf;
      b.nu = b.nu / (1.0 + b.nu - kBakfNuTarget);
      b.bias = (1.0 - b.nu) * b.bias + b.nu * error;
      b.sq_error = (1.0 - b.nu) * b.sq_error + b.nu * error * error;
      double alpha = 1.0 / nd;
      if (b.sq_error > 0.0) {
        const double var = std::max(0.0, b.sq_error - b.bias * b.bias) / (1.0 + b.lambda);
        alpha = 1.0 - var / b.sq_error;
      }
      alpha = std::clamp(alpha, 1.0 / nd, 1.0);  // never slower than 1/n
      b.lambda = (1.0 - alpha) * (1.0 - alpha) * b.lambda + alpha * alpha;
      return alpha;
    }
  }
  return 1.0;
}

double ExplorationRate(const LearnerOptions& o, std::uint32_t greedy_visits) {
  switch (o.exploration) {
    case ExplorationRule::kVisitDecay:
      return o.kappa / std::max(1.0, static_cast<double>(greedy_visits));
    case ExplorationRule::kEpsilonGreedy:
      return o.epsilon;
    case ExplorationRule::kNone:
      return 0.0;
  }
  return 0.0;
}

std::uint64_t TableCells(const LearningProblem& problem, Algorithm algorithm) {
  return algorithm == Algorithm::kAdp ? problem.aggregation().size() : problem.q_cells();
}

namespace {

// Scratch of one path (sized once, reused every epoch: no allocation in the loop).
struct Workspace {
  std::vector<NotchAction> allowed;
  std::vector<Candidate> candidates;
  std::vector<double> score;
  std::vector<signed char> safe;             // look-ahead verdict per candidate: −1 not asked yet
  std::vector<size_t> kept;                  // indices the look-ahead filter keeps
  std::vector<Lookahead::Verdict> verdicts;  // full verdicts when no candidate is safe
  std::vector<char> fallback;                // candidates kept when none is safe
  std::vector<std::pair<double, size_t>> by_gap;  // guided step: candidates by gap
  // This decision's actions and candidates: the two above, or a memo entry's.
  const std::vector<NotchAction>* actions = &allowed;
  const std::vector<Candidate>* cand = &candidates;
  Workspace() {
    allowed.reserve(81);
    candidates.reserve(81);
    score.reserve(81);
    safe.reserve(81);
    kept.reserve(81);
    by_gap.reserve(81);
  }
  Workspace(const Workspace&) = delete;  // the views point into this one
  Workspace& operator=(const Workspace&) = delete;
};

// The rule look-ahead filter of LearningProblem::EvaluateCandidates, applied lazily:
// the filter keeps the safe candidates if any is safe, else all of them. The greedy
// choice (first minimum in enumeration order over the kept ones) asks the guard only
// for the best-scored candidates until one is safe, which gives the same choice and
// the same v̂ as filtering first; exploration and the guide need the whole kept set.
class LazyGuard {
 public:
  // With a memo entry, the verdicts it already holds are taken from it.
  LazyGuard(const LearningProblem& p, Workspace& ws, const DecisionMemo::Entry* memo)
      : p_(p), ws_(ws), applies_(p.LookaheadApplies(*ws.cand)) {
    if (memo != nullptr) {
      ws_.safe = memo->safe;
      if (memo->fallback_ready) {
        ws_.fallback = memo->fallback;
        fallback_ready_ = true;
      }
    } else {
      ws_.safe.assign(ws_.cand->size(), -1);
    }
  }
  // Keeps the verdicts asked so far in the memo entry.
  void SaveTo(DecisionMemo::Entry& memo) const {
    memo.safe = ws_.safe;
    if (fallback_ready_ && !memo.fallback_ready) {
      memo.fallback = ws_.fallback;
      memo.fallback_ready = true;
    }
  }
  // The candidates kept when none is safe (Lookahead::KeepWhenNoneSafe), computed once.
  const std::vector<char>& Fallback() {
    if (fallback_ready_) return ws_.fallback;
    LearningProblem::KeepWhenNoneSafe(p_.lookahead(), *ws_.cand, ws_.cand->size(), ws_.verdicts,
                                      ws_.fallback);
    fallback_ready_ = true;
    return ws_.fallback;
  }
  bool Safe(size_t i) {
    if (!applies_) return true;
    signed char& v = ws_.safe[i];
    if (v < 0) {
      const Candidate& c = (*ws_.cand)[i];
      v = c.terminal || p_.lookahead().Safe(c.post, c.rules) ? 1 : 0;
    }
    return v == 1;
  }
  // Index of the first minimum of ws.score over the kept candidates.
  size_t Greedy() {
    return GreedyAmong([](size_t) { return true; });
  }
  // Greedy() among the candidates `in` accepts: n (= none) if it accepts no kept one.
  template <class In>
  size_t GreedyAmong(In&& in) {
    const auto& score = ws_.score;
    const size_t n = score.size();
    auto first_min = [&](auto&& allowed) {
      size_t best = n;
      for (size_t i = 0; i < n; ++i)
        if (in(i) && allowed(i) && (best == n || score[i] < score[best])) best = i;
      return best;
    };
    if (!applies_) return first_min([](size_t) { return true; });
    // Unsafe candidates are dropped one at a time, best-scored first; when none is
    // safe the filter keeps them all.
    std::vector<signed char>& s = ws_.safe;
    for (;;) {
      const size_t best = first_min([&](size_t i) { return s[i] != 0; });
      if (best == n) break;
      if (Safe(best)) return best;
    }
    if (AnySafe()) return n;  // safe ones exist, but `in` accepts none of them
    const std::vector<char>& keep = Fallback();
    return first_min([&](size_t i) { return keep[i] != 0; });
  }
  bool AnySafe() {
    for (size_t i = 0; i < ws_.cand->size(); ++i)
      if (Safe(i)) return true;
    return false;
  }
  // The kept candidate that `in` accepts with the least gap(i), the first on ties, or n
  // (= none): Kept() asked lazily, the candidates nearest first.
  template <class In, class Gap>
  size_t NearestKept(In&& in, Gap&& gap) {
    const size_t n = ws_.cand->size();
    auto& order = ws_.by_gap;
    order.clear();
    for (size_t i = 0; i < n; ++i)
      if (in(i)) order.emplace_back(gap(i), i);
    std::sort(order.begin(), order.end());
    for (const auto& [g, i] : order)
      if (Safe(i)) return i;
    if (!applies_ || AnySafe()) return n;  // the kept ones are the safe ones
    const std::vector<char>& keep = Fallback();
    for (const auto& [g, i] : order)
      if (keep[i]) return i;
    return n;
  }
  const std::vector<size_t>& Kept() {
    auto& k = ws_.kept;
    k.clear();
    for (size_t i = 0; i < ws_.cand->size(); ++i)
      if (Safe(i)) k.push_back(i);
    if (k.empty()) {
      const std::vector<char>& keep = Fallback();
      for (size_t i = 0; i < ws_.cand->size(); ++i)
        if (keep[i]) k.push_back(i);
    }
    return k;
  }

 private:
  const LearningProblem& p_;
  Workspace& ws_;
  bool applies_;
  bool fallback_ready_ = false;
};

// Value of a candidate under the table: ADP: C_t + V̄(S^x_t); Q: Q(s_t, x). With the
// heuristic initial value an unvisited cell reads PriorValue_N2 (Q: C_t + prior).
double Score(const LearnerOptions& o, const LearningProblem& p, const TableReader& t,
             const Candidate& c, std::uint64_t state_cell) {
  const bool prior = o.initial_value == InitialValueRule::kHeuristic;
  if (o.algorithm == Algorithm::kAdp) {
    if (c.terminal) return c.cost_N2;
    if (prior && t.visits(c.cell) == 0) return c.cost_N2 + p.PriorValue_N2(c.post);
    return c.cost_N2 + t.value(c.cell);
  }
  const std::uint64_t q = p.QCell(state_cell, c.action);
  if (prior && t.visits(q) == 0) return c.cost_N2 + (c.terminal ? 0.0 : p.PriorValue_N2(c.post));
  return t.value(q);
}

std::uint64_t GreedyVisitsCell(Algorithm alg, const LearningProblem& p, const Candidate& c,
                               std::uint64_t state_cell) {
  return alg == Algorithm::kAdp ? c.cell : p.QCell(state_cell, c.action);
}

}  // namespace

namespace {

// One sample path of SimulatePath: its state, the observations it makes and its
// result. Decide() takes one epoch's decision; Advance() applies it.
class PathSimulator {
 public:
  PathSimulator(const LearningProblem& problem, const TableReader& table, std::uint64_t path_id,
                const LearnerOptions& opt, bool keep_actions, DecisionMemo* memo)
      : problem_(problem),
        model_(problem.model()),
        table_(table),
        opt_(opt),
        keep_actions_(keep_actions),
        memo_(memo),
        explore_(opt.seed, path_id, Stream::kExploration),
        disturbance_path_(path_id / opt.resample_every),
        s_(model_.InitialState()) {
    const bool guided = opt.guide != GuideRule::kNone && path_id >= opt.first_path_id &&
                        path_id - opt.first_path_id < opt.guided_paths;
    if (guided) guide_.emplace(LearnerBaseRule(model_), RulePolicyOptions{});
    r_.path_id = path_id;
    r_.observations.reserve(static_cast<size_t>(problem.horizon_epochs()) + 1);
  }

  PathResult Run() {
    for (int t = 0;; ++t) {
      r_.end_time_s = s_.time_s;
      if (s_.distance_m >= problem_.route_m()) {  // arrived: terminal, V = 0
        r_.arrived = true;
        Observe(0.0);
        break;
      }
      if (t >= problem_.horizon_epochs()) {  // late (MODEL.md §6): the documented lateness cost
        const double late = problem_.LatenessCost_N2(s_);
        r_.penalty_N2 += late;
        Observe(late);
        break;
      }
      const Candidate& c = Decide(t);
      if (Advance(c, t)) break;
    }
    return std::move(r_);
  }

 private:
  // ADP: v̂ observed for the cell of S^x_{t−1}; Q: C_{t−1} + v̂ for (s_{t−1}, x_{t−1}).
  void Observe(double v_hat) {
    if (have_prev_)
      r_.observations.push_back(
          {prev_cell_, opt_.algorithm == Algorithm::kAdp ? v_hat : prev_cost_ + v_hat});
  }

  // The candidates at (s, rs, t): from the memo when it holds them.
  DecisionMemo::Entry* Evaluate(int t) {
    DecisionMemo::Entry* entry = memo_ != nullptr ? memo_->Find(s_, rs_, t) : nullptr;
    if (entry != nullptr) {
      ws_.actions = &entry->allowed;
      ws_.cand = &entry->candidates;
      return entry;
    }
    problem_.EvaluateCandidates(s_, rs_, t, ws_.allowed, ws_.candidates, /*with_lookahead=*/false);
    if (memo_ != nullptr) entry = memo_->Insert(ws_.allowed, ws_.candidates);
    ws_.actions = &ws_.allowed;
    ws_.cand = &ws_.candidates;
    return entry;
  }

  // The candidate taken at epoch t, after observing v̂_t.
  const Candidate& Decide(int t) {
    DecisionMemo::Entry* memo_entry = Evaluate(t);
    const auto& cand = *ws_.cand;
    state_cell_ = opt_.algorithm == Algorithm::kAdp ? 0 : problem_.aggregation().Index(s_, rs_, t);
    ws_.score.resize(cand.size());
    for (size_t i = 0; i < cand.size(); ++i)
      ws_.score[i] = Score(opt_, problem_, table_, cand[i], state_cell_);
    LazyGuard guard(problem_, ws_, memo_entry);
    // Eq (24): the greedy action; first minimum in enumeration order.
    const size_t best = guard.Greedy();
    const double best_score = ws_.score[best];
    // Algorithm 1 step 5 (and step 9): v̂_t = min_x (C_t + V̄^{n−1}(S^x_t)) updates S^x_{t−1}.
    Observe(best_score);
    if (t == 0) r_.initial_value_N2 = best_score;
    size_t chosen = best;
    if (guide_ && cand.size() > 1)
      chosen = Guided(t, guard, best);
    else if (cand.size() > 1)
      chosen = Explored(t, guard, best);
    if (memo_entry != nullptr) guard.SaveTo(*memo_entry);
    return cand[chosen];
  }

  // The guide's notches, with the dynamic-brake choice nearest its commands, if kept.
  size_t Guided(int t, LazyGuard& guard, size_t best) {
    const auto& cand = *ws_.cand;
    const DecisionContext ctx{model_, problem_.rules(), s_, rs_, t, *ws_.actions};
    const NotchAction a = guide_->Decide(ctx);
    const size_t nearest = guard.NearestKept(
        [&](size_t i) { return cand[i].action.SameNotches(a, model_.groups()); },
        [&](size_t i) {
          double gap = 0.0;
          for (int g = 0; g < model_.groups(); ++g)
            gap += std::abs(cand[i].action.dynamic_brake_N[g] - a.dynamic_brake_N[g]);
          return gap;
        });
    if (nearest >= cand.size()) return best;
    ++r_.guided_steps;
    return nearest;
  }

  // Exploration: with probability η a uniformly random action among the kept
  // candidates (legal, feasible if any is, look-ahead safe if any is).
  size_t Explored(int t, LazyGuard& guard, size_t best) {
    const auto& cand = *ws_.cand;
    const double eta = ExplorationRate(
        opt_, table_.visits(GreedyVisitsCell(opt_.algorithm, problem_, cand[best], state_cell_)));
    if (!(explore_.Uniform(static_cast<std::uint64_t>(t), 0) < eta)) return best;
    const auto& kept = guard.Kept();
    if (kept.size() <= 1) return best;
    const size_t k = std::min(
        kept.size() - 1, static_cast<size_t>(explore_.Uniform(static_cast<std::uint64_t>(t), 1) *
                                             static_cast<double>(kept.size())));
    ++r_.explored_steps;
    return kept[k];
  }

  // Takes `c` at epoch t; true once the path ends with it.
  bool Advance(const Candidate& c, int t) {
    if (!c.feasible) ++r_.forced_violations;
    r_.objective_N2 += c.step_cost_N2;
    r_.penalty_N2 += c.cost_N2 - c.step_cost_N2;
    ++r_.epochs;
    if (keep_actions_) r_.actions.push_back(c.action);
    have_prev_ = true;
    prev_cell_ = opt_.algorithm == Algorithm::kAdp ? c.cell : problem_.QCell(state_cell_, c.action);
    prev_cost_ = c.cost_N2;
    if (c.terminal) {  // the predicted step already reaches the route: V(S^x) = 0
      if (opt_.algorithm == Algorithm::kQLearning) Observe(0.0);
      r_.arrived = true;
      r_.end_time_s = c.post.time_s;
      return true;
    }
    // Eq (23): S_{t+1} = S^{M,W}(S^x_t, W_{t+1}) via the exact linear disturbance map.
    if (const AggregatedMdp* mdp = problem_.mdp()) {
      const MdpState& rep = mdp->Representative(c.cell);  // aggregated MDP: snap
      s_ = rep.state;
      rs_ = rep.rules;
    } else {
      s_ = c.post;
      rs_ = c.rules;
    }
    model_.ApplyDisturbance(problem_.Disturbance(opt_.seed, disturbance_path_, t), s_);
    return false;
  }

  const LearningProblem& problem_;
  const GroupModel& model_;
  const TableReader& table_;
  const LearnerOptions& opt_;
  const bool keep_actions_;
  DecisionMemo* memo_;
  const RandomStream explore_;
  const std::uint64_t disturbance_path_;
  std::optional<RulePolicy> guide_;
  PathResult r_;
  Workspace ws_;
  GroupState s_;
  RuleState rs_;
  std::uint64_t state_cell_ = 0;  // Q-learning: the cell of (s_t); ADP: 0
  bool have_prev_ = false;
  std::uint64_t prev_cell_ = 0;
  double prev_cost_ = 0.0;
};

}  // namespace

PathResult SimulatePath(const LearningProblem& problem, const TableReader& table,
                        std::uint64_t path_id, const LearnerOptions& opt, bool keep_actions,
                        DecisionMemo* memo) {
  HHADP_CHECK(memo == nullptr || &memo->problem() == &problem, "decision memo of another problem");
  return PathSimulator(problem, table, path_id, opt, keep_actions, memo).Run();
}

namespace {
// One observation v̂ of a cell: visits += 1, V̄ ← (1 − α) V̄ + α v̂ (Algorithm 1 step 11).
void Observe(const ValueTable::Slot& s, double value_N2, const LearnerOptions& opt) {
  const std::uint32_t n = ++*s.visits;
  const double error = *s.value - value_N2;
  const double alpha = Stepsize(opt, n, s.bakf, error);
  *s.value = (1.0 - alpha) * *s.value + alpha * value_N2;
}
}  // namespace

void ApplyObservations(ValueTable& table, const PathResult& result, const LearnerOptions& opt) {
  for (const Observation& o : result.observations) Observe(table.Touch(o.cell), o.value_N2, opt);
  table.BumpVersion();
}

void ApplyMergedObservations(ValueTable& table, std::span<const std::uint64_t> cells,
                             std::span<const double> values, std::span<const std::uint32_t> counts,
                             const LearnerOptions& opt) {
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const ValueTable::Slot s = table.Touch(cells[i]);
    for (std::uint32_t k = 0; k < counts[i]; ++k) Observe(s, values[i], opt);
  }
}

double InitialValue(const LearningProblem& problem, const TableReader& table,
                    const LearnerOptions& opt) {
  std::vector<NotchAction> allowed;
  std::vector<Candidate> cand;
  const GroupState s = problem.model().InitialState();
  const RuleState rs;
  problem.EvaluateCandidates(s, rs, 0, allowed, cand);
  const std::uint64_t state_cell =
      opt.algorithm == Algorithm::kAdp ? 0 : problem.aggregation().Index(s, rs, 0);
  double best = std::numeric_limits<double>::infinity();
  for (const auto& c : cand) best = std::min(best, Score(opt, problem, table, c, state_cell));
  return best;
}

std::string TrainingSummary::Format() const {
  std::string out;
  out += fmt::format("iterations             {}\n", iterations);
  out += fmt::format("wall time              {:.2f} s ({:.0f} paths/s, {:.3g} epochs/s)\n",
                     wall_time_s, paths_per_s, epochs_per_s);
  if (!objective_N2.empty()) {
    out += fmt::format("objective first/last   {:.6g} / {:.6g} kN^2\n", objective_N2.front() * 1e-6,
                       objective_N2.back() * 1e-6);
    out += fmt::format("moving average (last)  {:.6g} kN^2\n", moving_average_N2.back() * 1e-6);
  }
  out += fmt::format("initial-state value    {:.6g} kN^2\n", initial_value_N2 * 1e-6);
  out += fmt::format("explored decisions     {}\n", explored_steps);
  out += fmt::format("forced violations      {}\n", forced_violations);
  out += fmt::format("cells touched          {} of {}\n", cells_touched, table_cells);
  out += fmt::format("table                  {} storage, {:.1f} MiB, {:.1f} bytes per entry\n",
                     dense ? "dense" : "hash", static_cast<double>(table_bytes) / (1024.0 * 1024.0),
                     bytes_per_entry);
  if (memo_lookups > 0)
    out += fmt::format(
        "decision memo          {} of {} decisions reused ({:.1f} %), {:.1f} MiB{}\n", memo_hits,
        memo_lookups, 100.0 * static_cast<double>(memo_hits) / static_cast<double>(memo_lookups),
        static_cast<double>(memo_bytes) / (1024.0 * 1024.0),
        memo_active ? "" : ", off (states did not recur)");
  return out;
}

TrainingSummary Train(const LearningProblem& problem, const LearnerOptions& opt, ValueTable& table,
                      const ProgressCallback& progress) {
  opt.Validate();
  HHADP_CHECK(table.cells() == TableCells(problem, opt.algorithm), "table sized for the problem");
  if (opt.stepsize == StepsizeRule::kBakf && !table.options().bakf)
    throw InputError("learner.stepsize = \"bakf\" needs a table with BAKF state");
  TrainingSummary sum;
  sum.objective_N2.reserve(static_cast<size_t>(opt.iterations));
  sum.moving_average_N2.reserve(static_cast<size_t>(opt.iterations));
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  double window_sum = 0.0;
  std::uint64_t epochs = 0;
  std::uint64_t touched = 0;
  double touched_at_s = -1e9;
  const auto w = static_cast<size_t>(opt.moving_average_window);
  DecisionMemo memo(problem, opt.decision_memo_bytes());
  for (std::uint64_t it = 0; it < opt.iterations; ++it) {
    const PathResult r = SimulatePath(problem, table, opt.first_path_id + it, opt, false, &memo);
    ApplyObservations(table, r, opt);
    epochs += static_cast<std::uint64_t>(r.epochs);
    sum.explored_steps += static_cast<std::uint64_t>(r.explored_steps);
    sum.forced_violations += static_cast<std::uint64_t>(r.forced_violations);
    const double obj = r.objective_N2 + r.penalty_N2;
    sum.objective_N2.push_back(obj);
    window_sum += obj;
    if (sum.objective_N2.size() > w)
      window_sum -= sum.objective_N2[sum.objective_N2.size() - 1 - w];
    sum.moving_average_N2.push_back(window_sum /
                                    static_cast<double>(std::min(w, sum.objective_N2.size())));
    ++sum.iterations;
    if (progress.fn && progress.every > 0 && (it + 1) % progress.every == 0) {
      TrainingProgress p{it + 1, obj, sum.moving_average_N2.back(), elapsed(), 0};
      // touched() scans a dense table: at most once a second (and at the end).
      if (p.elapsed_s - touched_at_s >= 1.0 || it + 1 == opt.iterations) {
        touched = table.touched();
        touched_at_s = p.elapsed_s;
      }
      p.cells_touched = touched;
      if (!progress.fn(p)) break;
    }
  }
  sum.wall_time_s = elapsed();
  sum.paths_per_s = static_cast<double>(sum.iterations) / std::max(1e-9, sum.wall_time_s);
  sum.epochs_per_s = static_cast<double>(epochs) / std::max(1e-9, sum.wall_time_s);
  sum.cells_touched = table.touched();
  sum.table_cells = table.cells();
  sum.table_bytes = table.bytes();
  sum.bytes_per_entry = table.bytes_per_entry();
  sum.dense = table.dense();
  sum.version = table.version();
  sum.initial_value_N2 = InitialValue(problem, table, opt);
  const DecisionMemo::Stats m = memo.stats();
  sum.memo_lookups = m.lookups;
  sum.memo_hits = m.hits;
  sum.memo_bytes = m.bytes;
  sum.memo_active = m.active;
  return sum;
}

}  // namespace hhadp
