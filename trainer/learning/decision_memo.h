#pragma once
// Memo of the learner's per-decision work (docs/PERFORMANCE.md "Decision memo").
//
// Everything SimulatePath computes at a decision before it reads the table is a pure
// function of the pre-decision state, the rule state and the epoch: the candidates
// (their post-decision states, costs, cells and feasibility) and the look-ahead's
// verdicts on them. Where sample paths revisit states exactly (no disturbance, or a
// disturbance path reused for resample_every paths, while exploration is rare) this
// work repeats identically, path after path. The memo keeps it, keyed by the exact bits
// of the state, so a hit gives the same candidates and verdicts, bit for bit, as
// evaluating again: training results do not depend on whether it is on.
//
// It is bounded by a memory limit (no more entries once full) and turns itself off
// when its hit rate over the first kProbeLookups lookups is below kMinHitRate (sample
// paths that never meet again, e.g. a fresh disturbance every path).
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

#include "common/brake_rules.h"
#include "common/group_model.h"
#include "trainer/learning/learning_problem.h"

namespace hhadp {

class DecisionMemo {
 public:
  // What one decision state gives, filled as the learner asks for it.
  struct Entry {
    std::vector<NotchAction> allowed;   // the rules' actions EvaluateCandidates enumerated
    std::vector<Candidate> candidates;  // EvaluateCandidates(…, with_lookahead = false)
    std::vector<signed char> safe;      // Lookahead::Safe per candidate: −1 not asked yet
    std::vector<char> fallback;         // LearningProblem::KeepWhenNoneSafe's choice
    bool fallback_ready = false;
  };
  struct Stats {
    std::uint64_t lookups = 0;
    std::uint64_t hits = 0;
    std::uint64_t entries = 0;
    std::size_t bytes = 0;
    bool active = true;
  };

  static constexpr std::uint64_t kProbeLookups = 1u << 16;
  static constexpr double kMinHitRate = 0.2;

  // For `problem` only (its model, rules, aggregation and look-ahead); 0 bytes: off.
  DecisionMemo(const LearningProblem& problem, std::size_t memory_limit_bytes);

  // The entry of (s, rs, epoch), or nullptr (not stored, or the memo is off).
  Entry* Find(const GroupState& s, const RuleState& rs, int epoch);
  // Stores the candidates of the state last given to Find (which found none); nullptr
  // when full or off.
  Entry* Insert(const std::vector<NotchAction>& allowed, const std::vector<Candidate>& candidates);

  const LearningProblem& problem() const { return problem_; }
  Stats stats() const;

 private:
  // Words of a key at most: epoch, time, distance, per group speed, elongation, brake
  // channel (level, target, count, pending pairs), dynamic brake and rule state; the
  // commanded notches packed in one word, the dynamic-brake option in another.
  static constexpr std::size_t kMaxKeyWords =
      3 + kMaxGroups * (1 + 3 + 2 * BrakeChannel::kMaxPending + 1 + 3) + (kMaxGroups - 1) + 2;
  static constexpr std::uint32_t kFreeSlot = ~std::uint32_t{0};
  // Open addressing over the stored keys: the slot holds the key's full hash (most
  // mismatches end there) and its entry's index.
  struct Slot {
    std::uint64_t hash = 0;
    std::uint32_t entry = kFreeSlot;
  };
  struct Stored {
    std::size_t key_offset = 0;  // into keys_
    std::uint32_t key_words = 0;
    Entry entry;
  };
  void BuildKey(const GroupState& s, const RuleState& rs, int epoch);
  bool KeyEquals(const Stored& st) const;
  void Grow();  // doubles the slots (load factor kept at most 1/2)

  const LearningProblem& problem_;
  int groups_ = 0;
  std::size_t limit_bytes_ = 0;
  std::size_t bytes_ = 0;
  bool active_ = true;
  bool full_ = false;
  std::uint64_t lookups_ = 0, hits_ = 0;
  // The last Find's key, its hash and the free slot where its probe ended (a miss).
  std::array<std::uint64_t, kMaxKeyWords> key_{};
  std::size_t key_words_ = 0;
  std::uint64_t hash_ = 0;
  std::size_t free_slot_ = 0;
  bool missed_ = false;              // the last Find missed: Insert may store its key
  std::vector<Slot> slots_;          // size a power of two, or empty
  std::vector<std::uint64_t> keys_;  // the stored keys, back to back
  std::deque<Stored> stored_;        // stable: Find and Insert hand out pointers
};

}  // namespace hhadp
