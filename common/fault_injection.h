#pragma once
// Faults a test injects into a coordinator or a worker. Never a flag, a file key or part
// of --dry-run: in-process tests set the struct (CoordinatorOptions::faults,
// WorkerOptions::faults); tests of real processes set the environment variable
// HHADP_FAULT_INJECTION, e.g. "coordinator.crash_after_paths=5" (several: joined by
// commas), which the training commands read strictly and warn about when it is set.
#include <cstdint>
#include <string>
#include <string_view>

#include "common/name_value.h"

namespace hhadp {

struct FaultInjection {
  // Coordinator: stop as if killed (no final checkpoint, no products) once this many
  // paths are applied. 0: never.
  std::uint64_t crash_after_paths = 0;
  // Worker: on receiving its N-th lease, stop working (no results, no heartbeats) until
  // stopped, as a worker that hangs mid-lease. 0: never.
  std::uint64_t hang_after_leases = 0;
  // Worker: hold the results of its N-th lease until it sees one of those paths leased
  // again (to any worker: the lease is past its deadline), then send them, late.
  // 0: never.
  std::uint64_t late_results_of_lease = 0;

  bool any() const { return crash_after_paths || hang_after_leases || late_results_of_lease; }
  std::string ToString() const;  // "key=value" of the faults set, joined by commas

  template <class A>
  void Serialize(A* a) {
    a->Visit(MakeNameValue("coordinator.crash_after_paths", &crash_after_paths));
    a->Visit(MakeNameValue("worker.hang_after_leases", &hang_after_leases));
    a->Visit(MakeNameValue("worker.late_results_of_lease", &late_results_of_lease));
  }
};

inline constexpr std::string_view kFaultInjectionVariable = "HHADP_FAULT_INJECTION";

// The faults `text` names ("key=N,key=N"; empty: none). Throws InputError, naming the
// variable, for an unknown or repeated key or a value that is not a whole number.
FaultInjection ParseFaultInjection(std::string_view text);
// The faults of this process's HHADP_FAULT_INJECTION (none when it is unset), with a
// warning from `source` when any is set.
FaultInjection FaultInjectionFromEnvironment(std::string_view source);

}  // namespace hhadp
