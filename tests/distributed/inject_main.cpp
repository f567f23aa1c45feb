// hhadp_inject: publishes bad observation batches to a running coordinator, from a
// process of its own, through the same Transport interface the workers use. Used by
// the bad-input and flood tests (test_processes.cpp); also handy by hand against a
// live sync run.
//
// It waits for the run announcement (table size) and for a lease with table version
// > 0 granted to a real worker (so that path 0 is already applied and a real
// worker id, lease id and path id are known). Then it holds a lease of its own (worker
// id "inject-hold"), heartbeating: the round of that lease cannot close, so the run
// outlasts whatever it sends. That lease answers a work request riding on a result it
// sent, so the coordinator reads its results from then on (refused: path 0 again). It
// sends every kind of bad sample `--repeat` times, each twice: claiming the real
// worker's id (a forgery the coordinator must refuse as wrong_sender, whatever it
// holds: the id is bound to that worker's participant) and under its own worker id
// "injector" (for the coordinator's checks of the content).
// With `--flood N` it then floods the run with N rounds of work requests and heartbeats
// from ever new worker ids, garbage results, operator checkpoint requests, and table
// chunks of updates that never complete (for the workers' memory).
// At the end it gives its lease back with a stale result (refused, the path re-issued)
// and waits for the coordinator's final stop: every sample it sent was read by then. It
// prints one JSON object with the number sent per kind.
// With `--until-announced` it exits 0 as soon as the run has been announced.
// Everything is bounded by `--timeout-s` (default 60): past it, exit 1.
//
//   hhadp_inject --dds fastdds --domain 7 --run-id r1 [--participant-profiles F
//                --participant-profile P | --cyclone-config URI] [--repeat 3] [--flood N]
//                [--timeout-s S]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "transport/transport.h"

namespace {

using namespace std::chrono_literals;
namespace wire = hhadp::wire;
using Clock = std::chrono::steady_clock;

int Usage(const char* why) {
  std::cerr << "hhadp_inject: " << why
            << "\nusage: hhadp_inject --dds V --domain N --run-id R [--participant-profiles F "
               "--participant-profile P] [--cyclone-config URI] [--repeat N] [--timeout-s S] "
               "[--flood N] [--until-announced]\n";
  return 2;
}

struct Args {
  hhadp::TransportOptions to;
  int repeat = 3;
  double timeout_s = 60;
  long flood_rounds = 0;
  bool announced_only = false;
};

// Parses the command line into `a`; an exit code when it is bad.
std::optional<int> Parse(int argc, char** argv, Args& a) {
  // A worker's subscriptions (announcements, leases, table chunks, heartbeats,
  // control), drained while it waits: it reads no topic whose full history would hold
  // back the run's writers (docs/DISTRIBUTED.md "Threat model").
  a.to.role = hhadp::TransportRole::kWorker;
  a.to.participant_name = "injector";
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--until-announced") {
      a.announced_only = true;
      continue;
    }
    if (i + 1 >= argc) return Usage(("missing value of " + k).c_str());
    const std::string v = argv[++i];
    if (k == "--dds")
      hhadp::SelectTransport(a.to, v);
    else if (k == "--domain")
      a.to.domain_id = std::stoi(v);
    else if (k == "--run-id")
      a.to.run_id = v;
    else if (k == "--qos")
      a.to.qos_profiles_file = v;
    else if (k == "--participant-profiles")
      a.to.participant_profiles_file = v;
    else if (k == "--participant-profile")
      a.to.participant_profile = v;
    else if (k == "--cyclone-config")
      a.to.cyclone_config_uri = v;
    else if (k == "--repeat")
      a.repeat = std::stoi(v);
    else if (k == "--timeout-s")
      a.timeout_s = std::stod(v);
    else if (k == "--flood")
      a.flood_rounds = std::stol(v);
    else
      return Usage(("unknown option " + k).c_str());
  }
  if (a.to.qos_profiles_file.empty())
    a.to.qos_profiles_file = std::string(HHADP_SOURCE_DIR) + "/deploy/dds/qos.xml";
  return std::nullopt;
}

struct Failure {
  std::string what;
};

