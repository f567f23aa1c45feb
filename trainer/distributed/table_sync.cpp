#include "trainer/distributed/table_sync.h"

#include <algorithm>

namespace hhadp {
namespace {

std::uint32_t ChunkCount(std::size_t entries) {
  return static_cast<std::uint32_t>(
      std::max<std::size_t>(1, (entries + kTableChunkEntries - 1) / kTableChunkEntries));
}

// Publishes chunks [first, end) of `entries`; `ch` carries run id, kind and versions.
void PublishChunkRange(Transport& transport, const std::vector<CellEntry>& entries,
                       wire::TableChunk& ch, std::uint32_t first, std::uint32_t end) {
  for (std::uint32_t c = first; c < end; ++c) {
    ch.chunk_index = c;
    const std::size_t lo = c * kTableChunkEntries;
    const std::size_t hi = std::min(entries.size(), lo + kTableChunkEntries);
    ch.first_cell = ch.snapshot && lo < hi ? entries[lo].cell : 0;
    ch.cells.clear();
    ch.values.clear();
    ch.visits.clear();
    for (std::size_t i = lo; i < hi; ++i) {
      ch.cells.push_back(entries[i].cell);
      ch.values.push_back(entries[i].value);
      ch.visits.push_back(entries[i].visits);
    }
    transport.publish(ch);
  }
}

constexpr std::uint64_t kBitmapMaxCells = std::uint64_t{1} << 26;

}  // namespace

void PublishTableChunks(Transport& transport, const std::string& run_id,
                        const std::vector<CellEntry>& entries, bool snapshot,
                        std::uint64_t from_version, std::uint64_t to_version) {
  wire::TableChunk ch;  // reused: its vectors keep their capacity from chunk to chunk
  ch.run_id = run_id;
  ch.snapshot = snapshot;
  ch.from_version = from_version;
  ch.to_version = to_version;
  ch.chunk_count = ChunkCount(entries.size());
  PublishChunkRange(transport, entries, ch, 0, ch.chunk_count);
}

DirtyCells::DirtyCells(std::uint64_t table_cells) {
  if (table_cells <= kBitmapMaxCells)
    mark_.assign(static_cast<std::size_t>((table_cells + 63) / 64), 0);
}

void DirtyCells::Mark(std::uint64_t cell) {
  if (mark_.empty()) {
    cells_.push_back(cell);
    return;
  }
  std::uint64_t& word = mark_[cell >> 6];
  const std::uint64_t bit = std::uint64_t{1} << (cell & 63);
  if (!(word & bit)) {
    word |= bit;
    cells_.push_back(cell);
  }
}

void DirtyCells::Take(std::vector<std::uint64_t>& out) {
  if (mark_.empty()) {
    std::sort(cells_.begin(), cells_.end());
    cells_.erase(std::unique(cells_.begin(), cells_.end()), cells_.end());
  } else {
    for (std::uint64_t c : cells_) mark_[c >> 6] &= ~(std::uint64_t{1} << (c & 63));
    std::sort(cells_.begin(), cells_.end());
  }
  out.swap(cells_);
  cells_.clear();
}

PacedSnapshot::PacedSnapshot(std::vector<CellEntry> entries, std::uint64_t version,
                             std::uint32_t window_chunks, double window_timeout_s)
    : entries_(std::move(entries)),
      version_(version),
      window_(std::max<std::uint32_t>(1, window_chunks)),
      timeout_s_(window_timeout_s),
      chunk_count_(ChunkCount(entries_.size())) {}

bool PacedSnapshot::Poll(Transport& transport, const std::string& run_id, double now_s) {
  if (done()) return true;
  if (next_chunk_ > 0 && !transport.table_chunks_acknowledged()) {
    if (now_s - window_sent_s_ < timeout_s_) return false;
    ++windows_timed_out_;
  }
  chunk_.run_id = run_id;
  chunk_.snapshot = true;
  chunk_.from_version = 0;
  chunk_.to_version = version_;
  chunk_.chunk_count = chunk_count_;
  const std::uint32_t end = std::min(chunk_count_, next_chunk_ + window_);
  PublishChunkRange(transport, entries_, chunk_, next_chunk_, end);
  next_chunk_ = end;
  window_sent_s_ = now_s;
  ++windows_;
  if (done()) {
    entries_.clear();
    entries_.shrink_to_fit();
  }
  return done();
}

std::optional<TableUpdate> ChunkAssembler::Add(wire::TableChunk&& c, std::uint64_t table_cells) {
  const bool malformed =
      c.cells.size() != c.values.size() || c.visits.size() != c.values.size() ||
      c.chunk_count == 0 || c.chunk_count > limits_.max_chunk_count ||
      c.chunk_index >= c.chunk_count || c.cells.size() > limits_.max_entries_per_chunk ||
      (!c.snapshot && c.to_version <= c.from_version) ||
      std::any_of(c.cells.begin(), c.cells.end(),
                  [table_cells](std::uint64_t cell) { return cell >= table_cells; });
  if (malformed) {
    ++dropped_;
    return std::nullopt;
  }
  const Key key{c.snapshot, c.from_version, c.to_version};
  // Room for this chunk: while the entry budget or the number of assemblies would be
  // exceeded, drop the assembly furthest in the future. A real newer one always comes
  // again (snapshots are re-requested, deltas follow one another).
  const std::uint64_t budget = std::max<std::uint64_t>(table_cells, kTableChunkEntries);
  for (;;) {
    const bool known = partial_.count(key) > 0;
    const bool full =
        entries_ + c.cells.size() > budget || (!known && partial_.size() >= limits_.max_assemblies);
    if (!full) break;
    auto newest = std::max_element(
        partial_.begin(), partial_.end(),
        [](const auto& a, const auto& b) { return std::get<2>(a.first) < std::get<2>(b.first); });
    if (newest == partial_.end() || newest->first == key ||
        std::get<2>(newest->first) < c.to_version) {
      ++dropped_;  // this chunk is the one furthest in the future
      return std::nullopt;
    }
    Erase(newest);
    ++dropped_;
  }
  auto it = partial_.try_emplace(key).first;
  Assembly& a = it->second;
  if (a.chunks.empty()) a.chunk_count = c.chunk_count;
  if (a.chunk_count != c.chunk_count) {  // the same update cannot change its chunk count
    ++dropped_;
    return std::nullopt;
  }
  const std::uint32_t index = c.chunk_index;
  const std::size_t n = c.cells.size();
  if (!a.chunks.try_emplace(index, std::move(c)).second) return std::nullopt;  // held already
  a.entries += n;
  entries_ += n;
  if (a.chunks.size() < a.chunk_count) return std::nullopt;
  TableUpdate u;
  u.snapshot = std::get<0>(key);
  u.from_version = std::get<1>(key);
  u.to_version = std::get<2>(key);
  u.chunks.reserve(a.chunks.size());
  for (auto& [i, ch] : a.chunks) u.chunks.push_back(std::move(ch));
  Erase(it);
  return u;
}

void ChunkAssembler::Erase(std::map<Key, Assembly>::iterator it) {
  entries_ -= it->second.entries;
  partial_.erase(it);
}

void ChunkAssembler::DropUseless(std::uint64_t version, bool have_table) {
  for (auto it = partial_.begin(); it != partial_.end();) {
    const auto& [snap, from, to] = it->first;
    const bool useless = snap ? to < version || (have_table && to == version) : to <= version;
    if (useless)
      Erase(it++);
    else
      ++it;
  }
}

}  // namespace hhadp
