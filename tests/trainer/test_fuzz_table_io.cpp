// Fuzzing ReadTableFile on mutated copies of a small table this test writes (HDF5 and
// CSV): every input is either a table that passes the loader's own checks (known
// algorithm, action count, aggregation with axes, cells ascending inside the table,
// finite values) or an InputError; never another exception, a crash or a sanitizer
// report. Which HDF5 corruptions are covered: docs/DISTRIBUTED.md "Fuzzing".
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "tests/support/fuzz.h"
#include "tests/trainer/small_instance.h"
#include "trainer/learning/table_io.h"

namespace hhadp {
namespace {

namespace fs = std::filesystem;

fs::path FuzzDir() {
  const fs::path dir =
      fs::temp_directory_path() / ("hhadp_fuzz_table_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A table of a few visited cells, written in `ext`'s format and read back as bytes.
std::string SmallTableBytes(const std::string& ext) {
  const Scenario sc = testing::SmallScenario(0.02);
  const LearningProblem problem(sc, testing::SmallAggregation());
  ValueTable table(problem.aggregation().size(), TableOptions{});
  for (std::uint64_t c = 0; c < table.cells(); c += 1 + table.cells() / 40)
    table.Set(c, 1e3 + static_cast<double>(c), static_cast<std::uint32_t>(c % 7 + 1));
  const fs::path p = FuzzDir() / ("valid" + ext);
  WriteTableFile(p.string(), MakeTableFile(problem, Algorithm::kAdp, table, 5));
  return ReadFile(p);
}

// The loader's promises about a table it returns.
std::string CheckTable(const TableFile& f) {
  const TableMeta& m = f.meta;
  if (m.algorithm != "adp" && m.algorithm != "qlearning") return "algorithm '" + m.algorithm + "'";
  if (m.action_count < 1) return "action_count 0";
  const auto agg = nlohmann::json::parse(m.aggregation_json, nullptr, false);
  if (agg.is_discarded() || !agg.is_object() || !agg.contains("axes") || !agg["axes"].is_array())
    return "aggregation without axes: " + m.aggregation_json;
  for (std::size_t i = 0; i < f.entries.size(); ++i) {
    const CellEntry& e = f.entries[i];
    if (e.cell >= m.cells) return "cell outside the table";
    if (i > 0 && e.cell <= f.entries[i - 1].cell) return "cells not ascending";
    if (!std::isfinite(e.value)) return "value not finite";
  }
  return "";
}

void FuzzTableFormat(const char* target, const std::string& ext, std::uint64_t count) {
  const std::string valid = SmallTableBytes(ext);
  ASSERT_FALSE(valid.empty());
  const testing::Mutator mutator({valid});
  const std::string path = (FuzzDir() / ("input" + ext)).string();
  testing::Fuzz(
      target, count, [&](std::mt19937_64& rng) { return mutator.Make(rng); },
      [&](const std::string& bytes) {
        std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
        return CheckTable(ReadTableFile(path));
      });
}

TEST(FuzzTableIo, MutatedHdf5TablesAreTablesOrInputErrors) {
  FuzzTableFormat("table_hdf5", ".h5", 10000);
}

TEST(FuzzTableIo, MutatedCsvTablesAreTablesOrInputErrors) {
  FuzzTableFormat("table_csv", ".csv", 10000);
}

}  // namespace
}  // namespace hhadp