class Injector {
 public:
  Injector(const Args& a)
      : a_(a),
        t_(hhadp::MakeTransport(a.to)),
        deadline_(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(a.timeout_s))) {}

  // The announcement and a lease of a real worker in a round past the first. False
  // with --until-announced once announced.
  bool Listen() {
    bool have_lease = false;
    while (!(cells_ && have_lease)) {
      Pace(50ms, "no announcement or lease of the run");
      for (const auto& an : Take<wire::RunAnnouncement>()) {
        if (!cells_) std::cerr << "hhadp_inject: listening to run " << a_.to.run_id << std::endl;
        cells_ = an.table_cells;
      }
      if (a_.announced_only && cells_) return false;
      for (const auto& l : leases_)
        if (l.table_version > 0 && !l.path_ids.empty() && l.worker_id != kHold) {
          seen_ = l;
          have_lease = true;
        }
    }
    return true;
  }

  // Takes a lease of its own: joins as kHold (a request for a snapshot, no credit), then
  // asks for one path on results of path 0 (already applied: refused). Only such a
  // request has credit, so the lease proves the coordinator reads these results.
  void Hold() {
    wire::WorkRequest join;
    join.run_id = a_.to.run_id;
    join.worker_id = kHold;
    join.needs_snapshot = true;  // joins this incarnation, as a starting worker does
    wire::ObservationBatch probe = Batch(kHold, 0);
    probe.paths.emplace_back().path_id = 0;
    probe.credit = 1;
    for (int i = 0; !held_; ++i) {
      if (i % 2 == 0)
        t_->publish(join);
      else
        t_->publish(probe);
      Heartbeat();
      Pace(200ms, "no lease of our own");
      for (const auto& l : leases_)
        if (l.worker_id == kHold && !l.path_ids.empty()) held_ = l;
    }
    std::cerr << "hhadp_inject: holding a lease" << std::endl;
  }

  void InjectBadSamples() {
    const std::map<std::string, std::function<void(wire::ObservationBatch&)>> kinds = Kinds();
    for (int r = 0; r < a_.repeat; ++r) {
      for (const auto& [name, breakit] : kinds) {
        for (const std::string& id : {seen_.worker_id, std::string("injector")}) {
          wire::ObservationBatch b = Good();
          b.worker_id = id;
          breakit(b);
          t_->publish(b);
          sent_[name] = sent_.value(name, 0) + 1;
        }
      }
      Heartbeat();
      // The rounds spread out rather than one burst into the writer's history.
      for (const auto end = Clock::now() + 300ms; Clock::now() < end;)
        Pace(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()), "");
    }
  }

  void Flood() {
    for (long n = 0; n < a_.flood_rounds; ++n) {
      const std::string id = "flood-" + std::to_string(n);
      wire::WorkRequest req;
      req.run_id = a_.to.run_id;
      req.worker_id = id;
      req.credit = 64;
      req.needs_snapshot = n % 2 == 0;
      t_->publish(req);
      wire::Heartbeat hb;
      hb.run_id = a_.to.run_id;
      hb.sender_id = id + "-hb";
      hb.role = "worker";
      t_->publish(hb);
      wire::ObservationBatch b = Good();
      b.worker_id = id;
      b.paths[0].cells[0] = cells_ + static_cast<std::uint64_t>(n);
      t_->publish(b);
      wire::Control ctl;
      ctl.run_id = a_.to.run_id;
      ctl.command = "checkpoint";
      t_->publish(ctl);
      t_->publish(IncompleteChunk(static_cast<std::uint64_t>(n)));
      Heartbeat();
      Pace(1ms, "");  // drains what this process reads, returning early on data
    }
    sent_["flood_rounds"] = a_.flood_rounds;
  }

  // Gives the held lease back (a result on an older table: refused as stale and the
  // path re-issued) and waits for the coordinator's stop, which comes once the run has
  // applied that path: after every sample sent before.
  void Release() {
    wire::ObservationBatch stale = Batch(kHold, held_->lease_id);
    for (std::uint64_t p : held_->path_ids) {
      wire::PathObservations& o = stale.paths.emplace_back();
      o.path_id = p;
      o.table_version = held_->table_version - 1;  // > 0: the lease is past round 0
    }
    t_->publish(stale);
    while (!stopped_) Pace(50ms, "no stop from the coordinator after the lease was given back");
  }

  nlohmann::json Report() const {
    return {{"sent", sent_},
            {"worker_id", seen_.worker_id},
            {"lease_id", seen_.lease_id},
            {"publish_failures", t_->stats().publish_failures}};
  }

 private:
  static constexpr const char* kHold = "inject-hold";

  static std::chrono::duration<double> Seconds(double s) {
    return std::chrono::duration<double>(s);
  }

  template <class M>
  std::vector<M> Take() {
    std::vector<M> out;
    t_->take(out);
    return out;
  }

  // Waits up to `d` for samples and takes what came (leases kept in leases_, the
  // coordinator's stop noted); past the deadline, fails with `what` (none: "timed out").
  void Pace(std::chrono::milliseconds d, const std::string& what) {
    if (Clock::now() > deadline_)
      throw Failure{(what.empty() ? std::string("timed out") : what) + " in run " + a_.to.run_id};
    t_->wait(d);
    leases_ = Take<wire::Lease>();
    Take<wire::TableChunk>();
    Take<wire::Heartbeat>();
    for (const auto& c : Take<wire::Control>()) stopped_ = stopped_ || c.command == "stop";
  }

  void Heartbeat() {
    if (!held_) return;
    wire::Heartbeat hb;
    hb.run_id = a_.to.run_id;
    hb.sender_id = kHold;
    hb.role = "worker";
    t_->publish(hb);
  }

  wire::ObservationBatch Batch(const std::string& worker_id, std::uint64_t lease_id) const {
    wire::ObservationBatch b;
    b.run_id = a_.to.run_id;
    b.worker_id = worker_id;
    b.lease_id = lease_id;
    return b;
  }

  // A well-formed batch for the real worker's lease; each kind breaks one thing.
  wire::ObservationBatch Good() const {
    wire::ObservationBatch good = Batch(seen_.worker_id, seen_.lease_id);
    auto& gp = good.paths.emplace_back();
    gp.path_id = seen_.path_ids.front();
    gp.table_version = seen_.table_version;
    gp.cells = {0, 1, 2, 3};
    gp.values = {1.0e6, 2.0e6, 3.0e6, 4.0e6};
    gp.path_objective_N2 = 5.0e6;
    for (auto& c : gp.cells) c = std::min<std::uint64_t>(c, cells_ - 1);
    return good;
  }

  // `b.paths[0]` is the one path of Good().
  std::map<std::string, std::function<void(wire::ObservationBatch&)>> Kinds() const {
    const std::uint64_t cells = cells_;
    const std::string run = a_.to.run_id;
    const std::uint64_t last = seen_.path_ids.back();
    return {
        // Plausible results for the real worker's live lease: only who sent them is wrong.
        {"plausible", [](auto&) {}},
        {"foreign_run", [run](auto& b) { b.run_id = run + "-other"; }},
        {"schema", [](auto& b) { b.schema_version = wire::kSchemaVersion + 7; }},
        {"cell_out_of_range", [cells](auto& b) { b.paths[0].cells[1] = cells; }},
        {"cell_huge",
         [](auto& b) { b.paths[0].cells[2] = std::numeric_limits<std::uint64_t>::max(); }},
        {"value_nan", [](auto& b) { b.paths[0].values[0] = std::nan(""); }},
        {"value_inf",
         [](auto& b) { b.paths[0].values[3] = std::numeric_limits<double>::infinity(); }},
        {"objective_nan", [](auto& b) { b.paths[0].path_objective_N2 = std::nan(""); }},
        {"length_mismatch", [](auto& b) { b.paths[0].values.pop_back(); }},
        {"absurd_size",
         [](auto& b) {
           b.paths[0].cells.assign(250000, 0);
           b.paths[0].values.assign(250000, 1.0);
         }},
        {"no_paths", [](auto& b) { b.paths.clear(); }},
        {"too_many_paths", [](auto& b) { b.paths.assign(5000, b.paths[0]); }},
        {"future_version", [](auto& b) { b.paths[0].table_version = 1'000'000'000'000ull; }},
        {"duplicate_path", [](auto& b) { b.paths[0].path_id = 0; }},
        // The lease's last path is the one its worker reaches last, so it is most
        // likely still outstanding when this arrives.
        {"forged_lease",
         [last](auto& b) {
           b.lease_id += 1'000'000;
           b.paths[0].path_id = last;
         }},
    };
  }

  wire::TableChunk IncompleteChunk(std::uint64_t n) const {
    wire::TableChunk ch;
    ch.run_id = a_.to.run_id;
    ch.snapshot = n % 2 == 0;
    ch.from_version = ch.snapshot ? 0 : 1'000'000 + n;
    ch.to_version = 2'000'000 + n;
    ch.chunk_count = 1000;
    ch.chunk_index = static_cast<std::uint32_t>(n % 999);
    for (std::uint64_t c = 0; c < 2000; ++c) {
      ch.cells.push_back(c % cells_);
      ch.values.push_back(1.0);
      ch.visits.push_back(1);
    }
    return ch;
  }

  const Args& a_;
  std::unique_ptr<hhadp::Transport> t_;
  Clock::time_point deadline_;
  std::uint64_t cells_ = 0;
  wire::Lease seen_;                 // a real worker's
  std::optional<wire::Lease> held_;  // our own
  std::vector<wire::Lease> leases_;  // taken by the last Pace
  bool stopped_ = false;             // the coordinator's final stop came
  nlohmann::json sent_ = nlohmann::json::object();
};

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (const std::optional<int> bad = Parse(argc, argv, a)) return *bad;
  try {
    Injector in(a);
    if (!in.Listen()) return 0;  // --until-announced
    in.Hold();
    in.InjectBadSamples();
    in.Flood();
    in.Release();
    std::cout << in.Report().dump() << std::endl;
    return 0;
  } catch (const Failure& f) {
    std::cerr << "hhadp_inject: " << f.what << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "hhadp_inject: " << e.what() << "\n";
    return 1;
  }
}
