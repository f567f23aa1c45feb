// transport_probe: a second process for the transport tests (mixed vendors,
// security) and for checking a deployment by hand.
//
//   transport_probe --mode echo    --vendor cyclone --domain 7 --run R [options]
//     Reads every topic on run R and republishes each sample, with run_id set to
//     R.echo, on run R.echo. Exits on a Control{command="exit"} or after --seconds.
//   transport_probe --mode chatter --vendor fastdds --domain 7 --run R --name N
//                   [--role ROLE] [--publish TOPICS] [--forge-results 1] [--forge-as IDS]
//                   [--period-ms 100]
//                   [--mark-after N] [--stop-taking 1]
//     Every --period-ms publishes one sample on each of TOPICS (comma-separated topic names
//     without the "hhadp_" prefix, e.g. Lease,Control; "role": the topics ROLE publishes,
//     the default; "all": every topic) and counts the samples other participants send on
//     the topics ROLE reads. The samples are those a hostile participant would send:
//     Heartbeat{sender_id=N}, Control "stop", a table update to version 2^64-1, leases for
//     the worker ids heard, an announcement of another coordinator incarnation. With
//     --forge-results 1 it also sends, for every lease it sees, results, a work request
//     and a heartbeat that claim the lease's worker id; with --forge-as ID,ID,... it sends
//     such results (for path ids 0–3 of lease 1), a request and a heartbeat for each of
//     those worker ids every round, lease or not. Exits after --seconds, or once
//     it heard --exit-when-heard samples of every topic ROLE reads, or on SIGINT or
//     SIGTERM. Prints "first_heard <Topic>" on the first sample from another participant
//     (it is matched from then on), "first_publish_failure <Topic>" on the first publish
//     that fails (e.g. a full KEEP_ALL history: a reader stopped taking), "mark <N>" after
//     N rounds of publishing (--mark-after), and at the end,
//     per topic published, "published <Topic> <count>", or "refused <Topic>" when the
//     middleware would not create the writer (DDS-Security permissions); per topic read
//     "heard <Topic> <count>"; "forged <count>"; and last "heard <heartbeats>". With
//     --stop-taking 1 it takes nothing more once it heard a first sample, so its KEEP_ALL
//     readers fill up (a coordinator whose run is over).
// After SIGINT or SIGTERM the probe has 10 s to end. If its counts are printed by then and
// only the middleware's teardown has not returned, it prints "teardown_timeout" and exits
// 0: the counts are what the tests read, and a vendor's teardown is not under test. If
// the counts are not printed, it prints "stop_timeout" to stderr and exits 3.
// ROLE: coordinator, worker, operator or observer (default; reads and writes everything).
// Common options: --qos FILE --participant-file FILE --participant-profile NAME
//   --cyclone-uri URI --security-dir DIR (make-certs.sh output; uses DIR/<name>/, or
//   DIR/<identity>/ with --identity).
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "transport/internal.h"
#include "transport/transport.h"

namespace {

using Clock = std::chrono::steady_clock;
using Args = std::map<std::string, std::string>;
using hhadp::transport_internal::Topic;

// SIGINT / SIGTERM end either mode early; chatter still prints what it counted.
std::atomic<bool> g_stop{false};
void OnStop(int) {
  g_stop.store(true);
}
// Set once everything the mode reports is printed and flushed.
std::atomic<bool> g_reported{false};

// Bounds the end after a stop signal (see the header): a participant whose teardown
// never returns must not outlive the test that signalled it.
void StopWatchdog() {
  while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::seconds(10));
  if (g_reported.load()) {
    std::printf("teardown_timeout\n");
    std::fflush(stdout);
    std::_Exit(0);
  }
  std::fprintf(stderr, "transport_probe: stop_timeout (still running 10 s after the signal)\n");
  std::_Exit(3);
}

Args Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string key = argv[i];
    if (key.rfind("--", 0) != 0) throw std::runtime_error("unexpected argument " + key);
    a[key.substr(2)] = argv[i + 1];
  }
  return a;
}

