// transport_bench: observation ingest throughput of the coordinator.
//
//   transport_bench --vendor fastdds|cyclone|inproc [--seconds 5] [--batch 300]
//                   [--domain 77] [--participant-file F --participant-profile P]
//                   [--cyclone-uri URI] [--qos FILE]
// A worker (a forked child process for the DDS vendors, so the data really goes
// through the vendor's inter-process path; a thread for inproc) publishes
// ObservationBatch samples of --batch (cell, value) pairs as fast as its writer
// accepts them; the coordinator takes them and reports batches/s and
// observations/s over the interval from the first to the last sample received.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <thread>

#include "transport/transport.h"

namespace {

using Clock = std::chrono::steady_clock;
using Args = std::map<std::string, std::string>;
const char* const kRun = "bench";

Args Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) a[std::string(argv[i]).substr(2)] = argv[i + 1];
  return a;
}
std::string Get(const Args& a, const std::string& k, const std::string& d) {
  auto it = a.find(k);
  return it == a.end() ? d : it->second;
}

hhadp::TransportOptions Options(const Args& a, hhadp::TransportRole role, const char* name) {
  hhadp::TransportOptions o;
  hhadp::SelectTransport(o, Get(a, "vendor", "fastdds"));
  o.domain_id = std::stoi(Get(a, "domain", "77"));
  o.run_id = kRun;
  o.qos_profiles_file = Get(a, "qos", "");
  o.participant_profiles_file = Get(a, "participant-file", "");
  o.participant_profile = Get(a, "participant-profile", "");
  o.cyclone_config_uri = Get(a, "cyclone-uri", "");
  o.participant_name = name;
  o.role = role;
  return o;
}

void WaitForPeer(hhadp::Transport& t) {
  const auto end = Clock::now() + std::chrono::seconds(20);
  while (t.matched_peers() < 1 && Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // every topic matched
}

// Publishes for `seconds`, then announces the count in a Control sample.
void RunWorker(hhadp::Transport& t, double seconds, std::size_t batch) {
  WaitForPeer(t);
  hhadp::wire::ObservationBatch m;
  m.run_id = kRun;
  m.worker_id = "bench-worker";
  auto& p = m.paths.emplace_back();  // one path of `batch` observations per sample
  p.cells.resize(batch);
  p.values.resize(batch);
  for (std::size_t i = 0; i < batch; ++i) {
    p.cells[i] = i * 7;
    p.values[i] = static_cast<double>(i) * 0.5;
  }
  std::uint64_t n = 0;
  double max_publish_ms = 0.0;
  std::uint64_t failures = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    p.path_id = n++;
    const auto t0 = Clock::now();
    t.publish(m);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    max_publish_ms = std::max(max_publish_ms, ms);
    if (t.stats().publish_failures != failures) {
      failures = t.stats().publish_failures;
      std::fprintf(stderr, "worker: publish %llu failed after %.1f ms\n",
                   static_cast<unsigned long long>(n), ms);
    }
  }
  std::fprintf(stderr, "worker: longest publish %.1f ms\n", max_publish_ms);
  hhadp::wire::Control done;
  done.run_id = kRun;
  done.command = "bench-done";
  done.sequence = t.stats().published;
  t.publish(done);
  std::this_thread::sleep_for(std::chrono::seconds(2));  // let the last samples drain
  std::fprintf(stderr, "worker: published %llu, publish failures %llu\n",
               static_cast<unsigned long long>(t.stats().published),
               static_cast<unsigned long long>(t.stats().publish_failures));
}

struct Tally {
  std::uint64_t batches = 0;
  std::uint64_t observations = 0;
  std::uint64_t announced = 0;
  bool done = false;
  Clock::time_point first{}, last{};
};

void Drain(hhadp::Transport& t, Tally& tally) {
  std::vector<hhadp::wire::ObservationBatch> got;
  t.take(got);
  if (!got.empty()) {
    if (tally.batches == 0) tally.first = Clock::now();
    tally.last = Clock::now();
  }
  tally.batches += got.size();
  for (const auto& b : got)
    for (const auto& p : b.paths) tally.observations += p.cells.size();
  std::vector<hhadp::wire::Control> ctl;
  t.take(ctl);
  for (const auto& c : ctl) {
    if (c.command == "bench-done") {
      tally.done = true;
      tally.announced = c.sequence;  // batches published before the Control
    }
  }
}

int RunCoordinator(hhadp::Transport& t, double seconds) {
  Tally tally;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds + 40);
  while (Clock::now() < end && !(tally.done && tally.batches >= tally.announced)) {
    t.wait(std::chrono::milliseconds(100));
    Drain(t, tally);
  }
  const double dt = std::chrono::duration<double>(tally.last - tally.first).count();
  std::printf("vendor %s: received %llu/%llu batches, %.0f batches/s, %.0f observations/s\n",
              t.vendor().c_str(), static_cast<unsigned long long>(tally.batches),
              static_cast<unsigned long long>(tally.announced),
              dt > 0 ? static_cast<double>(tally.batches) / dt : 0.0,
              dt > 0 ? static_cast<double>(tally.observations) / dt : 0.0);
  return tally.done && tally.batches == tally.announced ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = Parse(argc, argv);
  const double seconds = std::stod(Get(a, "seconds", "5"));
  const auto batch = static_cast<std::size_t>(std::stoul(Get(a, "batch", "300")));
  using hhadp::TransportRole;
  if (Get(a, "vendor", "fastdds") == hhadp::kInProcName) {
    auto hub = hhadp::MakeInProcHub();
    auto coordinator =
        hhadp::MakeInProcTransport(hub, Options(a, TransportRole::kCoordinator, "coordinator"));
    auto worker = hhadp::MakeInProcTransport(hub, Options(a, TransportRole::kWorker, "worker"));
    std::thread w([&] { RunWorker(*worker, seconds, batch); });
    const int rc = RunCoordinator(*coordinator, seconds);
    w.join();
    return rc;
  }
  // Fork before any DDS entity exists: DDS libraries start threads.
  const pid_t child = fork();
  if (child == 0) {
    {  // destroyed before _exit: Fast DDS removes its /dev/shm segments on deletion
      auto worker = hhadp::MakeTransport(Options(a, TransportRole::kWorker, "worker"));
      RunWorker(*worker, seconds, batch);
    }
    _exit(0);
  }
  int rc = 1;
  {
    auto coordinator = hhadp::MakeTransport(Options(a, TransportRole::kCoordinator, "coordinator"));
    rc = RunCoordinator(*coordinator, seconds);
  }
  int status = 0;
  waitpid(child, &status, 0);
  return rc;
}
