// HHADP_FAULT_INJECTION (common/fault_injection.h): the test hooks of real processes,
// read strictly.
#include <gtest/gtest.h>

#include <string>

#include "common/error.h"
#include "common/fault_injection.h"

namespace hhadp {
namespace {

TEST(FaultInjection, ParsesTheKnownKeys) {
  EXPECT_FALSE(ParseFaultInjection("").any());
  const FaultInjection f =
      ParseFaultInjection("coordinator.crash_after_paths=5,worker.late_results_of_lease=1");
  EXPECT_EQ(f.crash_after_paths, 5u);
  EXPECT_EQ(f.hang_after_leases, 0u);
  EXPECT_EQ(f.late_results_of_lease, 1u);
  EXPECT_TRUE(f.any());
  EXPECT_EQ(f.ToString(), "coordinator.crash_after_paths=5,worker.late_results_of_lease=1");
  EXPECT_EQ(ParseFaultInjection("worker.hang_after_leases=12").hang_after_leases, 12u);
}

TEST(FaultInjection, RefusesAnythingElseInOneLine) {
  for (const char* bad : {"crash_after_paths=5", "coordinator.crash_after_paths",
                          "coordinator.crash_after_paths=", "coordinator.crash_after_paths=-1",
                          "coordinator.crash_after_paths=5x",
                          "coordinator.crash_after_paths=1,coordinator.crash_after_paths=2",
                          "coordinator.crash_after_paths=1,", " worker.hang_after_leases=1"}) {
    try {
      ParseFaultInjection(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("HHADP_FAULT_INJECTION: '", 0), 0u) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
}

}  // namespace
}  // namespace hhadp
