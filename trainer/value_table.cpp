#include "trainer/value_table.h"

#include <algorithm>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp {

namespace {
constexpr double kMiB = 1024.0 * 1024.0;
}

double ValueTable::DenseBytes(std::uint64_t cells, const TableOptions& o) {
  const double per = sizeof(double) + sizeof(std::uint32_t) + sizeof(std::uint64_t) +
                     (o.bakf ? sizeof(BakfState) : 0);
  return static_cast<double>(cells) * per;
}

double ValueTable::HashBytesPerEntry(const TableOptions&) {
  // Node (key + entry + next pointer + cached hash) plus one bucket pointer.
  return static_cast<double>(sizeof(std::uint64_t) + sizeof(HashEntry) + 2 * sizeof(void*) +
                             sizeof(void*));
}

ValueTable::ValueTable(std::uint64_t cells, const TableOptions& options)
    : cells_(cells), options_(options) {
  if (!(options.memory_limit_mb > 0))
    throw InputError(
        fmt::format("table.memory_limit_mb = {}: must be > 0", options.memory_limit_mb));
  const double dense_bytes = DenseBytes(cells, options);
  const double limit = options.memory_limit_mb * kMiB;
  switch (options.storage) {
    case TableStorage::kDense:
      dense_ = true;
      break;
    case TableStorage::kHash:
      dense_ = false;
      break;
    case TableStorage::kAuto:
      dense_ = dense_bytes <= std::min(limit, options.dense_max_mb * kMiB);
      break;
  }
  if (dense_) {
    if (dense_bytes > limit)
      throw InputError(fmt::format(
          "value table: {} cells need {:.1f} MiB as dense arrays, over the memory limit of {} MiB "
          "(table.memory_limit_mb); use wider aggregation bins, fewer features or storage = "
          "\"hash\"",
          cells, dense_bytes / kMiB, options.memory_limit_mb));
    const auto n = static_cast<size_t>(cells);
    values_.assign(n, 0.0);
    visits_.assign(n, 0);
    versions_.assign(n, 0);
    if (options.bakf) bakf_.assign(n, BakfState{});
  } else {
    hash_capacity_ = static_cast<std::uint64_t>(limit / HashBytesPerEntry(options));
  }
}

double ValueTable::value(std::uint64_t cell) const {
  if (dense_) return values_[cell];
  const auto it = hash_.find(cell);
  return it == hash_.end() ? 0.0 : it->second.value;
}

std::uint32_t ValueTable::visits(std::uint64_t cell) const {
  if (dense_) return visits_[cell];
  const auto it = hash_.find(cell);
  return it == hash_.end() ? 0u : it->second.visits;
}

ValueTable::Slot ValueTable::Touch(std::uint64_t cell) {
  HHADP_CHECK(cell < cells_, fmt::format("cell {} outside a table of {}", cell, cells_));
  if (dense_) {
    versions_[cell] = version_ + 1;
    return {&values_[cell], &visits_[cell], options_.bakf ? &bakf_[cell] : nullptr};
  }
  auto it = hash_.find(cell);
  if (it == hash_.end()) {
    if (hash_.size() >= hash_capacity_)
      throw InputError(fmt::format(
          "value table: {} stored cells reach the memory limit of {} MiB (table.memory_limit_mb); "
          "use wider aggregation bins or fewer features",
          hash_.size(), options_.memory_limit_mb));
    it = hash_.emplace(cell, HashEntry{}).first;
  }
  it->second.version = version_ + 1;
  return {&it->second.value, &it->second.visits, options_.bakf ? &it->second.bakf : nullptr};
}

const BakfState* ValueTable::bakf(std::uint64_t cell) const {
  if (!options_.bakf) return nullptr;
  if (dense_) return &bakf_[cell];
  const auto it = hash_.find(cell);
  return it == hash_.end() ? nullptr : &it->second.bakf;
}

void ValueTable::Set(std::uint64_t cell, double value, std::uint32_t visits) {
  Slot s = Touch(cell);
  *s.value = value;
  *s.visits = visits;
}

void ValueTable::ChangedSince(std::uint64_t since, std::vector<CellEntry>& out) const {
  out.clear();
  if (dense_) {
    for (std::uint64_t c = 0; c < cells_; ++c)
      if (versions_[c] > since) out.push_back({c, values_[c], visits_[c]});
    return;
  }
  for (const auto& [c, e] : hash_)
    if (e.version > since) out.push_back({c, e.value, e.visits});
  std::sort(out.begin(), out.end(),
            [](const CellEntry& a, const CellEntry& b) { return a.cell < b.cell; });
}

void ValueTable::Visited(std::vector<CellEntry>& out) const {
  out.clear();
  if (dense_) {
    for (std::uint64_t c = 0; c < cells_; ++c)
      if (visits_[c] > 0) out.push_back({c, values_[c], visits_[c]});
    return;
  }
  for (const auto& [c, e] : hash_)
    if (e.visits > 0) out.push_back({c, e.value, e.visits});
  std::sort(out.begin(), out.end(),
            [](const CellEntry& a, const CellEntry& b) { return a.cell < b.cell; });
}

std::uint64_t ValueTable::touched() const {
  if (!dense_) {
    std::uint64_t n = 0;
    for (const auto& kv : hash_) n += kv.second.visits > 0 ? 1 : 0;
    return n;
  }
  return static_cast<std::uint64_t>(
      std::count_if(visits_.begin(), visits_.end(), [](std::uint32_t v) { return v > 0; }));
}

std::size_t ValueTable::bytes() const {
  if (dense_) return static_cast<size_t>(DenseBytes(cells_, options_));
  return static_cast<size_t>(static_cast<double>(hash_.size()) * HashBytesPerEntry(options_));
}

double ValueTable::bytes_per_entry() const {
  return dense_ ? DenseBytes(1, options_) : HashBytesPerEntry(options_);
}

}  // namespace hhadp
