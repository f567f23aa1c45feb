// The distributed commands as a user runs them: JSON logs of `hhadp coordinator`
// and `hhadp worker` (--log-format json); `hhadp train --workers 2` secured with
// DDS-Security (--security-dir from deploy/security/make-certs.sh), with a hostile
// scenario name, and watching its workers (restart, give up); a coordinator alone.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include <fmt/format.h>

#include "tests/distributed/process_util.h"

namespace hhadp::dtest {
namespace {

class DistributedCli : public ProcessTest {};

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

TEST_F(DistributedCli, JsonLogsOfCoordinatorAndWorkerParseAndCarryTheProgressFields) {
  const TempDir& dir = dir_;
  const std::string run = UniqueRun("jsonlog");
  const int domain = UniqueDomain();
  std::vector<std::string> c = {
      kHhadp,       "coordinator",  "--scenario", kCase1,   "--out", dir / "out",          "--mode",
      "async",      "--iterations", "300",        "--seed", "5",     "--progress-every-s", "0.2",
      "--no-plots", "--log-format", "json"};
  for (auto& s : DdsArgs("cyclone", run, domain)) c.push_back(s);
  std::vector<std::string> w = {
      kHhadp, "worker", "--worker-id", "w1", "--log-format", "json", "--coordinator-timeout-s",
      "60"};
  for (auto& s : DdsArgs("cyclone", run, domain)) w.push_back(s);
  Proc coord(c, dir / "coordinator.log");
  Proc worker(w, dir / "worker.log");
  ASSERT_EQ(coord.WaitOrKill(Left(180s)), 0) << coord.log();
  ASSERT_EQ(worker.WaitOrKill(Left(30s)), 0) << worker.log();

  // Every line the coordinator printed (stderr logs and the stdout summary) is one
  // JSON object.
  int progress = 0, finished = 0, start = 0, summary = 0;
  for (const std::string& line : Lines(coord.log())) {
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(line)) << "not JSON: " << line;
    ASSERT_TRUE(j.is_object()) << line;
    ASSERT_TRUE(j.contains("event")) << line;
    const std::string ev = j["event"];
    if (ev == "summary") {
      ++summary;
      EXPECT_EQ(j["paths_applied"], 300);
      continue;
    }
    EXPECT_TRUE(j.contains("time")) << line;
    EXPECT_TRUE(j.contains("level")) << line;
    EXPECT_EQ(j["source"], "coordinator") << line;
    if (ev == "start") ++start;
    if (ev == "progress" || ev == "finished") {
      (ev == "progress" ? progress : finished)++;
      for (const char* k :
           {"done", "total", "rate_per_s", "observations_per_s", "objective_moving_average",
            "objective_unit", "workers_alive", "staleness_mean", "staleness_max", "table_version",
            "refused", "eta_s", "elapsed_s"})
        EXPECT_TRUE(j.contains(k)) << k << " missing: " << line;
      EXPECT_EQ(j["total"], 300);
    }
    if (ev == "finished") {
      EXPECT_EQ(j["done"], 300);
      EXPECT_GE(j["workers_alive"].get<int>(), 1);
      EXPECT_GT(j["rate_per_s"].get<double>(), 0.0);
      EXPECT_GT(j["objective_moving_average"].get<double>(), 0.0);
      EXPECT_EQ(j["objective_unit"], "kN^2");
    }
  }
  EXPECT_EQ(start, 1);
  EXPECT_EQ(finished, 1);
  EXPECT_EQ(summary, 1);
  EXPECT_GE(progress, 1) << coord.log();

  // The worker's lines are JSON too (joined, finished).
  int worker_json = 0;
  for (const std::string& line : Lines(worker.log())) {
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(line)) << "not JSON: " << line;
    EXPECT_EQ(j["source"], "worker w1") << line;
    ++worker_json;
  }
  EXPECT_GE(worker_json, 2) << worker.log();
}

