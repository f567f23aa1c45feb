#pragma once
// Run ids and DDS domain ids unique per process and call, so tests running in
// parallel (ctest -j) never share a partition and rarely share a domain.
#include <unistd.h>

#include <atomic>
#include <random>
#include <string>

namespace hhadp::test {

inline std::string UniqueRunId(const std::string& prefix, const std::string& tag) {
  static std::atomic<int> counter{0};
  std::random_device rd;
  return prefix + "-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) +
         "-" + std::to_string(rd() % 100000);
}

// A domain id in [lo, lo + count).
inline int UniqueDomainId(int lo, unsigned count) {
  static std::atomic<int> counter{0};
  std::random_device rd;
  const unsigned base = static_cast<unsigned>(::getpid()) * 7u + rd() % 13u;
  return lo + static_cast<int>((base + static_cast<unsigned>(counter++) * 31u) % count);
}

}  // namespace hhadp::test
