#pragma once
// Keeping workers' replicas of the value table in step with the coordinator's
// (docs/DISTRIBUTED.md "Table sync"): the cells changed since the last delta, the
// TableChunk samples of a delta or snapshot, a snapshot paced by acknowledgements, and
// the worker's assembly of chunks back into whole deltas and snapshots.
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <tuple>
#include <vector>

#include "trainer/learning/value_table.h"
#include "transport/transport.h"

namespace hhadp {

// Entries per TableChunk sample: 2000 × (8 + 8 + 4) B ≈ 40 KB, well under 64 KB.
inline constexpr std::size_t kTableChunkEntries = 2000;

// Publishes `entries` as the TableChunk samples of one delta (from_version → to_version)
// or one snapshot (snapshot = true, from_version = 0).
void PublishTableChunks(Transport& transport, const std::string& run_id,
                        const std::vector<CellEntry>& entries, bool snapshot,
                        std::uint64_t from_version, std::uint64_t to_version);

// The cells changed since the last delta, each once. Dense tables of up to 2^26 cells
// keep a bit per cell, so a delta sorts only distinct cells; larger tables sort the
// list and drop repeats. Its cost follows the change, not the table's size.
class DirtyCells {
 public:
  explicit DirtyCells(std::uint64_t table_cells);
  void Mark(std::uint64_t cell);
  // The marked cells, ascending (workers then walk a dense replica forwards), and clears.
  void Take(std::vector<std::uint64_t>& out);
  bool empty() const { return cells_.empty(); }

 private:
  std::vector<std::uint64_t> cells_;
  std::vector<std::uint64_t> mark_;  // one bit per cell (empty: cells_ may repeat)
};

// One snapshot published in windows of `window_chunks` TableChunk samples. The next
// window goes out when the transport reports every chunk published so far acknowledged
// (Transport::table_chunks_acknowledged), or after `window_timeout_s` without that (a
// stopped or vanished reader must not hold the snapshot forever). The chunk topic is
// KEEP_LAST 512, so a window of at most half of it never overwrites a chunk a reader
// still lacks, whatever the table size. Poll() never blocks: the coordinator keeps
// applying results and publishing deltas between windows.
class PacedSnapshot {
 public:
  static constexpr std::uint32_t kDefaultWindowChunks = 256;
  PacedSnapshot(std::vector<CellEntry> entries, std::uint64_t version,
                std::uint32_t window_chunks = kDefaultWindowChunks, double window_timeout_s = 0.5);
  // Publishes the next window if the previous one is acknowledged (or timed out).
  // Returns true once every chunk is published.
  bool Poll(Transport& transport, const std::string& run_id, double now_s);
  bool done() const { return next_chunk_ >= chunk_count_; }
  std::uint32_t chunk_count() const { return chunk_count_; }
  std::uint64_t windows() const { return windows_; }
  std::uint64_t windows_timed_out() const { return windows_timed_out_; }

 private:
  std::vector<CellEntry> entries_;
  std::uint64_t version_ = 0;
  std::uint32_t window_ = kDefaultWindowChunks;
  double timeout_s_ = 0.5;
  std::uint32_t chunk_count_ = 0, next_chunk_ = 0;
  double window_sent_s_ = 0.0;
  std::uint64_t windows_ = 0, windows_timed_out_ = 0;
  wire::TableChunk chunk_;  // reused
};

// A whole delta or snapshot put together from its chunks.
struct TableUpdate {
  bool snapshot = false;
  std::uint64_t from_version = 0;
  std::uint64_t to_version = 0;
  std::vector<wire::TableChunk> chunks;  // each index once
};

// The worker's side: chunks in, whole updates out. A chunk counts once per index (a
// re-delivered chunk cannot complete an update with a hole); malformed chunks, chunks
// past the bounds below and assemblies that can no longer apply are dropped. The
// entries held at once are bounded by the table's size (no real update holds more
// cells than the table has), so a flood of chunks cannot grow memory without bound.
class ChunkAssembler {
 public:
  struct Limits {
    std::uint32_t max_chunk_count = 1u << 20;  // chunks of one update (2e9 cells)
    std::size_t max_assemblies = 64;           // updates being put together at once
    std::size_t max_entries_per_chunk = kTableChunkEntries;
  };
  ChunkAssembler() : ChunkAssembler(Limits{}) {}
  explicit ChunkAssembler(Limits limits) : limits_(limits) {}

  // Adds a chunk; returns the update it completes, if any. `table_cells`: entries must
  // address cells below it.
  std::optional<TableUpdate> Add(wire::TableChunk&& chunk, std::uint64_t table_cells);
  // Drops assemblies that cannot apply to a replica at `version` (a delta it is past, a
  // snapshot older than it; with `have_table`, a snapshot of its own version too).
  void DropUseless(std::uint64_t version, bool have_table);
  std::size_t assemblies() const { return partial_.size(); }
  std::size_t entries() const { return entries_; }  // held in unfinished assemblies
  std::uint64_t dropped() const { return dropped_; }

 private:
  using Key = std::tuple<bool, std::uint64_t, std::uint64_t>;  // snapshot, from, to
  struct Assembly {
    std::uint32_t chunk_count = 0;
    std::size_t entries = 0;
    std::map<std::uint32_t, wire::TableChunk> chunks;  // by index
  };
  void Erase(std::map<Key, Assembly>::iterator it);
  Limits limits_;
  std::map<Key, Assembly> partial_;
  std::size_t entries_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace hhadp
