#include "trainer/learning/decision_memo.h"

#include <algorithm>
#include <bit>

#include "common/error.h"

namespace hhadp {

DecisionMemo::DecisionMemo(const LearningProblem& problem, std::size_t memory_limit_bytes)
    : problem_(problem),
      groups_(problem.model().groups()),
      limit_bytes_(memory_limit_bytes),
      active_(memory_limit_bytes > 0) {}

void DecisionMemo::BuildKey(const GroupState& s, const RuleState& rs, int epoch) {
  // Every field the candidates and their verdicts read, doubles by their bits (so −0
  // and 0 stay apart); the groups the model has (the rest of the arrays is never
  // written), a brake channel's pending commands up to its count.
  std::uint64_t* k = key_.data();
  std::size_t n_words = 0;
  auto w = [&](std::uint64_t x) { k[n_words++] = x; };
  auto d = [&](double x) { k[n_words++] = std::bit_cast<std::uint64_t>(x); };
  const auto n = static_cast<std::size_t>(groups_);
  w(static_cast<std::uint64_t>(static_cast<std::int64_t>(epoch)));
  d(s.time_s);
  d(s.distance_m);
  for (std::size_t g = 0; g < n; ++g) d(s.speed_mps[g]);
  for (std::size_t g = 0; g + 1 < n; ++g) d(s.elongation_m[g]);
  for (std::size_t g = 0; g < n; ++g) {
    const BrakeChannel& c = s.brake[g];
    d(c.level);
    d(c.target);
    w(static_cast<std::uint64_t>(c.pending_count));
    for (int i = 0; i < c.pending_count; ++i) {
      d(c.pending[static_cast<std::size_t>(i)].activation_time_s);
      d(c.pending[static_cast<std::size_t>(i)].target);
    }
  }
  std::uint64_t notches = 0;
  for (const std::uint8_t c : s.commanded_notch) notches = (notches << 8) | c;
  w(notches);
  for (std::size_t g = 0; g < n; ++g) d(s.dynamic_brake_N[g]);
  w(s.dynamic_brake_option);
  for (std::size_t g = 0; g < n; ++g) {
    w(rs.group[g].notch);
    d(rs.group[g].notch_since_s);
    d(rs.group[g].last_braked_epoch_s);
  }
  key_words_ = n_words;
  // Four independent multiply-rotate-multiply lanes: on the hot path, where one chain
  // (or a full SplitMix64 per word, common/random.h) waits on every multiply.
  std::uint64_t lane[4] = {0x9e3779b97f4a7c15ull ^ n_words, 0x6a09e667f3bcc909ull,
                           0xbb67ae8584caa73bull, 0x3c6ef372fe94f82bull};
  auto mix = [](std::uint64_t h, std::uint64_t x) {
    return std::rotl(h ^ (x * 0xff51afd7ed558ccdull), 29) * 0xc4ceb9fe1a85ec53ull;
  };
  std::size_t i = 0;
  for (; i + 4 <= n_words; i += 4)
    for (int j = 0; j < 4; ++j) lane[j] = mix(lane[j], k[i + static_cast<std::size_t>(j)]);
  for (; i < n_words; ++i) lane[0] = mix(lane[0], k[i]);
  std::uint64_t h = mix(mix(mix(lane[0], lane[1]), lane[2]), lane[3]);
  hash_ = h ^ (h >> 32);
}

bool DecisionMemo::KeyEquals(const Stored& st) const {
  return st.key_words == key_words_ &&
         std::equal(key_.begin(), key_.begin() + static_cast<std::ptrdiff_t>(key_words_),
                    keys_.begin() + static_cast<std::ptrdiff_t>(st.key_offset));
}

DecisionMemo::Entry* DecisionMemo::Find(const GroupState& s, const RuleState& rs, int epoch) {
  if (!active_) return nullptr;
  BuildKey(s, rs, epoch);
  ++lookups_;
  Entry* found = nullptr;
  if (!slots_.empty()) {
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = static_cast<std::size_t>(hash_) & mask;; i = (i + 1) & mask) {
      const Slot& slot = slots_[i];
      if (slot.entry == kFreeSlot) {
        free_slot_ = i;
        break;
      }
      if (slot.hash == hash_ && KeyEquals(stored_[slot.entry])) {
        found = &stored_[slot.entry].entry;
        break;
      }
    }
  }
  if (found != nullptr) ++hits_;
  missed_ = found == nullptr;
  if (lookups_ == kProbeLookups &&
      static_cast<double>(hits_) < kMinHitRate * static_cast<double>(lookups_)) {
    active_ = false;  // states do not recur here: free the memory, stop hashing
    std::vector<Slot>().swap(slots_);
    std::vector<std::uint64_t>().swap(keys_);
    std::deque<Stored>().swap(stored_);
    bytes_ = 0;
    return nullptr;
  }
  return found;
}

void DecisionMemo::Grow() {
  std::vector<Slot> old = std::move(slots_);
  slots_.assign(std::max<std::size_t>(1024, 2 * old.size()), Slot{});
  const std::size_t mask = slots_.size() - 1;
  for (const Slot& o : old) {
    if (o.entry == kFreeSlot) continue;
    std::size_t i = static_cast<std::size_t>(o.hash) & mask;
    while (slots_[i].entry != kFreeSlot) i = (i + 1) & mask;
    slots_[i] = o;
  }
}

DecisionMemo::Entry* DecisionMemo::Insert(const std::vector<NotchAction>& allowed,
                                          const std::vector<Candidate>& candidates) {
  if (!active_ || full_) return nullptr;
  HHADP_CHECK(missed_, "DecisionMemo::Insert without a Find that missed the state");
  // Key, entry and its vectors as allocated, and two slots (the load factor is at most 1/2).
  const std::size_t size = sizeof(Stored) + 2 * sizeof(Slot) + key_words_ * sizeof(std::uint64_t) +
                           allowed.size() * sizeof(NotchAction) +
                           candidates.size() * (sizeof(Candidate) + 2);
  if (bytes_ + size > limit_bytes_) {
    full_ = true;
    return nullptr;
  }
  HHADP_CHECK(stored_.size() < kFreeSlot - 1, "DecisionMemo: entry index overflow");
  if (2 * (stored_.size() + 1) > slots_.size()) {
    Grow();
    const std::size_t mask = slots_.size() - 1;
    free_slot_ = static_cast<std::size_t>(hash_) & mask;
    while (slots_[free_slot_].entry != kFreeSlot) free_slot_ = (free_slot_ + 1) & mask;
  }
  HHADP_CHECK(slots_[free_slot_].entry == kFreeSlot, "DecisionMemo: probe ended on a used slot");
  missed_ = false;
  slots_[free_slot_] = Slot{hash_, static_cast<std::uint32_t>(stored_.size())};
  Stored& st = stored_.emplace_back();
  st.key_offset = keys_.size();
  st.key_words = static_cast<std::uint32_t>(key_words_);
  keys_.insert(keys_.end(), key_.begin(), key_.begin() + static_cast<std::ptrdiff_t>(key_words_));
  bytes_ += size;
  Entry& e = st.entry;
  e.allowed = allowed;
  e.candidates = candidates;
  e.safe.assign(candidates.size(), -1);
  return &e;
}

DecisionMemo::Stats DecisionMemo::stats() const {
  return Stats{lookups_, hits_, stored_.size(), bytes_, active_};
}

}  // namespace hhadp
