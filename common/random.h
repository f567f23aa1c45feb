#pragma once
// Counter-based random streams: every draw is a pure function of
// (run seed, sample-path id, epoch, channel), so any path can be recomputed
// exactly, in any order, on any process (DEVELOPERS.md: determinism).
#include <cstdint>

namespace hhadp {

constexpr std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Purposes of draws, so that different uses of one path never share numbers.
enum class Stream : std::uint64_t { kDisturbance = 1, kExploration = 2, kAction = 3, kTest = 4 };

class RandomStream {
 public:
  RandomStream(std::uint64_t seed, std::uint64_t path_id, Stream stream)
      : key_(SplitMix64(SplitMix64(seed ^ 0x5851f42d4c957f2dULL) ^ path_id) ^
             (static_cast<std::uint64_t>(stream) * 0xd1342543de82ef95ULL)) {}

  // The i-th 64-bit draw of this stream.
  std::uint64_t Bits(std::uint64_t i) const { return SplitMix64(key_ ^ SplitMix64(i)); }
  // Uniform in [0, 1), 53 bits.
  double Uniform(std::uint64_t i) const {
    return static_cast<double>(Bits(i) >> 11) * (1.0 / 9007199254740992.0);
  }
  // Draw keyed by (epoch, channel): e.g. the disturbance of group `channel` in `epoch`.
  double Uniform(std::uint64_t epoch, std::uint64_t channel) const {
    return Uniform(epoch * 1024 + channel);
  }

 private:
  std::uint64_t key_;
};

}  // namespace hhadp
