#pragma once
// Lookup-table value function V̄(cell) with visit counts n'(cell) (paper Eq 25,
// "Exploration"), stored as dense arrays over every addressable cell or as a sparse
// open-addressing table of the visited cells (flat arrays, linear probing), whichever
// the visited share makes smaller. Every change is stamped with a monotonically
// increasing version so that remote replicas can be brought up to date with the cells
// changed since the version they hold (delta sync).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/name_value.h"

namespace hhadp {

// Read-only view: what SimulatePath needs. A worker's replica implements it too.
class TableReader {
 public:
  virtual ~TableReader() = default;
  // V̄(cell), 0 for a cell never updated (Algorithm 1 step 1: V̄^0 = 0).
  virtual double value(std::uint64_t cell) const = 0;
  // n'(cell): how many observations have been applied to the cell.
  virtual std::uint32_t visits(std::uint64_t cell) const = 0;
  // Number of addressable cells (the aggregation's size).
  virtual std::uint64_t cells() const = 0;
};

// State of the BAKF adaptive stepsize (George & Powell 2006) for one cell.
struct BakfState {
  double bias = 0.0;      // β̄: smoothed error V̄^{n−1} − v̂^n
  double sq_error = 0.0;  // δ̄: smoothed squared error
  double lambda = 0.0;    // λ: variance factor of the estimate
  double nu = 1.0;        // McClain stepsize for β̄ and δ̄
};

enum class TableStorage { kAuto, kDense, kHash };
inline constexpr EnumNameTable<TableStorage, 3> kTableStorageNames{{{TableStorage::kAuto, "auto"},
                                                                    {TableStorage::kDense, "dense"},
                                                                    {TableStorage::kHash, "hash"}}};
constexpr const auto& EnumNames(TableStorage) {
  return kTableStorageNames;
}

struct TableOptions {
  // kAuto starts sparse and turns dense when the visited cells would need more memory
  // sparse than the dense arrays do (and those fit dense_max_mb and memory_limit_mb);
  // kDense and kHash (the sparse table) keep their storage.
  TableStorage storage = TableStorage::kAuto;
  // kAuto uses dense arrays only when they need at most this much memory (not a
  // training-file key; benchmarks raise it).
  double dense_max_mb = 1024.0;
  // Hard limit on the table's memory: a dense table above it is an InputError
  // before training; a hash table growing past it is an InputError when it happens.
  double memory_limit_mb = 4096.0;
  bool bakf = false;  // keep BakfState per cell (adaptive stepsize); set from learner.stepsize

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(storage));
    a->Visit(HHADP_NVP(memory_limit_mb));
  }
};

struct CellEntry {
  std::uint64_t cell = 0;
  double value = 0.0;
  std::uint32_t visits = 0;
  bool operator==(const CellEntry&) const = default;
};

class ValueTable : public TableReader {
 public:
  // Mutable access to one cell's fields (stable until the next Touch of a new cell
  // in a sparse table, i.e. use it at once).
  struct Slot {
    double* value;
    std::uint32_t* visits;
    BakfState* bakf;  // nullptr unless options.bakf
  };

  ValueTable(std::uint64_t cells, const TableOptions& options);

  double value(std::uint64_t cell) const override;
  std::uint32_t visits(std::uint64_t cell) const override;
  std::uint64_t cells() const override { return cells_; }

  // The cell's fields for an update; stamps the cell with version()+1, the version
  // that the next BumpVersion() publishes.
  Slot Touch(std::uint64_t cell);
  // Publishes the changes made since the last call (one call per applied path).
  void BumpVersion() { ++version_; }
  std::uint64_t version() const { return version_; }
  // Cells changed after `since` (i.e. in versions since+1 .. version()), ascending.
  void ChangedSince(std::uint64_t since, std::vector<CellEntry>& out) const;
  // Writes a cell as is (loading a file, applying a delta); bumps nothing.
  void Set(std::uint64_t cell, double value, std::uint32_t visits);
  // The cell's BAKF state: nullptr without options.bakf or for a cell never touched.
  const BakfState* bakf(std::uint64_t cell) const;

  bool dense() const { return dense_; }
  std::uint64_t touched() const;   // cells with at least one visit
  std::uint64_t stored() const;    // cells held (dense: every cell; sparse: touched or set)
  std::size_t bytes() const;       // memory in use by the table
  double bytes_per_entry() const;  // dense: per addressable cell; sparse: per stored cell
  // Every visited cell, ascending.
  void Visited(std::vector<CellEntry>& out) const;
  const TableOptions& options() const { return options_; }

  // Memory a dense table of `cells` cells needs with these options.
  static double DenseBytes(std::uint64_t cells, const TableOptions& options);
  // Memory of one slot of the sparse table (key + the dense fields).
  static double SlotBytes(const TableOptions& options);

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  // Index of `cell`'s field arrays: dense, the cell; sparse, its slot or kNone.
  static constexpr std::size_t kNone = ~std::size_t{0};
  std::size_t Find(std::uint64_t cell) const;
  std::size_t Insert(std::uint64_t cell);   // sparse: the cell's slot, added if absent
  void Resize(std::size_t dense_or_slots);  // field arrays to this many entries
  // Moves every stored cell into fresh field arrays: `slots` sparse slots (a power of
  // two), or dense arrays over every cell (kAuto turning dense).
  void Relocate(bool to_dense, std::size_t slots = 0);
  // The cells whose field index passes keep(i), ascending by cell.
  template <class Keep>
  void CollectIf(Keep keep, std::vector<CellEntry>& out) const;
  std::size_t Probe(std::uint64_t cell) const {  // first slot of a cell (Fibonacci hashing)
    return static_cast<std::size_t>((cell * 0x9E3779B97F4A7C15ull) >> shift_);
  }

  std::uint64_t cells_;
  TableOptions options_;
  bool dense_;
  std::uint64_t version_ = 0;
  double dense_bytes_ = 0.0;  // what the dense arrays would need
  double limit_bytes_ = 0.0;  // memory_limit_mb
  bool may_turn_dense_ = false;
  // Field arrays, one entry per cell (dense) or per slot (sparse).
  std::vector<double> values_;
  std::vector<std::uint32_t> visits_;
  std::vector<std::uint64_t> versions_;
  std::vector<BakfState> bakf_;
  // Sparse: slot keys (kEmpty if free), a power of two of them, at most 3/4 full.
  std::vector<std::uint64_t> keys_;
  std::size_t used_ = 0;
  int shift_ = 64;
};

}  // namespace hhadp