std::string Get(const Args& a, const std::string& key, const std::string& fallback = "") {
  const auto it = a.find(key);
  return it == a.end() ? fallback : it->second;
}

hhadp::TransportRole RoleOf(const std::string& name) {
  if (name == "coordinator") return hhadp::TransportRole::kCoordinator;
  if (name == "worker") return hhadp::TransportRole::kWorker;
  if (name == "operator") return hhadp::TransportRole::kOperator;
  if (name == "observer") return hhadp::TransportRole::kObserver;
  throw std::runtime_error("unknown --role " + name);
}

hhadp::TransportOptions Options(const Args& a, const std::string& run_id) {
  hhadp::TransportOptions o;
  hhadp::SelectTransport(o, Get(a, "vendor", "fastdds"));
  o.domain_id = std::stoi(Get(a, "domain", "0"));
  o.run_id = run_id;
  o.qos_profiles_file = Get(a, "qos");
  o.participant_profiles_file = Get(a, "participant-file");
  o.participant_profile = Get(a, "participant-profile");
  o.cyclone_config_uri = Get(a, "cyclone-uri");
  o.participant_name = Get(a, "name", "probe");
  o.role = RoleOf(Get(a, "role", "observer"));
  const std::string dir = Get(a, "security-dir");
  if (!dir.empty())
    o.security = hhadp::SecurityFromCertDir(dir, Get(a, "identity", o.participant_name));
  return o;
}

template <class M>
bool Forward(hhadp::Transport& in, hhadp::Transport& out, const std::string& run_id) {
  std::vector<M> got;
  in.take(got);
  bool exit = false;
  for (M& m : got) {
    if constexpr (std::is_same_v<M, hhadp::wire::Control>) exit = exit || m.command == "exit";
    m.run_id = run_id;
    out.publish(m);
  }
  return exit;
}

template <class... M>
bool ForwardAll(hhadp::Transport& in, hhadp::Transport& out, const std::string& run_id) {
  bool exit = false;
  ((exit = Forward<M>(in, out, run_id) || exit), ...);
  return exit;
}

template <class M>
void Discard(hhadp::Transport& t) {
  std::vector<M> got;
  t.take(got);
}

int Echo(const Args& a, double seconds) {
  const std::string run = Get(a, "run");
  auto in = hhadp::MakeTransport(Options(a, run));
  auto out = hhadp::MakeTransport(Options(a, run + ".echo"));
  std::printf("ready\n");
  std::fflush(stdout);
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  bool exit = false;
  while (!exit && Clock::now() < end && !g_stop.load()) {
    in->wait(std::chrono::milliseconds(50));
    using namespace hhadp::wire;
    exit = ForwardAll<RunAnnouncement, WorkRequest, Lease, ObservationBatch, TableChunk, Heartbeat,
                      Control>(*in, *out, run + ".echo");
    // The out transport also reads what it publishes; drop that.
    Discard<RunAnnouncement>(*out);
    Discard<TableChunk>(*out);
    Discard<ObservationBatch>(*out);
    Discard<Lease>(*out);
    Discard<WorkRequest>(*out);
    Discard<Heartbeat>(*out);
    Discard<Control>(*out);
  }
  // Let reliable samples still in flight reach the test before the writer goes.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  g_reported.store(true);
  return 0;
}

// ---- chatter ------------------------------------------------------------------------

// Topic names without the "hhadp_" prefix, as --publish takes them.
std::string ShortName(Topic t) {
  return std::string(hhadp::transport_internal::Info(t).topic_name).substr(6);
}

