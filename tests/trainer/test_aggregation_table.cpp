// Aggregation indices and the value table (dense vs hash, versions, limits).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/units.h"
#include "tests/trainer/small_instance.h"
#include "trainer/learning/aggregation.h"
#include "trainer/learning/value_table.h"

namespace hhadp {
namespace {

TEST(Aggregation, ComposeDecomposeRoundTrip) {
  const Scenario sc = testing::SmallScenario(0.0);
  AggregationConfig cfg = testing::SmallAggregation();
  cfg.distance_width_m = 250.0;
  const Aggregation agg(cfg, sc);
  std::uint64_t product = 1;
  for (const auto& a : agg.axes()) product *= a.bins;
  EXPECT_EQ(agg.size(), product);
  std::mt19937_64 rng(5);
  for (int i = 0; i < 2000; ++i) {
    const std::uint64_t cell = rng() % agg.size();
    EXPECT_EQ(agg.Compose(agg.Decompose(cell)), cell);
  }
  // Index of a state equals Compose of its bins; out-of-range values clamp.
  GroupState s;
  s.time_s = 40.0;
  s.distance_m = 1234.0;
  s.speed_mps = {kmh_to_mps(71.0), kmh_to_mps(70.0)};
  RuleState r;
  r.group[0].notch = 1;
  r.group[0].notch_since_s = 30.0;  // 10 s applied -> timer bin 1 (width 8)
  r.group[1].last_braked_epoch_s = -1e300;
  std::vector<std::uint32_t> bins;
  agg.Bins(s, r, 20, bins);
  EXPECT_EQ(agg.Index(s, r, 20), agg.Compose(bins));
  const auto& axes = agg.axes();
  for (size_t i = 0; i < axes.size(); ++i) {
    if (axes[i].feature == Feature::kEpoch) {
      EXPECT_EQ(bins[i], 20u);
    }
    if (axes[i].feature == Feature::kDistance) {
      EXPECT_EQ(bins[i], 4u);
    }
    if (axes[i].feature == Feature::kGroupSpeed) {
      EXPECT_EQ(bins[i], 5u);
    }
    if (axes[i].feature == Feature::kNotch) {
      EXPECT_EQ(bins[i], axes[i].index == 0 ? 1u : 0u);
    }
    if (axes[i].feature == Feature::kRuleTimer && axes[i].index == 0) {
      EXPECT_EQ(bins[i], 1u);
    }
    if (axes[i].feature == Feature::kRuleTimer && axes[i].index == 1) {
      EXPECT_EQ(bins[i], axes[i].bins - 1);  // never braked: clamped at σ
    }
  }
  s.speed_mps[0] = kmh_to_mps(200.0);
  agg.Bins(s, r, 20, bins);
  for (size_t i = 0; i < axes.size(); ++i)
    if (axes[i].feature == Feature::kGroupSpeed) {
      EXPECT_EQ(bins[i], axes[i].bins - 1);
    }
  // The description lists bins + 1 edges per axis.
  const auto j = agg.Describe(sc);
  ASSERT_EQ(j["axes"].size(), axes.size());
  for (size_t i = 0; i < axes.size(); ++i)
    if (axes[i].feature != Feature::kNotch) {
      EXPECT_EQ(j["axes"][i]["edges"].size(), axes[i].bins + 1);
    }
}

TEST(Aggregation, TimerWidthIsRangeChecked) {
  const Scenario sc = testing::SmallScenario(0.0);
  AggregationConfig a = testing::SmallAggregation();
  a.timer_width_s = 1e-12;  // 1.3e14 bins
  EXPECT_THROW(Aggregation(a, sc), InputError);
  a.timer_width_s = 0.0;  // off: no timer axis
  const Aggregation off(a, sc);
  for (const Axis& x : off.axes()) EXPECT_NE(x.feature, Feature::kRuleTimer);
  a.timer_width_s = -1.0;
  EXPECT_THROW(a.Validate("f"), InputError);
}

TEST(Aggregation, TiedGroupsShareRuleAxes) {
  const Scenario tied = testing::SmallScenario(0.0, true);
  const Aggregation a(testing::SmallAggregation(), tied);
  EXPECT_FALSE(a.per_group_rules());
  const Scenario free = testing::SmallScenario(0.0, false);
  const Aggregation b(testing::SmallAggregation(), free);
  EXPECT_TRUE(b.per_group_rules());
  EXPECT_GT(b.size(), a.size());
}

TEST(ValueTable, DenseAndHashAgree) {
  TableOptions dense_opt, hash_opt;
  dense_opt.storage = TableStorage::kDense;
  hash_opt.storage = TableStorage::kHash;
  ValueTable d(5000, dense_opt), h(5000, hash_opt);
  EXPECT_TRUE(d.dense());
  EXPECT_FALSE(h.dense());
  std::mt19937_64 rng(9);
  std::vector<std::uint64_t> versions;
  for (int round = 0; round < 20; ++round) {
    for (int k = 0; k < 50; ++k) {
      const std::uint64_t c = rng() % 5000;
      const double v = static_cast<double>(rng() % 1000);
      for (ValueTable* t : {&d, &h}) {
        auto s = t->Touch(c);
        ++*s.visits;
        *s.value = 0.5 * *s.value + v;
      }
    }
    d.BumpVersion();
    h.BumpVersion();
  }
  for (std::uint64_t c = 0; c < 5000; ++c) {
    ASSERT_EQ(d.value(c), h.value(c));
    ASSERT_EQ(d.visits(c), h.visits(c));
  }
  std::vector<CellEntry> a, b;
  d.Visited(a);
  h.Visited(b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(d.touched(), h.touched());
  for (std::uint64_t since : {0ull, 10ull, 19ull, 20ull}) {
    d.ChangedSince(since, a);
    h.ChangedSince(since, b);
    EXPECT_EQ(a, b) << since;
  }
  d.ChangedSince(20, a);
  EXPECT_TRUE(a.empty());
  d.ChangedSince(0, a);
  EXPECT_EQ(a.size(), d.touched());
  EXPECT_EQ(d.version(), 20u);
  EXPECT_DOUBLE_EQ(d.bytes_per_entry(), 20.0);
  EXPECT_GT(h.bytes_per_entry(), 20.0);
}

// kAuto holds visited cells sparse while that is smaller, then the dense arrays,
// with the same contents and versions.
TEST(ValueTable, AutoTurnsDenseWhenTheVisitedShareMakesItSmaller) {
  TableOptions o;  // auto
  ValueTable t(100'000, o);
  EXPECT_FALSE(t.dense());
  for (std::uint64_t c = 0; c < 100; ++c) t.Set(c * 997 % 100'000, static_cast<double>(c), 1);
  t.BumpVersion();
  EXPECT_FALSE(t.dense());
  EXPECT_LT(static_cast<double>(t.bytes()), ValueTable::DenseBytes(100'000, o));
  for (std::uint64_t c = 0; c < 100'000; c += 2) t.Set(c, 1.0 + static_cast<double>(c), 2);
  t.BumpVersion();
  EXPECT_TRUE(t.dense());
  EXPECT_EQ(static_cast<double>(t.bytes()), ValueTable::DenseBytes(100'000, o));
  EXPECT_EQ(t.value(99 * 997 % 100'000), 99.0);  // odd: from the sparse phase
  EXPECT_EQ(t.value(4), 5.0);
  EXPECT_EQ(t.visits(1), 0u);
  std::vector<CellEntry> out;
  t.ChangedSince(1, out);
  EXPECT_EQ(out.size(), 50'000u);
  t.ChangedSince(0, out);
  EXPECT_EQ(out.size(), t.touched());
}

// A sparse table's memory follows the cells it holds, not the cells it addresses.
TEST(ValueTable, SparseMemoryFollowsVisitedCells) {
  TableOptions o;
  ValueTable t(1'000'000'000ull, o);
  std::mt19937_64 rng(3);
  std::vector<std::uint64_t> cells;
  for (int k = 0; k < 10'000; ++k) cells.push_back(rng() % 1'000'000'000ull);
  for (const std::uint64_t c : cells) {
    auto s = t.Touch(c);
    ++*s.visits;
    *s.value = static_cast<double>(c);
  }
  EXPECT_FALSE(t.dense());
  EXPECT_LE(t.bytes_per_entry(), 2.0 * 4.0 / 3.0 * ValueTable::SlotBytes(o) + 1e-9);
  EXPECT_GE(t.bytes_per_entry(), ValueTable::SlotBytes(o));
  for (const std::uint64_t c : cells) ASSERT_EQ(t.value(c), static_cast<double>(c));
  std::uint64_t absent = 0;
  while (std::find(cells.begin(), cells.end(), absent) != cells.end()) ++absent;
  EXPECT_EQ(t.value(absent), 0.0);
  EXPECT_EQ(t.visits(absent), 0u);
  std::vector<CellEntry> all;
  t.Visited(all);
  EXPECT_TRUE(std::is_sorted(all.begin(), all.end(), [](const CellEntry& a, const CellEntry& b) {
    return a.cell < b.cell;
  }));
  EXPECT_EQ(all.size(), t.stored());
}

TEST(ValueTable, ChangedSinceListsOnlyNewerCells) {
  ValueTable t(100, TableOptions{});
  t.Set(3, 1.0, 1);
  t.BumpVersion();  // version 1: cell 3
  t.Set(7, 2.0, 1);
  t.BumpVersion();  // version 2: cell 7
  std::vector<CellEntry> out;
  t.ChangedSince(1, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].cell, 7u);
  t.ChangedSince(0, out);
  EXPECT_EQ(out.size(), 2u);
}

TEST(ValueTable, MemoryLimits) {
  TableOptions o;
  o.storage = TableStorage::kDense;
  o.memory_limit_mb = 1.0;
  EXPECT_THROW(ValueTable(1'000'000, o), InputError);  // 20 MB dense
  o.storage = TableStorage::kAuto;
  ValueTable sparse(1'000'000'000'000ull, o);  // auto -> hash
  EXPECT_FALSE(sparse.dense());
  o.storage = TableStorage::kHash;
  o.memory_limit_mb = 0.001;  // a handful of entries
  ValueTable tiny(1000, o);
  EXPECT_THROW(
      {
        for (std::uint64_t c = 0; c < 1000; ++c) tiny.Touch(c);
      },
      InputError);
}

}  // namespace
}  // namespace hhadp
