#include "trainer/learning/exact_dp.h"

#include <limits>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp {

std::shared_ptr<AggregatedMdp> AggregatedMdp::Build(const LearningProblem& problem,
                                                    const MdpOptions& options) {
  const Aggregation& agg = problem.aggregation();
  bool epoch_axis = false;
  for (const auto& a : agg.axes())
    epoch_axis = epoch_axis || (a.feature == Feature::kEpoch && a.width == 1.0);
  if (!epoch_axis)
    throw InputError(
        "exact DP: the aggregation must include the epoch with aggregation.epoch_width = 1");
  if (problem.disturbance_levels() < 1)
    throw InputError("exact DP: set a discretized disturbance (disturbance_levels >= 1)");
  if (problem.mdp() != nullptr)
    throw InputError("exact DP: build the MDP from a problem without snapping");

  auto mdp = std::make_shared<AggregatedMdp>();
  const GroupModel& model = problem.model();
  const std::vector<VecN> outcomes = problem.DisturbanceOutcomes();
  mdp->outcomes_per_state_ = static_cast<std::uint32_t>(outcomes.size());
  const double p = 1.0 / static_cast<double>(outcomes.size());
  std::vector<NotchAction> allowed;
  std::vector<Candidate> cand;

  auto intern = [&](const Candidate& c, int next_epoch) -> std::int64_t {
    if (c.terminal) return -1;
    const auto it = mdp->index_.find(c.cell);
    if (it != mdp->index_.end()) return it->second;
    if (mdp->states_.size() >= options.max_states)
      throw InputError(fmt::format(
          "exact DP: more than {} reachable cells; use a smaller instance or coarser bins",
          options.max_states));
    const auto id = static_cast<std::int64_t>(mdp->states_.size());
    mdp->states_.push_back(MdpState{c.post, c.rules, next_epoch, c.cell});
    mdp->index_.emplace(c.cell, id);
    return id;
  };
  auto add_choices = [&](const GroupState& s, const RuleState& rs, int epoch,
                         std::vector<Choice>& out) {
    problem.EvaluateCandidates(s, rs, epoch, allowed, cand);
    for (const auto& c : cand) out.push_back({c.cost_N2, intern(c, epoch + 1), c.cell});
  };

  add_choices(model.InitialState(), RuleState{}, 0, mdp->root_);
  for (std::size_t i = 0; i < mdp->states_.size(); ++i) {
    if (options.progress && options.progress_every > 0 && i % options.progress_every == 0)
      options.progress(i, mdp->states_.size());
    const MdpState rep = mdp->states_[i];  // copy: interning may grow the vector
    mdp->first_outcome_.push_back(static_cast<std::uint32_t>(mdp->outcomes_.size()));
    for (const VecN& w : outcomes) {
      GroupState s = rep.state;
      model.ApplyDisturbance(w, s);  // Eq (23)
      Outcome o;
      o.probability = p;
      o.first_choice = static_cast<std::uint32_t>(mdp->choices_.size());
      if (s.distance_m >= problem.route_m()) {
        o.terminal = true;
      } else if (rep.epoch >= problem.horizon_epochs()) {
        o.terminal = true;
        o.terminal_value_N2 = problem.LatenessCost_N2(s);
      } else {
        add_choices(s, rep.rules, rep.epoch, mdp->choices_);
        o.choices = static_cast<std::uint32_t>(mdp->choices_.size()) - o.first_choice;
      }
      mdp->outcomes_.push_back(o);
    }
  }
  if (options.progress) options.progress(mdp->states_.size(), mdp->states_.size());
  return mdp;
}

std::int64_t AggregatedMdp::Find(std::uint64_t cell) const {
  const auto it = index_.find(cell);
  return it == index_.end() ? -1 : it->second;
}

const MdpState& AggregatedMdp::Representative(std::uint64_t cell) const {
  const std::int64_t i = Find(cell);
  HHADP_CHECK(i >= 0, fmt::format("cell {} is not a state of the aggregated MDP", cell));
  return states_[static_cast<size_t>(i)];
}

namespace {

// Backward pass over the layered MDP; `pick` chooses among an outcome's choices
// given the values of the later states.
template <class Pick>
std::vector<double> Backward(const std::vector<MdpState>& states,
                             const std::vector<std::uint32_t>& first_outcome,
                             std::uint32_t per_state,
                             const std::vector<AggregatedMdp::Outcome>& outcomes,
                             const std::vector<AggregatedMdp::Choice>& choices, Pick pick) {
  std::vector<double> v(states.size(), 0.0);
  for (std::size_t i = states.size(); i-- > 0;) {
    double sum = 0.0;
    for (std::uint32_t k = 0; k < per_state; ++k) {
      const auto& o = outcomes[first_outcome[i] + k];
      if (o.terminal) {
        sum += o.probability * o.terminal_value_N2;
        continue;
      }
      const AggregatedMdp::Choice* first = &choices[o.first_choice];
      const std::size_t c = pick(first, o.choices, v);
      const auto& ch = first[c];
      HHADP_CHECK(ch.next < 0 || static_cast<std::size_t>(ch.next) > i, "layered MDP order");
      sum += o.probability * (ch.cost_N2 + (ch.next < 0 ? 0.0 : v[static_cast<size_t>(ch.next)]));
    }
    v[i] = sum;
  }
  return v;
}

}  // namespace

AggregatedMdp::Solution AggregatedMdp::Solve() const {
  auto optimal = [](const Choice* c, std::uint32_t n, const std::vector<double>& v) {
    std::size_t best = 0;
    double best_q = std::numeric_limits<double>::infinity();
    for (std::uint32_t k = 0; k < n; ++k) {
      const double q = c[k].cost_N2 + (c[k].next < 0 ? 0.0 : v[static_cast<size_t>(c[k].next)]);
      if (q < best_q) {
        best_q = q;
        best = k;
      }
    }
    return best;
  };
  Solution sol;
  sol.value_N2 =
      Backward(states_, first_outcome_, outcomes_per_state_, outcomes_, choices_, optimal);
  const std::size_t r =
      optimal(root_.data(), static_cast<std::uint32_t>(root_.size()), sol.value_N2);
  sol.initial_choice = r;
  sol.initial_value_N2 =
      root_[r].cost_N2 +
      (root_[r].next < 0 ? 0.0 : sol.value_N2[static_cast<size_t>(root_[r].next)]);
  return sol;
}

double AggregatedMdp::EvaluateGreedy(const TableReader& table) const {
  auto greedy = [&table](const Choice* c, std::uint32_t n, const std::vector<double>&) {
    std::size_t best = 0;
    double best_q = std::numeric_limits<double>::infinity();
    for (std::uint32_t k = 0; k < n; ++k) {
      const double q = c[k].cost_N2 + (c[k].next < 0 ? 0.0 : table.value(c[k].cell));
      if (q < best_q) {
        best_q = q;
        best = k;
      }
    }
    return best;
  };
  const std::vector<double> v =
      Backward(states_, first_outcome_, outcomes_per_state_, outcomes_, choices_, greedy);
  const std::size_t r = greedy(root_.data(), static_cast<std::uint32_t>(root_.size()), v);
  return root_[r].cost_N2 + (root_[r].next < 0 ? 0.0 : v[static_cast<size_t>(root_[r].next)]);
}

void AggregatedMdp::Export(const Solution& solution, ValueTable& table) const {
  for (std::size_t i = 0; i < states_.size(); ++i)
    table.Set(states_[i].cell, solution.value_N2[i], 1);
  table.BumpVersion();
}

}  // namespace hhadp