// The worker processes of a `train` process: its children (every thread's).
std::vector<pid_t> Children(pid_t parent) {
  std::vector<pid_t> out;
  for (const auto& task :
       std::filesystem::directory_iterator("/proc/" + std::to_string(parent) + "/task")) {
    std::istringstream in(ReadText(task.path().string() + "/children"));
    for (pid_t p; in >> p;) out.push_back(p);
  }
  return out;
}

// What transport_probe --mode chatter printed: "heard <Topic> <n>" per topic it reads.
std::map<std::string, long> ProbeHeard(const std::string& log) {
  std::map<std::string, long> out;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string what, topic;
    long n = 0;
    if (words >> what >> topic >> n && what == "heard") out[topic] = n;
  }
  return out;
}

// "forged <n>": results it forged (for the leases it read and the ids it was given).
long ProbeForged(const std::string& log) {
  const auto at = log.rfind("forged ");
  return at == std::string::npos ? -1 : std::stol(log.substr(at + 7));
}

std::vector<std::string> ProbeArgv(const std::string& vendor, const std::string& run, int domain,
                                   std::vector<std::string> extra) {
  std::vector<std::string> a = {
      HHADP_TRANSPORT_PROBE,  "--mode", "chatter", "--vendor",  vendor, "--domain",
      std::to_string(domain), "--run",  run,       "--seconds", "300"};
  if (vendor == "fastdds") {
    a.insert(a.end(), {"--participant-file", kDdsDir + "/fastdds-loopback.xml",
                       "--participant-profile", "hhadp_loopback"});
  } else {
    a.insert(a.end(), {"--cyclone-uri", "file://" + kDdsDir + "/cyclone-loopback.xml"});
  }
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

// `train --workers 2 --security-dir` on each vendor, with two processes on its domain and
// run: one holding the workers' own certificate that sends what a coordinator sends
// (Control stop, table updates to version 2^64-1, leases, another incarnation) and forges
// results, requests and heartbeats for the leases it reads; one without security that
// reads and publishes every topic. The run completes with the sync reference table, no
// worker exits early, the forged results are refused as from the wrong participant, and
// the unsecured process sees no sample.
class SecuredTraining : public ProcessTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(SecuredTraining, CompletesWithTheReferenceTableDespiteAHostileWorkerCertificate) {
  const std::string vendor = GetParam();
  const TempDir& dir = dir_;
  const std::string certs = dir / "certs";
  const std::string make = std::string(HHADP_SOURCE_DIR) + "/deploy/security/make-certs.sh";
  ASSERT_EQ(std::system(fmt::format("bash '{}' '{}' coordinator worker > '{}' 2>&1", make, certs,
                                    dir / "certs.log")
                            .c_str()),
            0)
      << ReadText(dir / "certs.log");
  // Domain <= 230 as the permissions require.
  const int domain = UniqueDomain();
  const std::string run = UniqueRun("sectrain");
  // No path is leased before both workers have joined (--min-workers 2), and they are
  // stopped below after the first round: the rest of the run is there for the hostile.
  constexpr int kIterations = 4000;
  std::vector<std::string> argv = {kHhadp,           "train",
                                   "--scenario",     kCase1,
                                   "--workers",      "2",
                                   "--dds",          vendor,
                                   "--domain",       std::to_string(domain),
                                   "--run-id",       run,
                                   "--security-dir", certs,
                                   "--mode",         "sync",
                                   "--iterations",   std::to_string(kIterations),
                                   "--seed",         "3",
                                   "--no-plots",     "--out",
                                   dir / "out"};
  // The workers are stopped below; they must not be declared lost meanwhile, or the
  // hostile process could take over a lost worker's id (as a restarted worker may). A
  // checkpoint per round tells when the first round is done: both workers have joined
  // (--min-workers 2), so their ids are bound to them before the hostile starts.
  argv.insert(argv.end(), {"--worker-timeout-s", "300", "--min-workers", "2",
                           "--checkpoint-every-paths", "32"});
  // The probes' participant set-up: Fast DDS's default (SHM and multicast) does not reach
  // a UDP-loopback participant; `train` on Cyclone uses the loopback config already.
  if (vendor == "fastdds") {
    argv.insert(argv.end(), {"--participant-profiles", kDdsDir + "/fastdds-loopback.xml",
                             "--participant-profile", "hhadp_loopback"});
  }
  Proc train(argv, dir / "train.log");
  // The workers wait (stopped) until the hostile process has authenticated and the
  // coordinator has refused results it forged in their names, so the hostile is there
  // for the rest of the run and a refusal is certain, however long a handshake takes.
  auto worker_id = [&](int i) {
    const std::string log = ReadText(dir / fmt::format("out/logs/worker-{}.log", i));
    const auto at = log.find("[worker ");
    const auto end = log.find("] joined", at);
    return at == std::string::npos || end == std::string::npos ? std::string()
                                                               : log.substr(at + 8, end - at - 8);
  };
  std::vector<pid_t> workers;
  ASSERT_TRUE(WaitFor(
      [&] {
        workers = Children(train.pid());
        return workers.size() == 2 && !worker_id(1).empty() && !worker_id(2).empty() &&
               CheckpointPaths(dir / "out/checkpoint") >= 32;
      },
      Left(120s)))
      << train.log();
  for (pid_t w : workers) ::kill(w, SIGSTOP);
  Proc hostile(ProbeArgv(vendor, run, domain,
                         {"--name", "worker", "--role", "worker", "--security-dir", certs,
                          "--publish", "RunAnnouncement,Lease,TableChunk,Control,Heartbeat",
                          "--forge-results", "1", "--forge-as", worker_id(1) + "," + worker_id(2)}),
               dir / "hostile.log");
  Proc unsecured(ProbeArgv(vendor, run, domain,
                           {"--name", "intruder", "--role", "observer", "--publish", "all"}),
                 dir / "unsecured.log");
  const bool refused =
      WaitFor([&] { return train.log().find("as wrong_sender") != std::string::npos; }, Left(120s));
  for (pid_t w : workers) ::kill(w, SIGCONT);
  ASSERT_TRUE(refused) << train.log() << hostile.log();
  ASSERT_EQ(train.WaitOrKill(Left(300s)), 0) << train.log();
  for (Proc* p : {&hostile, &unsecured}) {
    p->Signal(SIGINT);
    EXPECT_EQ(p->WaitOrKill(Left(20s)), 0) << p->log();
  }
  const nlohmann::json s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"], kIterations);
  EXPECT_EQ(s["worker_restarts"], 0) << train.log();
  EXPECT_GE(s["workers_seen"].get<int>(), 1);
  // The participant said it is secured, not only the flags.
  EXPECT_NE(train.log().find("(DDS-Security)"), std::string::npos) << train.log();
  // The hostile process read leases and forged results for them: refused, not applied.
  EXPECT_GT(ProbeForged(hostile.log()), 0) << hostile.log();
  EXPECT_GT(ProbeHeard(hostile.log())["Lease"], 0) << hostile.log();  // it read the leases
  EXPECT_GE(s["refused"]["wrong_sender"].get<int>(), 1) << s.dump(2);
  // The unsecured process saw nothing of any topic.
  const auto seen = ProbeHeard(unsecured.log());
  EXPECT_EQ(seen.size(), 7u) << unsecured.log();
  for (const auto& [topic, n] : seen) EXPECT_EQ(n, 0) << topic << "\n" << unsecured.log();
  // The products carry the configuration the run used, flags included.
  EXPECT_EQ(LoadTrainConfig(dir / "out/train.toml", LoadScenario(kCase1)).learner.iterations,
            static_cast<std::uint64_t>(kIterations));
  // Sync mode: the secured run reaches the same table as the rounds computed here.
  TrainConfig tc = DefaultTrainConfig(LoadScenario(kCase1));
  tc.learner.iterations = kIterations;
  tc.learner.seed = 3;
  const auto ref = SyncReference(LoadScenario(kCase1), tc, 32);
  const auto got = ReadTable(dir / "out");
  ASSERT_EQ(got.size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) {
    EXPECT_EQ(got[i].cell, ref[i].cell);
    EXPECT_EQ(got[i].value, ref[i].value);
  }
}

INSTANTIATE_TEST_SUITE_P(Vendors, SecuredTraining, ::testing::Values("fastdds", "cyclone"),
                         [](const auto& p) { return p.param; });

// Case 1 with another name, in `dir`.
std::string RenamedCase1(const TempDir& dir, const std::string& toml_name_value) {
  std::string text = ReadText(kCase1);
  const auto at = text.find("name = \"case1\"");
  EXPECT_NE(at, std::string::npos);
  text.replace(at, std::string("name = \"case1\"").size(), "name = " + toml_name_value);
  const std::string path = dir / "renamed.toml";
  std::ofstream(path) << text;
  return path;
}

// `train --workers 2` on a domain of its own (worker threads, with --threads: no DDS).
std::vector<std::string> LocalTrain(const std::string& scenario, const std::string& out,
                                    std::vector<std::string> extra) {
  std::vector<std::string> a = {kHhadp, "train",      "--scenario", scenario, "--workers",
                                "2",    "--no-plots", "--out",      out};
  if (std::find(extra.begin(), extra.end(), "--threads") == extra.end())
    a.insert(a.end(), {"--domain", std::to_string(UniqueDomain())});
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

// One quote in the scenario name used to reach the workers unescaped: they could not
// parse the announcement, exited, and the coordinator waited for them forever.
TEST_F(DistributedCli, TrainWithQuotesInTheScenarioNameCompletes) {
  const TempDir& dir = dir_;
  const std::string scenario = RenamedCase1(dir, "'c \"1\"'");
  Proc train(LocalTrain(scenario, dir / "out", {"--mode", "sync", "--iterations", "64"}),
             dir / "train.log");
  ASSERT_EQ(train.WaitOrKill(Left(120s)), 0) << train.log();
  const nlohmann::json s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["scenario"], "c \"1\"");
  // Without security the start line says so by leaving it out.
  EXPECT_NE(train.log().find("[coordinator] run "), std::string::npos) << train.log();
  EXPECT_EQ(train.log().find("DDS-Security"), std::string::npos) << train.log();
}

// `train --workers 2 --threads`: the workers are threads of the train process over the
// in-process transport. No worker process starts, both threads take paths, the run
// completes with the products, and the summaries name the transport "inproc".
TEST_F(DistributedCli, TrainWithWorkerThreadsStartsNoProcessAndCompletes) {
  const TempDir& dir = dir_;
  Proc train(LocalTrain(kCase1, dir / "out", {"--threads", "--iterations", "3000"}),
             dir / "train.log");
  ASSERT_EQ(train.WaitOrKill(Left(120s)), 0) << train.log();
  const nlohmann::json s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"], 3000);
  EXPECT_EQ(s["dds"], "inproc");
  ASSERT_EQ(s["paths_by_worker"].size(), 2u) << s.dump(2);
  for (const auto& [id, paths] : s["paths_by_worker"].items()) {
    EXPECT_EQ(id.rfind("thread-", 0), 0u) << id;
    EXPECT_GT(paths.get<int>(), 0) << id;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "out/logs/worker-1.log"));
  EXPECT_TRUE(std::filesystem::exists(dir / "out/policy.csv"));
}

