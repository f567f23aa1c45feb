// Value-table files: HDF5 and CSV round trips; mismatched, truncated and corrupted
// files are clear InputErrors, never crashes; TablePolicy lookups and fallbacks.
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/error.h"
#include "common/rule_policies.h"
#include "common/simulator.h"
#include "tests/trainer/small_instance.h"
#include "trainer/learning/table_io.h"
#include "trainer/policies/table_policy.h"

namespace hhadp {
namespace {

namespace fs = std::filesystem;

struct Trained {
  Scenario sc = testing::SmallScenario(0.02);
  LearningProblem problem{sc, testing::SmallAggregation()};
  LearnerOptions opt;
  ValueTable table{problem.aggregation().size(), TableOptions{}};
  Trained() {
    opt.iterations = 60;
    Train(problem, opt, table);
  }
};

fs::path TempPath(const std::string& name) {
  // Per process: two test runs at once (CI jobs, parallel ctest) must not share files.
  const fs::path dir =
      fs::temp_directory_path() / ("hhadp_trainer_tests_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

void ExpectInputError(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no InputError (expected one mentioning '" << needle << "')";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(TableIo, Hdf5AndCsvRoundTrip) {
  Trained t;
  const TableFile f = MakeTableFile(t.problem, Algorithm::kAdp, t.table, 60);
  ASSERT_GT(f.entries.size(), 100u);
  for (const char* name : {"rt.h5", "rt.csv"}) {
    const fs::path p = TempPath(name);
    WriteTableFile(p.string(), f);
    const TableFile g = ReadTableFile(p.string());
    EXPECT_EQ(g.entries, f.entries) << name;  // values bit-exact (%.17g in CSV)
    EXPECT_EQ(g.meta.scenario_hash, t.sc.hash);
    EXPECT_EQ(g.meta.aggregation_json, f.meta.aggregation_json);
    EXPECT_EQ(g.meta.cells, t.table.cells());
    const auto loaded = LoadTable(p.string(), t.problem, Algorithm::kAdp, TableOptions{});
    for (const auto& e : f.entries) {
      ASSERT_EQ(loaded->value(e.cell), e.value);
      ASSERT_EQ(loaded->visits(e.cell), e.visits);
    }
  }
}

TEST(TableIo, RefusesAMismatchedTable) {
  Trained t;
  const fs::path p = TempPath("mismatch.h5");
  WriteTableFile(p.string(), MakeTableFile(t.problem, Algorithm::kAdp, t.table, 60));
  const Scenario other = testing::SmallScenario(0.03);  // another scenario hash
  LearningProblem other_problem(other, testing::SmallAggregation());
  ExpectInputError([&] { LoadTable(p.string(), other_problem, Algorithm::kAdp, TableOptions{}); },
                   "learned for scenario");
  AggregationConfig coarser = testing::SmallAggregation();
  coarser.speed_width_kmh = 4.0;
  LearningProblem coarse_problem(t.sc, coarser);
  ExpectInputError([&] { LoadTable(p.string(), coarse_problem, Algorithm::kAdp, TableOptions{}); },
                   "aggregation differs");
  ExpectInputError([&] { LoadTable(p.string(), t.problem, Algorithm::kQLearning, TableOptions{}); },
                   "expected 'qlearning'");
}

TEST(TableIo, TruncatedAndCorruptedFilesAreInputErrors) {
  Trained t;
  const TableFile f = MakeTableFile(t.problem, Algorithm::kAdp, t.table, 60);
  const fs::path good = TempPath("good.h5");
  WriteTableFile(good.string(), f);
  const auto size = fs::file_size(good);
  std::string bytes(size, '\0');
  {
    std::ifstream in(good, std::ios::binary);
    in.read(bytes.data(), static_cast<std::streamsize>(size));
  }
  auto write = [](const fs::path& p, const std::string& b) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out.write(b.data(), static_cast<std::streamsize>(b.size()));
  };
  // Truncated at several points: always an InputError.
  for (double frac : {0.0, 0.01, 0.3, 0.6, 0.95}) {
    const fs::path p = TempPath("trunc.h5");
    write(p, bytes.substr(0, static_cast<size_t>(frac * static_cast<double>(size))));
    EXPECT_THROW(ReadTableFile(p.string()), InputError) << frac;
  }
  // Flipped bytes across the file: an InputError or (if the bytes were unused
  // padding) the original content; never a crash or silently different values.
  int errors = 0;
  for (size_t pos = 64; pos < size; pos += size / 40) {
    std::string b = bytes;
    for (size_t k = pos; k < std::min(size, pos + 8); ++k) b[k] = static_cast<char>(b[k] ^ 0x5a);
    const fs::path p = TempPath("corrupt.h5");
    write(p, b);
    try {
      const TableFile g = ReadTableFile(p.string());
      EXPECT_EQ(g.entries, f.entries) << "corruption at " << pos << " went unnoticed";
    } catch (const InputError&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 10);
  // CSV: a cut file lacks its end marker; a garbled number names its line.
  const fs::path csv = TempPath("t.csv");
  WriteTableFile(csv.string(), f);
  std::string text;
  {
    std::ifstream in(csv);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  write(csv, text.substr(0, text.size() / 2));
  ExpectInputError([&] { ReadTableFile(csv.string()); }, "truncated");
  std::string garbled = text;
  garbled[garbled.find("\n", garbled.find("cell,value_N2")) + 1] = 'x';
  write(csv, garbled);
  ExpectInputError([&] { ReadTableFile(csv.string()); }, "t.csv:");
  ExpectInputError([&] { ReadTableFile(TempPath("missing.h5").string()); }, "cannot open");
}

TEST(TablePolicy, GreedyLookupWithCountedFallbacks) {
  Trained t;
  // An empty table: every candidate unvisited, so every decision falls back to LCS
  // (except a last one whose prediction reaches the route: terminal, V = 0 is known).
  ValueTable empty(t.problem.aggregation().size(), TableOptions{});
  TablePolicy none(t.problem, empty, Algorithm::kAdp,
                   std::make_unique<RulePolicy>(RuleKind::kLcs, RulePolicyOptions{}));
  RulePolicy lcs(RuleKind::kLcs, RulePolicyOptions{});
  TripOptions topt;
  topt.seed = 3;
  const TripSummary a = RunTrip(t.problem.model(), none, topt);
  const TripSummary b = RunTrip(t.problem.model(), lcs, topt);
  EXPECT_GE(a.fallbacks, a.epochs - 1);
  EXPECT_EQ(a.objective_N2, b.objective_N2);
  // The trained table decides most epochs itself and stays legal.
  TablePolicy learned(t.problem, t.table, Algorithm::kAdp,
                      std::make_unique<RulePolicy>(RuleKind::kLcs, RulePolicyOptions{}));
  const TripSummary c = RunTrip(t.problem.model(), learned, topt);
  EXPECT_LT(c.fallbacks, c.epochs / 2);
  for (const auto& v : c.violations)
    EXPECT_TRUE(v.rule == Rule::kSpeedLimit || v.rule == Rule::kArrival) << RuleName(v.rule);
}

}  // namespace
}  // namespace hhadp
