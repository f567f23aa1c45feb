#include "trainer/decision_memo.h"

#include <bit>

#include "common/error.h"

namespace hhadp {

DecisionMemo::DecisionMemo(const LearningProblem& problem, std::size_t memory_limit_bytes)
    : problem_(problem),
      groups_(problem.model().groups()),
      limit_bytes_(memory_limit_bytes),
      active_(memory_limit_bytes > 0) {
  key_.words.reserve(64);
}

void DecisionMemo::BuildKey(const GroupState& s, const RuleState& rs, int epoch) {
  // Every field the candidates and their verdicts read, doubles by their bits (so −0
  // and 0 stay apart); the groups the model has (the rest of the arrays is never
  // written), a brake channel's pending commands up to its count.
  auto& k = key_.words;
  k.clear();
  auto d = [&k](double x) { k.push_back(std::bit_cast<std::uint64_t>(x)); };
  const auto n = static_cast<std::size_t>(groups_);
  k.push_back(static_cast<std::uint64_t>(static_cast<std::int64_t>(epoch)));
  d(s.time_s);
  d(s.distance_m);
  for (std::size_t g = 0; g < n; ++g) d(s.speed_mps[g]);
  for (std::size_t g = 0; g + 1 < n; ++g) d(s.elongation_m[g]);
  for (std::size_t g = 0; g < n; ++g) {
    const BrakeChannel& c = s.brake[g];
    d(c.level);
    d(c.target);
    k.push_back(static_cast<std::uint64_t>(c.pending_count));
    for (int i = 0; i < c.pending_count; ++i) {
      d(c.pending[static_cast<std::size_t>(i)].activation_time_s);
      d(c.pending[static_cast<std::size_t>(i)].target);
    }
  }
  std::uint64_t notches = 0;
  for (const std::uint8_t c : s.commanded_notch) notches = (notches << 8) | c;
  k.push_back(notches);
  for (std::size_t g = 0; g < n; ++g) d(s.dynamic_brake_N[g]);
  k.push_back(s.dynamic_brake_option);
  for (std::size_t g = 0; g < n; ++g) {
    k.push_back(rs.group[g].notch);
    d(rs.group[g].notch_since_s);
    d(rs.group[g].last_braked_epoch_s);
  }
  // One multiply-rotate-multiply per word: on the hot path, where a full SplitMix64
  // (common/random.h) per word costs more than the hash needs.
  std::uint64_t h = 0x9e3779b97f4a7c15ull ^ k.size();
  for (const std::uint64_t w : k)
    h = std::rotl(h ^ (w * 0xff51afd7ed558ccdull), 29) * 0xc4ceb9fe1a85ec53ull;
  key_.hash = h ^ (h >> 32);
}

DecisionMemo::Entry* DecisionMemo::Find(const GroupState& s, const RuleState& rs, int epoch) {
  if (!active_) return nullptr;
  BuildKey(s, rs, epoch);
  ++lookups_;
  const auto it = map_.find(key_);
  if (it != map_.end()) ++hits_;
  if (lookups_ == kProbeLookups &&
      static_cast<double>(hits_) < kMinHitRate * static_cast<double>(lookups_)) {
    active_ = false;  // states do not recur here: free the memory, stop hashing
    map_.clear();
    map_.rehash(0);
    bytes_ = 0;
    return nullptr;
  }
  return it != map_.end() ? &it->second : nullptr;
}

DecisionMemo::Entry* DecisionMemo::Insert(const std::vector<NotchAction>& allowed,
                                          const std::vector<Candidate>& candidates) {
  if (!active_ || full_) return nullptr;
  // Node, key and candidates, as allocated (the map's buckets are counted per node).
  const std::size_t size =
      sizeof(Entry) + 4 * sizeof(void*) + key_.words.size() * sizeof(std::uint64_t) +
      allowed.size() * sizeof(NotchAction) + candidates.size() * (sizeof(Candidate) + 2);
  if (bytes_ + size > limit_bytes_) {
    full_ = true;
    return nullptr;
  }
  auto [it, inserted] = map_.try_emplace(key_);
  HHADP_CHECK(inserted, "DecisionMemo::Insert after a Find that found the state");
  Entry& e = it->second;
  bytes_ += size;
  e.allowed = allowed;
  e.candidates = candidates;
  e.safe.assign(candidates.size(), -1);
  return &e;
}

DecisionMemo::Stats DecisionMemo::stats() const {
  return Stats{lookups_, hits_, map_.size(), bytes_, active_};
}

}  // namespace hhadp
