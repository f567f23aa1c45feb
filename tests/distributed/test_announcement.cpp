// The run announcement carries the resolved scenario and training configuration as
// TOML written by toml++: every shipped file, and names no string pasting survives,
// come back exactly; a worker refuses an announcement whose table does not fit its
// own problem.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "common/error.h"
#include "common/json_archive.h"
#include "common/toml_archive.h"
#include "trainer/distributed/coordinator.h"
#include "trainer/learning/train_config.h"
#include "worker/worker.h"

namespace hhadp {
namespace {

const std::string kScenarios = std::string(HHADP_SOURCE_DIR) + "/scenarios/";

// What the coordinator sends and the worker reads back.
void ExpectRoundTrip(const Scenario& sc, const TrainConfig& tc) {
  const Scenario back = ParseScenario(ScenarioToToml(sc), "run announcement");
  EXPECT_EQ(back.hash, sc.hash);
  EXPECT_EQ(back.name, sc.name);
  EXPECT_EQ(FieldsToJson(back).dump(), FieldsToJson(sc).dump());
  const TrainConfig tback = ParseTrainConfig(TrainConfigToToml(tc), "run announcement", back);
  EXPECT_EQ(FieldsToJson(tback).dump(), FieldsToJson(tc).dump());
}

TEST(Announcement, EveryShippedScenarioAndTrainingFileRoundTrips) {
  const std::vector<std::pair<std::string, std::string>> files = {
      {"case1.toml", "train/case1.train.toml"},
      {"case2.toml", "train/case2.train.toml"},
      {"small/small.toml", "small/small.train.toml"}};
  for (const auto& [scenario, training] : files) {
    SCOPED_TRACE(scenario);
    const Scenario sc = LoadScenario(kScenarios + scenario);
    ExpectRoundTrip(sc, LoadTrainConfig(kScenarios + training, sc));
    ExpectRoundTrip(sc, DefaultTrainConfig(sc));
  }
}

TEST(Announcement, HostileNamesRoundTrip) {
  Scenario sc = LoadScenario(kScenarios + "case1.toml");
  for (const std::string& name : std::vector<std::string>{
           "c \"1\"", "c '1'", "c1 `touch pwned`", "$(touch pwned)", "a\nb = 1\n[train]",
           "\\\"\"\"", "line\r\nbreak\ttab", "Zug Ü 列車", std::string("nul\0byte", 8)}) {
    SCOPED_TRACE(name);
    sc.name = name;
    sc.description = name;
    ExpectRoundTrip(sc, DefaultTrainConfig(sc));
  }
}

// The TOML writer keeps every double exactly, infinities and NaN included.
struct Numbers {
  double inf = std::numeric_limits<double>::infinity();
  double minus_inf = -std::numeric_limits<double>::infinity();
  double nan = std::numeric_limits<double>::quiet_NaN();
  double tiny = 4.9e-324;
  double third = 1.0 / 3.0;
  std::vector<double> list = {0.1, -0.0, 1e308};
  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(inf));
    a->Visit(HHADP_NVP(minus_inf));
    a->Visit(HHADP_NVP(nan));
    a->Visit(HHADP_NVP(tiny));
    a->Visit(HHADP_NVP(third));
    a->Visit(HHADP_NVP(list));
  }
};

TEST(Announcement, TomlKeepsEveryDoubleInfAndNanIncluded) {
  const Numbers n;
  Numbers back;
  back.inf = back.minus_inf = back.nan = back.tiny = back.third = 0.0;
  back.list.clear();
  FieldsFromToml(FieldsToToml(n), "numbers", &back);
  EXPECT_EQ(back.inf, n.inf);
  EXPECT_EQ(back.minus_inf, n.minus_inf);
  EXPECT_TRUE(std::isnan(back.nan));
  EXPECT_EQ(back.tiny, n.tiny);
  EXPECT_EQ(back.third, n.third);
  ASSERT_EQ(back.list.size(), 3u);
  EXPECT_EQ(back.list[0], 0.1);
  EXPECT_TRUE(std::signbit(back.list[1]));
  EXPECT_EQ(back.list[2], 1e308);
}

// A worker told to join a run whose table it cannot address refuses it: the user
// started it with a mismatched build or configuration.
TEST(Announcement, AWorkerRefusesATableOfAnotherSize) {
  auto hub = MakeInProcHub();
  TransportOptions to;
  to.in_process = true;
  to.run_id = "r1";
  to.role = TransportRole::kCoordinator;
  auto coordinator = MakeInProcTransport(hub, to);
  to.role = TransportRole::kWorker;
  auto worker_transport = MakeInProcTransport(hub, to);
  const Scenario sc = LoadScenario(kScenarios + "case1.toml");
  const TrainConfig tc = DefaultTrainConfig(sc);
  wire::RunAnnouncement a;
  a.run_id = "r1";
  a.scenario_hash = sc.hash;
  a.scenario_toml = ScenarioToToml(sc);
  a.training_toml = TrainConfigToToml(tc);
  a.aggregation_json = LearningProblem(sc, tc).aggregation().Describe(sc).dump();
  a.table_cells = 12345;  // not what the problem needs
  a.coordinator_incarnation = 1;
  a.mode = "sync";
  coordinator->publish(a);
  WorkerOptions wo;
  wo.worker_id = "w1";
  wo.run_id = "r1";
  wo.quiet = true;
  Worker w(*worker_transport, wo);
  try {
    w.Run();
    ADD_FAILURE() << "the worker joined a table of the wrong size";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("12345"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hhadp