// Worker threads that give up on the coordinator (here: no announcement within 0.5 s,
// while it announces every second) leave nobody to work: the run stops with exit 1 and
// says why, instead of the coordinator waiting for them forever.
TEST_F(DistributedCli, TrainStopsWhenEveryWorkerThreadHasGivenUp) {
  const TempDir& dir = dir_;
  Proc train(LocalTrain(kCase1, dir / "out",
                        {"--threads", "--iterations", "200000", "--coordinator-timeout-s", "0.5"}),
             dir / "train.log");
  EXPECT_EQ(train.WaitOrKill(Left(120s)), 1) << train.log();
  EXPECT_NE(train.log().find("no worker left"), std::string::npos) << train.log();
  EXPECT_NE(train.log().find("gave up on the coordinator"), std::string::npos) << train.log();
}

// A worker killed mid-run is restarted, and the run keeps its two workers.
TEST_F(DistributedCli, TrainRestartsAKilledWorker) {
  const TempDir& dir = dir_;
  Proc train(LocalTrain(kCase1, dir / "out", {"--iterations", "4000", "--seed", "2"}),
             dir / "train.log");
  ASSERT_TRUE(WaitFor(
      [&] { return ReadText(dir / "out/logs/worker-1.log").find("joined") != std::string::npos; },
      Left(60s)))
      << train.log();
  std::vector<pid_t> workers = Children(train.pid());
  ASSERT_EQ(workers.size(), 2u) << train.log();
  ::kill(workers[0], SIGKILL);
  ASSERT_EQ(train.WaitOrKill(Left(240s)), 0) << train.log();
  const nlohmann::json s = ReadSummary(dir / "out");
  EXPECT_TRUE(s["completed"].get<bool>());
  EXPECT_EQ(s["paths_applied"], 4000);
  EXPECT_EQ(s["worker_restarts"], 1);
  EXPECT_GE(s["workers_seen"].get<int>(), 3);  // two, and the restarted one
  EXPECT_NE(train.log().find("exited with code 137"), std::string::npos) << train.log();
  EXPECT_NE(train.log().find("restarting it"), std::string::npos) << train.log();
}