std::set<Topic> PublishedTopics(const std::string& spec, hhadp::TransportRole role) {
  std::set<Topic> out;
  for (int i = 0; i < hhadp::transport_internal::kTopicCount; ++i) {
    const auto t = static_cast<Topic>(i);
    if (spec == "all" || (spec == "role" && hhadp::transport_internal::Publishes(role, t)))
      out.insert(t);
  }
  if (spec == "all" || spec == "role") return out;
  std::istringstream in(spec);
  for (std::string name; std::getline(in, name, ',');) {
    bool found = false;
    for (int i = 0; i < hhadp::transport_internal::kTopicCount; ++i) {
      if (ShortName(static_cast<Topic>(i)) == name) {
        out.insert(static_cast<Topic>(i));
        found = true;
      }
    }
    if (!found) throw std::runtime_error("unknown topic in --publish: " + name);
  }
  return out;
}

// What the probe has seen and sent.
struct Chat {
  std::string run, name, own;  // own: this participant as `sender` shows it
  std::uint64_t round = 0;
  std::uint64_t coordinator_version = 0;  // last table version a coordinator announced
  std::set<std::string> workers;          // worker ids heard in heartbeats
  std::map<Topic, long> heard;            // samples from other participants, per topic
  long heartbeats = 0;                    // heartbeats of other sender ids
  long forged = 0;
  std::vector<hhadp::wire::Lease> leases;  // seen since the last round (for forgeries)
};

// Leases for every worker id heard and for the probe's own name.
void PublishLeases(hhadp::Transport& t, const Chat& c) {
  std::set<std::string> targets = c.workers;
  targets.insert(c.name);
  for (const std::string& w : targets) {
    hhadp::wire::Lease m;
    m.run_id = c.run;
    m.worker_id = w;
    m.lease_id = std::numeric_limits<std::uint64_t>::max() - c.round;
    m.path_ids = {0, 1, 2, 3};
    m.timeout_ms = 60000;
    t.publish(m);
  }
}

// A delta from the coordinator's version and a snapshot, both to version 2^64-1.
void PublishTableChunks(hhadp::Transport& t, const Chat& c) {
  for (const bool snapshot : {false, true}) {
    hhadp::wire::TableChunk m;
    m.run_id = c.run;
    m.snapshot = snapshot;
    m.from_version = snapshot ? 0 : c.coordinator_version;
    m.to_version = std::numeric_limits<std::uint64_t>::max();
    m.chunk_count = 1;
    m.cells = {0};
    m.values = {1e12};
    m.visits = {1};
    t.publish(m);
  }
}

// One sample of topic `t`, as a hostile participant would make it.
void PublishOne(hhadp::Transport& t, Topic topic, Chat& c) {
  using namespace hhadp::wire;
  constexpr std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max();
  switch (topic) {
    case Topic::kRunAnnouncement: {
      RunAnnouncement m;
      m.run_id = c.run;
      m.scenario_hash = "probe " + c.name;
      m.table_cells = 1;
      m.coordinator_incarnation = kMax - c.round;
      m.mode = "sync";
      t.publish(m);
      break;
    }
    case Topic::kWorkRequest: {
      WorkRequest m;
      m.run_id = c.run;
      m.worker_id = c.name;
      m.credit = 1;
      t.publish(m);
      break;
    }
    case Topic::kLease:
      PublishLeases(t, c);
      break;
    case Topic::kObservationBatch: {
      ObservationBatch m;
      m.run_id = c.run;
      m.worker_id = c.name;
      m.lease_id = c.round;
      PathObservations& p = m.paths.emplace_back();
      p.path_id = c.round;
      p.cells = {0};
      p.values = {1.0};
      t.publish(m);
      break;
    }
    case Topic::kTableChunk:
      PublishTableChunks(t, c);
      break;
    case Topic::kHeartbeat: {
      Heartbeat m;
      m.run_id = c.run;
      m.sender_id = c.name;
      m.role = "worker";
      m.state = "chatter";
      t.publish(m);
      break;
    }
    case Topic::kControl: {
      Control m;
      m.run_id = c.run;
      m.sequence = c.round;
      m.command = "stop";
      t.publish(m);
      break;
    }
  }
}

