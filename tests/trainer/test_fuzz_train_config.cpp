// Fuzzing ParseTrainConfig on the shipped training files: every input is either a
// configuration that passes Validate() and round-trips through TrainConfigToToml, or an
// InputError; never another exception, a crash or a sanitizer report.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <sstream>

#include "common/error.h"
#include "common/json_archive.h"
#include "common/scenario.h"
#include "tests/support/fuzz.h"
#include "trainer/learning/train_config.h"

namespace hhadp {
namespace {

const std::string kScenarios = std::string(HHADP_SOURCE_DIR) + "/scenarios/";

std::string ReadFile(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void FuzzTrainingFiles(int shard) {
  const std::vector<std::pair<std::string, std::string>> files = {
      {"case1.toml", "train/case1.train.toml"},
      {"case2.toml", "train/case2.train.toml"},
      {"small/small.toml", "small/small.train.toml"}};
  std::vector<Scenario> scenarios;
  std::vector<std::string> corpus;
  for (const auto& [scenario, training] : files) {
    scenarios.push_back(LoadScenario(kScenarios + scenario));
    corpus.push_back(ReadFile(kScenarios + training));
    corpus.push_back(TrainConfigToToml(LoadTrainConfig(kScenarios + training, scenarios.back())));
    corpus.push_back(TrainConfigToToml(DefaultTrainConfig(scenarios.back())));
  }
  const testing::Mutator mutator(corpus);
  // The scenario an input is read for follows from the input, so the input alone
  // reproduces a failure.
  const auto check = [&](const std::string& text) -> std::string {
    const Scenario& sc = scenarios[std::hash<std::string>{}(text) % scenarios.size()];
    const TrainConfig c = ParseTrainConfig(text, "fuzz", sc);
    try {
      c.Validate("fuzz");
    } catch (const InputError& e) {
      return std::string("accepted, but Validate() rejects it: ") + e.what();
    }
    try {
      const TrainConfig back = ParseTrainConfig(TrainConfigToToml(c), "fuzz", sc);
      if (FieldsToJson(back).dump() != FieldsToJson(c).dump())
        return "accepted, but TrainConfigToToml does not read back to the same configuration";
    } catch (const InputError& e) {
      return std::string("accepted, but its TrainConfigToToml is rejected: ") + e.what();
    }
    return "";
  };
  testing::Fuzz(
      "train_config", 100000, [&](std::mt19937_64& rng) { return mutator.Make(rng); }, check, shard,
      2);
}

// One target in two halves, so that ctest -j2 runs them side by side.
TEST(FuzzTrainConfig, MutatedTrainingFilesAreConfigsOrInputErrors1of2) {
  FuzzTrainingFiles(0);
}
TEST(FuzzTrainConfig, MutatedTrainingFilesAreConfigsOrInputErrors2of2) {
  FuzzTrainingFiles(1);
}

}  // namespace
}  // namespace hhadp
