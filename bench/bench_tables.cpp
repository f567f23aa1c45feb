// Value-table footprint and speed (docs/PERFORMANCE.md "Value tables"): tables of 1e7 to
// 1e9 addressable cells with 1e4 to 1e6 visited, for the storage `auto` picks (sparse
// while the visited share is small) and, where it fits, dense arrays:
//   BM_TableUpdate  a learner's update of a visited cell (Touch + write), random order;
//   BM_TableRead    value + visits of a visited cell (what every candidate reads);
//   BM_TableFill    inserting the visited cells into an empty table (growth included);
//   BM_TableVisited collecting every visited cell, ascending (what a snapshot ships).
// Counters: table_MiB, bytes_per_visited_cell.
// Run: build/bench/hhadp_bench_tables --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "trainer/learning/value_table.h"

namespace hhadp {
namespace {

// Distinct pseudo-random cells of a table of `cells` (splitmix-style spread, seeded).
std::vector<std::uint64_t> VisitedCells(std::uint64_t cells, std::uint64_t visited) {
  std::vector<std::uint64_t> out;
  out.reserve(visited);
  const std::uint64_t stride = cells / visited;  // one per stride: distinct by construction
  std::mt19937_64 rng(17);
  for (std::uint64_t i = 0; i < visited; ++i) out.push_back(i * stride + rng() % stride);
  std::shuffle(out.begin(), out.end(), rng);
  return out;
}

TableOptions Options(std::int64_t dense) {
  TableOptions o;
  o.storage = dense != 0 ? TableStorage::kDense : TableStorage::kAuto;
  o.memory_limit_mb = 16384.0;
  o.dense_max_mb = 16384.0;
  return o;
}

struct Setup {
  std::uint64_t cells, visited;
  std::vector<std::uint64_t> list;
  ValueTable table;
  explicit Setup(const benchmark::State& s)
      : cells(static_cast<std::uint64_t>(std::pow(10.0, static_cast<double>(s.range(0))))),
        visited(static_cast<std::uint64_t>(std::pow(10.0, static_cast<double>(s.range(1))))),
        list(VisitedCells(cells, visited)),
        table(cells, Options(s.range(2))) {
    for (const std::uint64_t c : list) table.Set(c, 1.0, 1);
    table.BumpVersion();
  }
  void Report(benchmark::State& s) const {
    s.counters["table_MiB"] = static_cast<double>(table.bytes()) / 1048576.0;
    s.counters["bytes_per_visited_cell"] =
        static_cast<double>(table.bytes()) / static_cast<double>(visited);
    s.counters["dense"] = table.dense() ? 1 : 0;
  }
};

void BM_TableUpdate(benchmark::State& s) {
  Setup x(s);
  size_t k = 0;
  for (auto _ : s) {
    ValueTable::Slot slot = x.table.Touch(x.list[k]);
    ++*slot.visits;
    *slot.value += 0.5 * (2.0 - *slot.value);
    if (++k == x.list.size()) {
      k = 0;
      x.table.BumpVersion();
    }
  }
  s.SetItemsProcessed(s.iterations());
  x.Report(s);
}

void BM_TableRead(benchmark::State& s) {
  Setup x(s);
  size_t k = 0;
  double sum = 0.0;
  for (auto _ : s) {
    sum += x.table.value(x.list[k]) + x.table.visits(x.list[k]);
    if (++k == x.list.size()) k = 0;
  }
  benchmark::DoNotOptimize(sum);
  s.SetItemsProcessed(s.iterations());
  x.Report(s);
}

void BM_TableFill(benchmark::State& s) {
  const auto cells = static_cast<std::uint64_t>(std::pow(10.0, static_cast<double>(s.range(0))));
  const auto visited = static_cast<std::uint64_t>(std::pow(10.0, static_cast<double>(s.range(1))));
  const auto list = VisitedCells(cells, visited);
  for (auto _ : s) {
    ValueTable t(cells, Options(s.range(2)));
    for (const std::uint64_t c : list) t.Set(c, 1.0, 1);
    benchmark::DoNotOptimize(t.stored());
  }
  s.SetItemsProcessed(s.iterations() * static_cast<std::int64_t>(visited));
}

void BM_TableVisited(benchmark::State& s) {
  Setup x(s);
  std::vector<CellEntry> out;
  for (auto _ : s) {
    x.table.Visited(out);
    benchmark::DoNotOptimize(out.data());
  }
  s.SetItemsProcessed(s.iterations() * static_cast<std::int64_t>(x.visited));
  x.Report(s);
}

// log10(cells), log10(visited), dense (1) or auto (0).
void Sizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"log10_cells", "log10_visited", "dense"});
  for (int cells : {7, 8, 9})
    for (int visited : {4, 5, 6}) b->Args({cells, visited, 0});
  for (int visited : {4, 5, 6}) b->Args({7, visited, 1});  // 200 MB dense, for comparison
}
BENCHMARK(BM_TableUpdate)->Apply(Sizes);
BENCHMARK(BM_TableRead)->Apply(Sizes);
BENCHMARK(BM_TableFill)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TableVisited)->Apply(Sizes)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hhadp

BENCHMARK_MAIN();