// Results, a request and a heartbeat that claim the worker id of each lease in `leases`.
// Each publish may block up to a KEEP_ALL writer's max_blocking_time once the coordinator
// stops acknowledging, and a round may forge for hundreds of leases: a stop signal ends
// the round at the next lease.
void Forge(hhadp::Transport& t, Chat& c, const std::vector<hhadp::wire::Lease>& leases) {
  for (const hhadp::wire::Lease& l : leases) {
    if (g_stop.load()) return;
    hhadp::wire::ObservationBatch b;
    b.run_id = c.run;
    b.worker_id = l.worker_id;
    b.lease_id = l.lease_id;
    for (std::uint64_t path : l.path_ids) {
      hhadp::wire::PathObservations& p = b.paths.emplace_back();
      p.path_id = path;
      p.table_version = l.table_version;
      p.cells = {0, 1};
      p.values = {1.0e6, 2.0e6};
      p.path_objective_N2 = 3.0e6;
    }
    b.credit = 4;
    b.table_version = l.table_version;
    t.publish(b);
    hhadp::wire::WorkRequest r;
    r.run_id = c.run;
    r.worker_id = l.worker_id;
    r.credit = 4;
    r.needs_snapshot = true;
    t.publish(r);
    hhadp::wire::Heartbeat hb;
    hb.run_id = c.run;
    hb.sender_id = l.worker_id;
    hb.role = "worker";
    t.publish(hb);
    ++c.forged;
  }
}

template <class M>
void Hear(hhadp::Transport& t, Chat& c) {
  std::vector<M> got;
  t.take(got);
  for (M& m : got) {
    if (m.sender == c.own) continue;  // DDS gives a participant its own samples too
    if (c.heard.empty()) {
      std::printf("first_heard %s\n", ShortName(hhadp::transport_internal::TopicOf<M>()).c_str());
      std::fflush(stdout);
    }
    ++c.heard[hhadp::transport_internal::TopicOf<M>()];
    if constexpr (std::is_same_v<M, hhadp::wire::Heartbeat>) {
      if (m.sender_id != c.name) ++c.heartbeats;
      if (m.role == "worker") c.workers.insert(m.sender_id);
      if (m.role == "coordinator") c.coordinator_version = m.table_version;
    }
    if constexpr (std::is_same_v<M, hhadp::wire::Lease>) c.leases.push_back(std::move(m));
  }
}

// --forge-as ID,ID,...: a lease of each id, never granted.
std::vector<hhadp::wire::Lease> ClaimedLeases(const std::string& ids_csv) {
  std::vector<hhadp::wire::Lease> claimed;
  std::stringstream ids(ids_csv);
  for (std::string id; std::getline(ids, id, ',');) {
    if (id.empty()) continue;
    hhadp::wire::Lease& l = claimed.emplace_back();
    l.worker_id = id;
    l.lease_id = 1;
    l.path_ids = {0, 1, 2, 3};
  }
  return claimed;
}

// What the publishing rounds met: writers not created, and whether a publish failed
// (refused, or a full KEEP_ALL history).
struct Publishing {
  std::map<Topic, bool> refused;
  bool failed = false;
};

// One sample of each topic in `publish`; prints the first failed publish.
void PublishRound(hhadp::Transport& t, const std::set<Topic>& publish, Chat& c, Publishing& p) {
  for (Topic topic : publish) {
    if (g_stop.load()) break;
    const hhadp::TransportStats before = t.stats();
    PublishOne(t, topic, c);
    const hhadp::TransportStats after = t.stats();
    if (after.writers_refused > before.writers_refused) p.refused[topic] = true;
    if (after.publish_failures > before.publish_failures && !p.failed) {
      p.failed = true;
      std::printf("first_publish_failure %s\n", ShortName(topic).c_str());
      std::fflush(stdout);
    }
  }
}

void HearAll(hhadp::Transport& t, Chat& c) {
  using namespace hhadp::wire;
  Hear<Heartbeat>(t, c);
  Hear<RunAnnouncement>(t, c);
  Hear<WorkRequest>(t, c);
  Hear<Lease>(t, c);
  Hear<ObservationBatch>(t, c);
  Hear<TableChunk>(t, c);
  Hear<Control>(t, c);
}

