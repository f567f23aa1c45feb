#pragma once
// Value-table files (docs/LEARNING.md "Table files"): HDF5 (.h5/.hdf5) and CSV (.csv),
// both self-describing: the visited cells with value (N²) and visit count, the
// aggregation (axes, units, bin edges) and the scenario hash they were learned for.
// Reading never crashes on a bad file: a missing, truncated or corrupted file, or one
// that does not match the problem, is an InputError that says what is wrong.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "trainer/learning/learner.h"
#include "trainer/learning/value_table.h"

namespace hhadp {

struct TableMeta {
  std::string format = "hhadp-value-table";
  int format_version = 1;
  std::string hhadp_version;
  std::string scenario_name;
  std::string scenario_hash;
  std::string algorithm;           // "adp" (post-decision cells) or "qlearning" (cell × action)
  std::string aggregation_json;    // Aggregation::Describe(), compact
  std::uint64_t cells = 0;         // addressable cells of the table
  std::uint64_t action_count = 1;  // Q tables: joint actions per state cell
  std::uint64_t table_version = 0;
  std::uint64_t iterations = 0;
};

struct TableFile {
  TableMeta meta;
  std::vector<CellEntry> entries;  // visited cells, ascending
};

// Snapshot of a trained table with its description.
TableFile MakeTableFile(const LearningProblem& problem, Algorithm algorithm,
                        const ValueTable& table, std::uint64_t iterations);
// By extension: .h5/.hdf5 → HDF5, .csv → CSV. Throws InputError on failure.
void WriteTableFile(const std::string& path, const TableFile& file);
TableFile ReadTableFile(const std::string& path);

// Checks that `file` was learned for this problem and algorithm (scenario hash,
// aggregation, algorithm, size) and throws an InputError naming the mismatch.
void CheckTableMatches(const TableFile& file, const LearningProblem& problem, Algorithm algorithm,
                       const std::string& where);
// A table filled from a matching file.
std::unique_ptr<ValueTable> LoadTable(const std::string& path, const LearningProblem& problem,
                                      Algorithm algorithm, const TableOptions& options);

}  // namespace hhadp
