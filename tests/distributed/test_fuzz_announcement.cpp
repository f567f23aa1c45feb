// Fuzzing what a worker does with a run announcement (DecodeAnnouncement, the core of
// Worker::Join): mutated scenario_toml, training_toml, aggregation_json, mode and table
// size of the shipped runs either give a problem whose parts pass their Validate() and
// whose table has the announced size, or an InputError; never another exception, a
// crash or a sanitizer report.
#include <gtest/gtest.h>

#include <string>

#include "common/error.h"
#include "common/scenario.h"
#include "tests/support/fuzz.h"
#include "trainer/learning/train_config.h"
#include "worker/worker.h"

namespace hhadp {
namespace {

const std::string kScenarios = std::string(HHADP_SOURCE_DIR) + "/scenarios/";

// An announcement as one string (fields length-prefixed) so that a failing input
// prints and reproduces as one.
std::string Encode(const wire::RunAnnouncement& a) {
  std::string out;
  for (const std::string* f :
       {&a.scenario_hash, &a.scenario_toml, &a.training_toml, &a.aggregation_json, &a.mode})
    out += std::to_string(f->size()) + ":" + *f;
  return out + std::to_string(a.table_cells);
}

wire::RunAnnouncement Decode(const std::string& s) {
  wire::RunAnnouncement a;
  a.run_id = "fuzz";
  a.coordinator_incarnation = 1;
  std::size_t at = 0;
  for (std::string* f :
       {&a.scenario_hash, &a.scenario_toml, &a.training_toml, &a.aggregation_json, &a.mode}) {
    const std::size_t colon = s.find(':', at);
    const std::size_t n = std::stoull(s.substr(at, colon - at));
    *f = s.substr(colon + 1, n);
    at = colon + 1 + n;
  }
  a.table_cells = std::stoull(s.substr(at));
  return a;
}

wire::RunAnnouncement Announce(const std::string& scenario, const std::string& training) {
  const Scenario sc = LoadScenario(kScenarios + scenario);
  const TrainConfig tc = LoadTrainConfig(kScenarios + training, sc);
  const LearningProblem problem(sc, tc);
  wire::RunAnnouncement a;
  a.scenario_hash = sc.hash;
  a.scenario_toml = ScenarioToToml(sc);
  a.training_toml = TrainConfigToToml(tc);
  a.aggregation_json = problem.aggregation().Describe(sc).dump();
  a.table_cells = TableCells(problem, tc.learner.algorithm);
  a.mode = "async";
  return a;
}

void FuzzAnnouncements(const char* target, const std::vector<wire::RunAnnouncement>& runs,
                       std::uint64_t count, int shard, int shards) {
  std::vector<std::string> scenarios, trainings, aggregations;
  for (const auto& a : runs) {
    ASSERT_NO_THROW(DecodeAnnouncement(Decode(Encode(a))));
    scenarios.push_back(a.scenario_toml);
    trainings.push_back(a.training_toml);
    aggregations.push_back(a.aggregation_json);
  }
  const testing::Mutator scenario_mutator(scenarios), training_mutator(trainings),
      aggregation_mutator(aggregations), mode_mutator({"sync", "async"});
  const auto make = [&](std::mt19937_64& rng) {
    wire::RunAnnouncement a = runs[rng() % runs.size()];
    const unsigned what = 1 + static_cast<unsigned>(rng() % 31);  // a non-empty set of fields
    if (what & 1) {
      a.scenario_toml = scenario_mutator.Make(rng);
      // Half the time the hash fits the text, so the training file is read too.
      if (rng() % 2) {
        try {
          a.scenario_hash = ParseScenario(a.scenario_toml, "fuzz").hash;
        } catch (const InputError&) {
        }
      }
    }
    if (what & 2) a.training_toml = training_mutator.Make(rng);
    if ((what & 4) && rng() % 4 == 0) a.aggregation_json = aggregation_mutator.Make(rng);
    if ((what & 8) && rng() % 4 == 0) a.mode = mode_mutator.Make(rng);
    if ((what & 16) && rng() % 4 == 0) {
      const std::uint64_t edges[] = {0, 1, a.table_cells - 1, a.table_cells + 1, ~0ull, rng()};
      a.table_cells = edges[rng() % 6];
    }
    return Encode(a);
  };
  const auto check = [](const std::string& input) -> std::string {
    const wire::RunAnnouncement a = Decode(input);
    const AnnouncedProblem p = DecodeAnnouncement(a);
    try {
      p.scenario.Validate("fuzz");
      p.config.Validate("fuzz");
    } catch (const InputError& e) {
      return std::string("accepted, but Validate() rejects a part: ") + e.what();
    }
    if (!p.problem) return "accepted without a problem";
    if (p.cells != a.table_cells || TableCells(*p.problem, p.config.learner.algorithm) != p.cells)
      return "accepted with a table of another size";
    if (p.scenario.hash != a.scenario_hash) return "accepted with another scenario hash";
    if (a.mode != "sync" && a.mode != "async") return "accepted with mode '" + a.mode + "'";
    return "";
  };
  testing::Fuzz(target, count, make, check, shard, shards);
}

// An accepted announcement builds its learning problem, which costs far more than the
// parsing: the small run takes the bulk of the inputs, in halves that ctest -j2 runs
// side by side; the shipped cases' runs fewer. The sanitizer CI runs fewer of both
// (HHADP_FUZZ_INPUTS_ANNOUNCEMENT_SMALL, _CASES in .ci/run).
TEST(FuzzAnnouncement, MutatedSmallRunsAreProblemsOrInputErrors1of2) {
  FuzzAnnouncements("announcement_small", {Announce("small/small.toml", "small/small.train.toml")},
                    100000, 0, 2);
}
TEST(FuzzAnnouncement, MutatedSmallRunsAreProblemsOrInputErrors2of2) {
  FuzzAnnouncements("announcement_small", {Announce("small/small.toml", "small/small.train.toml")},
                    100000, 1, 2);
}
TEST(FuzzAnnouncement, MutatedCaseRunsAreProblemsOrInputErrors) {
  FuzzAnnouncements("announcement_cases",
                    {Announce("case1.toml", "train/case1.train.toml"),
                     Announce("case2.toml", "train/case2.train.toml")},
                    1000, 0, 1);
}

}  // namespace
}  // namespace hhadp