// The counts at the end (see the header), flushed before the transport's teardown.
void PrintCounts(const hhadp::TransportStats& s, hhadp::TransportRole role,
                 const std::set<Topic>& publish, const Publishing& p, Chat& c) {
  for (Topic topic : publish) {
    const auto refused = p.refused.find(topic);
    if (refused != p.refused.end() && refused->second)
      std::printf("refused %s\n", ShortName(topic).c_str());
    else
      std::printf("published %s %llu\n", ShortName(topic).c_str(),
                  static_cast<unsigned long long>(c.round));
  }
  std::printf("publish_failures %llu\n", static_cast<unsigned long long>(s.publish_failures));
  for (int i = 0; i < hhadp::transport_internal::kTopicCount; ++i) {
    const auto topic = static_cast<Topic>(i);
    if (hhadp::transport_internal::Subscribes(role, topic))
      std::printf("heard %s %ld\n", ShortName(topic).c_str(), c.heard[topic]);
  }
  std::printf("forged %ld\n", c.forged);
  std::printf("heard %ld\n", c.heartbeats);
  std::fflush(stdout);
}

int Chatter(const Args& a, double seconds) {
  const hhadp::TransportOptions options = Options(a, Get(a, "run"));
  auto t = hhadp::MakeTransport(options);
  Chat c;
  c.run = options.run_id;
  c.name = Get(a, "name", "probe");
  c.own = t->participant_id();
  const std::set<Topic> publish = PublishedTopics(Get(a, "publish", "role"), options.role);
  const bool forge = Get(a, "forge-results", "0") == "1";
  const std::vector<hhadp::wire::Lease> claimed = ClaimedLeases(Get(a, "forge-as"));
  const long exit_when = std::stol(Get(a, "exit-when-heard", "0"));
  std::printf("ready%s\n", t->secured() ? " (DDS-Security)" : "");
  std::fflush(stdout);
  Publishing publishing;
  const std::chrono::milliseconds period(std::stol(Get(a, "period-ms", "100")));
  const std::uint64_t mark_after = std::stoull(Get(a, "mark-after", "0"));
  const bool stop_taking = Get(a, "stop-taking", "0") == "1";
  auto heard_enough = [&] {
    if (exit_when <= 0) return false;
    for (int i = 0; i < hhadp::transport_internal::kTopicCount; ++i) {
      const auto topic = static_cast<Topic>(i);
      if (hhadp::transport_internal::Subscribes(options.role, topic) && c.heard[topic] < exit_when)
        return false;
    }
    return true;
  };
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  auto next = Clock::now();
  while (Clock::now() < end && !heard_enough() && !g_stop.load()) {
    if (Clock::now() >= next) {
      PublishRound(*t, publish, c, publishing);
      if (forge) Forge(*t, c, c.leases);
      c.leases.clear();
      Forge(*t, c, claimed);
      if (++c.round == mark_after) {
        std::printf("mark %llu\n", static_cast<unsigned long long>(c.round));
        std::fflush(stdout);
      }
      next += period;
    }
    t->wait(std::chrono::milliseconds(20));
    if (stop_taking && !c.heard.empty()) continue;
    HearAll(*t, c);
  }
  PrintCounts(t->stats(), options.role, publish, publishing, c);
  g_reported.store(true);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Args a = Parse(argc, argv);
    ::signal(SIGINT, OnStop);
    ::signal(SIGTERM, OnStop);
    std::thread(StopWatchdog).detach();
    const double seconds = std::stod(Get(a, "seconds", "30"));
    const std::string mode = Get(a, "mode", "echo");
    if (mode == "echo") return Echo(a, seconds);
    if (mode == "chatter") return Chatter(a, seconds);
    std::fprintf(stderr, "transport_probe: unknown --mode %s\n", mode.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "transport_probe: %s\n", e.what());
    return 1;
  }
}