// With no restart left and no worker alive, the run stops with exit 1 and the last error.
TEST_F(DistributedCli, TrainStopsWhenNoWorkerIsLeft) {
  const TempDir& dir = dir_;
  Proc train(LocalTrain(kCase1, dir / "out", {"--iterations", "100000", "--worker-restarts", "0"}),
             dir / "train.log");
  ASSERT_TRUE(WaitFor([&] { return Children(train.pid()).size() == 2; }, Left(60s))) << train.log();
  for (pid_t w : Children(train.pid())) ::kill(w, SIGKILL);
  EXPECT_EQ(train.WaitOrKill(Left(60s)), 1) << train.log();
  EXPECT_NE(train.log().find("no worker left"), std::string::npos) << train.log();
  EXPECT_NE(train.log().find("exited with code 137"), std::string::npos) << train.log();
}

// A standalone coordinator gives up after --no-worker-timeout-s without a live worker
// and says in its progress line that it is waiting for them.
TEST_F(DistributedCli, CoordinatorWithoutWorkersGivesUpAtItsLimit) {
  const TempDir& dir = dir_;
  std::vector<std::string> c = {kHhadp,
                                "coordinator",
                                "--scenario",
                                kCase1,
                                "--out",
                                dir / "out",
                                "--no-worker-timeout-s",
                                "2",
                                "--progress-every-s",
                                "0.5",
                                "--no-plots"};
  for (auto& s : DdsArgs("cyclone", UniqueRun("alone"), UniqueDomain())) c.push_back(s);
  Proc coord(c, dir / "coordinator.log");
  EXPECT_EQ(coord.WaitOrKill(Left(60s)), 1) << coord.log();
  EXPECT_NE(coord.log().find("waiting for workers"), std::string::npos) << coord.log();
  EXPECT_NE(coord.log().find("no live worker for 2 s"), std::string::npos) << coord.log();
}

}  // namespace
}  // namespace hhadp::dtest
