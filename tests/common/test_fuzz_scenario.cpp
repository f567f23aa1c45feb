// Fuzzing ParseScenario (files and the run announcement's scenario_toml): every input
// is either a scenario that passes Validate() and round-trips through ScenarioToToml,
// or an InputError; never another exception, a crash or a sanitizer report.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/error.h"
#include "common/scenario.h"
#include "tests/support/fuzz.h"

namespace hhadp {
namespace {

namespace fs = std::filesystem;

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every shipped scenario as written and as resolved (what an announcement carries).
std::vector<std::string> ScenarioCorpus() {
  std::vector<std::string> corpus;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(HHADP_SOURCE_DIR) / "scenarios")) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".toml" || name.ends_with(".train.toml")) continue;
    corpus.push_back(ReadFile(e.path()));
    corpus.push_back(ScenarioToToml(LoadScenario(e.path().string())));
  }
  return corpus;
}

std::string CheckScenario(const std::string& text) {
  const Scenario sc = ParseScenario(text, "fuzz");
  try {
    sc.Validate("fuzz");
  } catch (const InputError& e) {
    return std::string("accepted, but Validate() rejects it: ") + e.what();
  }
  if (sc.hash != ScenarioHash(sc)) return "accepted with a stale hash";
  try {
    if (ParseScenario(ScenarioToToml(sc), "fuzz").hash != sc.hash)
      return "accepted, but ScenarioToToml does not read back to the same scenario";
  } catch (const InputError& e) {
    return std::string("accepted, but its ScenarioToToml is rejected: ") + e.what();
  }
  return "";
}

void FuzzScenarios(int shard) {
  const std::vector<std::string> corpus = ScenarioCorpus();
  ASSERT_GE(corpus.size(), 6u);
  const testing::Mutator mutator(corpus);
  testing::Fuzz(
      "scenario", 100000, [&](std::mt19937_64& rng) { return mutator.Make(rng); }, CheckScenario,
      shard, 2);
}

// One target in two halves, so that ctest -j2 runs them side by side.
TEST(FuzzScenario, MutatedScenariosAreScenariosOrInputErrors1of2) {
  FuzzScenarios(0);
}
TEST(FuzzScenario, MutatedScenariosAreScenariosOrInputErrors2of2) {
  FuzzScenarios(1);
}

}  // namespace
}  // namespace hhadp
