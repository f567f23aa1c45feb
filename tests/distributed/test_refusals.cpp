// The coordinator's refusal counts: one per reason, keyed in the summary JSON by the
// reason's name (docs/DISTRIBUTED.md), after their total.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/json_archive.h"
#include "trainer/distributed/coordinator.h"

namespace hhadp {
namespace {

TEST(RefusalCounts, JsonKeysAreTheReasonNamesAfterTheTotal) {
  RefusalCounts c;
  c.count(Refusal::kBadCell) += 2;
  ++c.count(Refusal::kWrongSender);
  const nlohmann::ordered_json j = FieldsToJson(c);
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.items()) keys.push_back(key);
  EXPECT_EQ(keys, (std::vector<std::string>{"total", "unknown_lease", "duplicate", "stale",
                                            "bad_cell", "bad_value", "bad_length", "future_version",
                                            "unknown_worker", "wrong_sender"}));
  EXPECT_EQ(j["total"], 3);
  EXPECT_EQ(j["bad_cell"], 2);
  EXPECT_EQ(j["wrong_sender"], 1);
  EXPECT_EQ(j["stale"], 0);
  EXPECT_EQ(c[Refusal::kBadCell], 2u);
  EXPECT_EQ(c.total(), 3u);
}

}  // namespace
}  // namespace hhadp
