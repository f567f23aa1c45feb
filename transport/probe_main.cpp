// transport_probe: a second process for the transport tests (mixed vendors,
// security) and for checking a deployment by hand.
//
//   transport_probe --mode echo    --vendor cyclone --domain 7 --run R [options]
//     Reads every topic on run R and republishes each sample, with run_id set to
//     R.echo, on run R.echo. Exits on a Control{command="exit"} or after --seconds.
//   transport_probe --mode chatter --vendor fastdds --domain 7 --run R --name N
//     Publishes Heartbeat{sender_id=N} every 100 ms and counts heartbeats of other
//     senders. Exits after --seconds or once it heard --exit-when-heard of them;
//     prints "heard <count>" last.
// Common options: --qos FILE --participant-file FILE --participant-profile NAME
//   --cyclone-uri URI --security-dir DIR (make-certs.sh output; uses DIR/<name>/).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <string>
#include <thread>

#include "transport/internal.h"
#include "transport/transport.h"

namespace {

using Clock = std::chrono::steady_clock;
using Args = std::map<std::string, std::string>;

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

hhadp::TransportOptions Options(const Args& a, const std::string& run_id) {
  hhadp::TransportOptions o;
  o.vendor = Get(a, "vendor", "fastdds");
  o.domain_id = std::stoi(Get(a, "domain", "0"));
  o.run_id = run_id;
  o.qos_profiles_file = Get(a, "qos");
  o.participant_profiles_file = Get(a, "participant-file");
  o.participant_profile = Get(a, "participant-profile");
  o.cyclone_config_uri = Get(a, "cyclone-uri");
  o.participant_name = Get(a, "name", "probe");
  o.role = hhadp::TransportRole::kObserver;
  const std::string dir = Get(a, "security-dir");
  if (!dir.empty())
    o.security = hhadp::transport_internal::SecurityFromCertDir(dir, o.participant_name);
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
  while (!exit && Clock::now() < end) {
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
  return 0;
}

int Chatter(const Args& a, double seconds) {
  auto t = hhadp::MakeTransport(Options(a, Get(a, "run")));
  const std::string name = Get(a, "name", "probe");
  const long exit_when = std::stol(Get(a, "exit-when-heard", "0"));
  std::printf("ready\n");
  std::fflush(stdout);
  long heard = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  auto next = Clock::now();
  while (Clock::now() < end && (exit_when <= 0 || heard < exit_when)) {
    if (Clock::now() >= next) {
      hhadp::wire::Heartbeat hb;
      hb.run_id = Get(a, "run");
      hb.sender_id = name;
      hb.role = "worker";
      hb.state = "chatter";
      t->publish(hb);
      next += std::chrono::milliseconds(100);
    }
    t->wait(std::chrono::milliseconds(20));
    std::vector<hhadp::wire::Heartbeat> got;
    t->take(got);
    for (const auto& hb : got) heard += hb.sender_id != name ? 1 : 0;
  }
  std::printf("heard %ld\n", heard);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Args a = Parse(argc, argv);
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
