#include "trainer/learning/value_table.h"

#include <algorithm>
#include <bit>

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

double ValueTable::SlotBytes(const TableOptions& o) {
  return sizeof(std::uint64_t) + DenseBytes(1, o);
}

namespace {
constexpr std::size_t kFirstSlots = 1024;
}

ValueTable::ValueTable(std::uint64_t cells, const TableOptions& options)
    : cells_(cells), options_(options) {
  if (!(options.memory_limit_mb > 0))
    throw InputError(
        fmt::format("table.memory_limit_mb = {}: must be > 0", options.memory_limit_mb));
  dense_bytes_ = DenseBytes(cells, options);
  limit_bytes_ = options.memory_limit_mb * kMiB;
  const bool dense_fits = dense_bytes_ <= std::min(limit_bytes_, options.dense_max_mb * kMiB);
  switch (options.storage) {
    case TableStorage::kDense:
      dense_ = true;
      break;
    case TableStorage::kHash:
      dense_ = false;
      break;
    case TableStorage::kAuto:
      // Dense at once when it is no larger than the sparse table's first allocation.
      dense_ = dense_fits && dense_bytes_ <= kFirstSlots * SlotBytes(options);
      may_turn_dense_ = !dense_ && dense_fits;
      break;
  }
  if (dense_) {
    if (dense_bytes_ > limit_bytes_)
      throw InputError(fmt::format(
          "value table: {} cells need {:.1f} MiB as dense arrays, over the memory limit of {} MiB "
          "(table.memory_limit_mb); use wider aggregation bins, fewer features or storage = "
          "\"hash\"",
          cells, dense_bytes_ / kMiB, options.memory_limit_mb));
    Resize(static_cast<std::size_t>(cells));
  } else {
    std::size_t first = kFirstSlots;  // within the memory limit if it is that small
    while (first > 16 && static_cast<double>(first) * SlotBytes(options) > limit_bytes_) first /= 2;
    Relocate(/*to_dense=*/false, first);
  }
}

void ValueTable::Resize(std::size_t n) {
  values_.assign(n, 0.0);
  visits_.assign(n, 0);
  versions_.assign(n, 0);
  if (options_.bakf) bakf_.assign(n, BakfState{});
}

void ValueTable::Relocate(bool to_dense, std::size_t slots) {
  std::vector<std::uint64_t> keys = std::move(keys_);
  std::vector<double> values = std::move(values_);
  std::vector<std::uint32_t> visits = std::move(visits_);
  std::vector<std::uint64_t> versions = std::move(versions_);
  std::vector<BakfState> bakf = std::move(bakf_);
  used_ = 0;
  dense_ = to_dense;
  if (to_dense) {
    keys_ = {};
    may_turn_dense_ = false;
    Resize(static_cast<std::size_t>(cells_));
  } else {
    keys_.assign(slots, kEmpty);
    Resize(slots);
    shift_ = 64 - std::countr_zero(slots);
  }
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (keys[i] == kEmpty) continue;
    const std::size_t j = dense_ ? static_cast<std::size_t>(keys[i]) : Insert(keys[i]);
    values_[j] = values[i];
    visits_[j] = visits[i];
    versions_[j] = versions[i];
    if (options_.bakf) bakf_[j] = bakf[i];
  }
}

std::size_t ValueTable::Find(std::uint64_t cell) const {
  if (dense_) return cell < cells_ ? static_cast<std::size_t>(cell) : kNone;
  const std::size_t mask = keys_.size() - 1;
  for (std::size_t i = Probe(cell);; i = (i + 1) & mask) {
    if (keys_[i] == cell) return i;
    if (keys_[i] == kEmpty) return kNone;
  }
}

std::size_t ValueTable::Insert(std::uint64_t cell) {
  const std::size_t mask = keys_.size() - 1;
  for (std::size_t i = Probe(cell);; i = (i + 1) & mask) {
    if (keys_[i] == cell) return i;
    if (keys_[i] == kEmpty) {
      keys_[i] = cell;
      ++used_;
      return i;
    }
  }
}

double ValueTable::value(std::uint64_t cell) const {
  const std::size_t i = Find(cell);
  return i == kNone ? 0.0 : values_[i];
}

std::uint32_t ValueTable::visits(std::uint64_t cell) const {
  const std::size_t i = Find(cell);
  return i == kNone ? 0u : visits_[i];
}

ValueTable::Slot ValueTable::Touch(std::uint64_t cell) {
  HHADP_CHECK(cell < cells_, fmt::format("cell {} outside a table of {}", cell, cells_));
  std::size_t i = Find(cell);
  if (i == kNone) {
    if (4 * (used_ + 1) > 3 * keys_.size()) {  // full: grow, or turn dense if smaller
      const double grown = 2.0 * static_cast<double>(keys_.size()) * SlotBytes(options_);
      if (may_turn_dense_ && grown >= dense_bytes_) {
        Relocate(/*to_dense=*/true);
      } else {
        if (grown > limit_bytes_)
          throw InputError(
              fmt::format("value table: {} stored cells reach the memory limit of {} MiB "
                          "(table.memory_limit_mb); use wider aggregation bins or fewer features",
                          used_, options_.memory_limit_mb));
        Relocate(/*to_dense=*/false, 2 * keys_.size());
      }
    }
    i = dense_ ? static_cast<std::size_t>(cell) : Insert(cell);
  }
  versions_[i] = version_ + 1;
  return {&values_[i], &visits_[i], options_.bakf ? &bakf_[i] : nullptr};
}

const BakfState* ValueTable::bakf(std::uint64_t cell) const {
  if (!options_.bakf) return nullptr;
  const std::size_t i = Find(cell);
  return i == kNone ? nullptr : &bakf_[i];
}

void ValueTable::Set(std::uint64_t cell, double value, std::uint32_t visits) {
  Slot s = Touch(cell);
  *s.value = value;
  *s.visits = visits;
}

template <class Keep>
void ValueTable::CollectIf(Keep keep, std::vector<CellEntry>& out) const {
  out.clear();
  for (std::size_t i = 0; i < values_.size(); ++i) {
    const std::uint64_t c = dense_ ? std::uint64_t{i} : keys_[i];
    if (c != kEmpty && keep(i)) out.push_back({c, values_[i], visits_[i]});
  }
  if (!dense_)  // slots are in hash order
    std::sort(out.begin(), out.end(),
              [](const CellEntry& x, const CellEntry& y) { return x.cell < y.cell; });
}

void ValueTable::ChangedSince(std::uint64_t since, std::vector<CellEntry>& out) const {
  CollectIf([&](std::size_t i) { return versions_[i] > since; }, out);
}

void ValueTable::Visited(std::vector<CellEntry>& out) const {
  CollectIf([&](std::size_t i) { return visits_[i] > 0; }, out);
}

std::uint64_t ValueTable::touched() const {
  // Free slots hold no visits: the same count for both storages.
  return static_cast<std::uint64_t>(
      std::count_if(visits_.begin(), visits_.end(), [](std::uint32_t v) { return v > 0; }));
}

std::uint64_t ValueTable::stored() const {
  return dense_ ? cells_ : used_;
}

std::size_t ValueTable::bytes() const {
  if (dense_) return static_cast<size_t>(dense_bytes_);
  return static_cast<size_t>(static_cast<double>(keys_.size()) * SlotBytes(options_));
}

double ValueTable::bytes_per_entry() const {
  if (dense_) return DenseBytes(1, options_);
  return used_ == 0 ? SlotBytes(options_)
                    : static_cast<double>(bytes()) / static_cast<double>(used_);
}

}  // namespace hhadp
