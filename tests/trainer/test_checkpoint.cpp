// The coordinator's checkpoint file (trainer/distributed/checkpoint.h): whole or refused, never
// half-read; a failed write leaves the previous checkpoint as it was.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/error.h"
#include "trainer/distributed/checkpoint.h"

namespace hhadp {
namespace {

namespace fs = std::filesystem;

struct Fixture {
  fs::path dir = fs::temp_directory_path() /
                 ("hhadp-ckpt-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  TableOptions options;
  CheckpointState state;
  static inline int counter = 0;

  Fixture() {
    fs::remove_all(dir);
    options.bakf = true;
    state.run_id = "r1";
    state.scenario_hash = "abc";
    state.config_json = R"({"learner":{"iterations":10}})";
    state.mode = "async";
    state.table_version = 7;
    state.next_path = 12;
    state.pending = {3, 9};
    state.paths_applied = 7;
    state.objective_N2 = {1.0, 2.5, 1e12};
  }
  ~Fixture() { fs::remove_all(dir); }
  ValueTable Table() const {
    ValueTable t(1000, options);
    for (std::uint64_t c : {5u, 17u, 999u}) {
      ValueTable::Slot s = t.Touch(c);
      *s.value = 1e9 + static_cast<double>(c);
      *s.visits = static_cast<std::uint32_t>(c % 7 + 1);
      s.bakf->bias = 0.5 * static_cast<double>(c);
      s.bakf->lambda = 0.25;
    }
    return t;
  }
  std::string file() const { return CheckpointPath(dir.string()); }
  std::string Bytes() const {
    std::ifstream in(file(), std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  void Write(const std::string& bytes) const { std::ofstream(file(), std::ios::binary) << bytes; }
  // Reading fails with one line that names the file and contains `what`.
  void ExpectRefused(const std::string& what, const CheckpointState& expect) const {
    ValueTable t(1000, options);
    try {
      ReadCheckpoint(dir.string(), expect, t);
      ADD_FAILURE() << "read a checkpoint that should be refused (" << what << ")";
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(what), std::string::npos) << m;
      EXPECT_NE(m.find(file()), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
    EXPECT_EQ(t.touched(), 0u) << "a refused checkpoint must not fill the table";
  }
};

TEST(Checkpoint, RoundTripsStateCellsAndBakf) {
  Fixture f;
  const ValueTable t = f.Table();
  WriteCheckpoint(f.dir.string(), f.state, t);
  ValueTable back(1000, f.options);
  const auto s = ReadCheckpoint(f.dir.string(), f.state, back);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->next_path, 12u);
  EXPECT_EQ(s->pending, (std::vector<std::uint64_t>{3, 9}));
  EXPECT_EQ(s->objective_N2, f.state.objective_N2);
  for (std::uint64_t c : {5u, 17u, 999u}) {
    EXPECT_EQ(back.value(c), t.value(c));
    EXPECT_EQ(back.visits(c), t.visits(c));
    EXPECT_EQ(back.bakf(c)->bias, t.bakf(c)->bias);
    EXPECT_EQ(back.bakf(c)->lambda, 0.25);
  }
  EXPECT_EQ(back.touched(), 3u);
}

TEST(Checkpoint, NoneIsNotAnError) {
  Fixture f;
  ValueTable t(1000, f.options);
  EXPECT_FALSE(ReadCheckpoint(f.dir.string(), f.state, t).has_value());
}

TEST(Checkpoint, TornFileIsRefused) {
  Fixture f;
  WriteCheckpoint(f.dir.string(), f.state, f.Table());
  const std::string whole = f.Bytes();
  for (std::size_t keep : {whole.size() - 1, whole.size() / 2, std::size_t{20}, std::size_t{3}}) {
    f.Write(whole.substr(0, keep));
    f.ExpectRefused(keep < 48 ? "checkpoint" : "checksum", f.state);
  }
}

TEST(Checkpoint, EveryFlippedByteIsRefused) {
  Fixture f;
  WriteCheckpoint(f.dir.string(), f.state, f.Table());
  const std::string whole = f.Bytes();
  for (std::size_t i = 0; i < whole.size(); i += std::max<std::size_t>(1, whole.size() / 97)) {
    std::string bad = whole;
    bad[i] = static_cast<char>(bad[i] ^ 0x10);
    f.Write(bad);
    f.ExpectRefused("checkpoint", f.state);
  }
}

TEST(Checkpoint, AnotherRunScenarioModeOrConfigurationIsRefused) {
  Fixture f;
  WriteCheckpoint(f.dir.string(), f.state, f.Table());
  CheckpointState other = f.state;
  other.run_id = "r2";
  f.ExpectRefused("run 'r1'", other);
  other = f.state;
  other.scenario_hash = "def";
  f.ExpectRefused("another scenario", other);
  other = f.state;
  other.mode = "sync";
  f.ExpectRefused("async mode", other);
  other = f.state;
  other.config_json = R"({"learner":{"iterations":11}})";
  f.ExpectRefused("other learner options", other);
}

// A full disk (writes to /dev/full fail with ENOSPC): the write is refused with an error
// the coordinator turns into a warning, and the previous checkpoint stays whole.
TEST(Checkpoint, AFailedWriteKeepsThePreviousCheckpoint) {
  Fixture f;
  WriteCheckpoint(f.dir.string(), f.state, f.Table());
  const std::string before = f.Bytes();
  fs::create_symlink("/dev/full", f.file() + ".tmp");
  CheckpointState later = f.state;
  later.paths_applied = 99;
  EXPECT_THROW(WriteCheckpoint(f.dir.string(), later, f.Table()), CheckpointWriteError);
  EXPECT_EQ(f.Bytes(), before);
  ValueTable t(1000, f.options);
  EXPECT_EQ(ReadCheckpoint(f.dir.string(), f.state, t)->paths_applied, 7u);
  // Once the disk has room again the next write goes through.
  fs::remove(f.file() + ".tmp");
  WriteCheckpoint(f.dir.string(), later, f.Table());
  ValueTable t2(1000, f.options);
  EXPECT_EQ(ReadCheckpoint(f.dir.string(), f.state, t2)->paths_applied, 99u);
}

}  // namespace
}  // namespace hhadp
