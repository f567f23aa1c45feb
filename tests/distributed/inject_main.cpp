// hhadp_inject: publishes bad observation batches to a running coordinator, from a
// process of its own, through the same Transport interface the workers use. Used by
// the bad-input test (test_processes.cpp); also handy by hand against a live run.
//
// It waits for the run announcement (table size) and for a lease with table version
// > 0 granted to a real worker (so that path 0 is already applied and a real
// worker id, lease id and path id are known), then sends every kind of bad sample
// `--repeat` times, each twice: claiming the real worker's id (a forgery the
// coordinator must refuse as wrong_sender, whatever it holds: the id is bound to
// that worker's participant) and under its own worker id "injector" (for the
// coordinator's checks of the content). It prints one JSON object with the number
// sent per kind.
// With `--until-announced` it exits 0 as soon as the run has been announced.
// With `--hold` it prints "listening" once it has the announcement, and, once it has
// seen that lease, takes a lease of its own (worker id "inject-hold") and heartbeats
// while it injects: in a sync run that round cannot close, so the run outlasts the
// injection whatever its speed; the coordinator re-issues the held paths once the
// injector has left and is declared lost.
// With `--flood S` it then floods the run for S seconds: work requests and heartbeats
// from ever new worker ids, garbage results, operator checkpoint requests, and table
// chunks of updates that never complete (for the workers' memory).
//
//   hhadp_inject --dds fastdds --domain 7 --run-id r1 [--participant-profiles F
//                --participant-profile P | --cyclone-config URI] [--repeat 3] [--hold]
//                [--flood S]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "transport/transport.h"

namespace {

using namespace std::chrono_literals;

int Usage(const char* why) {
  std::cerr << "hhadp_inject: " << why
            << "\nusage: hhadp_inject --dds V --domain N --run-id R [--participant-profiles F "
               "--participant-profile P] [--cyclone-config URI] [--repeat N] [--timeout-s S] "
               "[--hold] [--flood S]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  hhadp::TransportOptions to;
  // A worker's subscriptions (announcements, leases, table chunks, heartbeats,
  // control), drained while it floods: it reads no topic whose full history would
  // hold back the run's writers (docs/DISTRIBUTED.md "Threat model").
  to.role = hhadp::TransportRole::kWorker;
  to.participant_name = "injector";
  int repeat = 3;
  double timeout_s = 60;
  double flood_s = 0;
  bool hold = false;
  bool announced_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--hold") {
      hold = true;
      continue;
    }
    if (k == "--until-announced") {
      announced_only = true;
      continue;
    }
    if (i + 1 >= argc) return Usage(("missing value of " + k).c_str());
    const std::string v = argv[++i];
    if (k == "--dds")
      hhadp::SelectTransport(to, v);
    else if (k == "--domain")
      to.domain_id = std::stoi(v);
    else if (k == "--run-id")
      to.run_id = v;
    else if (k == "--qos")
      to.qos_profiles_file = v;
    else if (k == "--participant-profiles")
      to.participant_profiles_file = v;
    else if (k == "--participant-profile")
      to.participant_profile = v;
    else if (k == "--cyclone-config")
      to.cyclone_config_uri = v;
    else if (k == "--repeat")
      repeat = std::stoi(v);
    else if (k == "--timeout-s")
      timeout_s = std::stod(v);
    else if (k == "--flood")
      flood_s = std::stod(v);
    else
      return Usage(("unknown option " + k).c_str());
  }
  if (to.qos_profiles_file.empty())
    to.qos_profiles_file = std::string(HHADP_SOURCE_DIR) + "/deploy/dds/qos.xml";
  try {
    auto t = hhadp::MakeTransport(to);
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    std::uint64_t cells = 0;
    hhadp::wire::Lease lease;
    bool have_lease = false;
    while (!(cells && have_lease)) {
      if (std::chrono::steady_clock::now() > deadline) {
        std::cerr << "hhadp_inject: no announcement or lease of run " << to.run_id << "\n";
        return 1;
      }
      t->wait(50ms);
      std::vector<hhadp::wire::RunAnnouncement> anns;
      t->take(anns);
      for (const auto& a : anns) {
        if (!cells) std::cerr << "hhadp_inject: listening to run " << to.run_id << std::endl;
        cells = a.table_cells;
      }
      if (announced_only && cells) return 0;
      std::vector<hhadp::wire::Lease> leases;
      t->take(leases);
      for (const auto& l : leases)
        if (l.table_version > 0 && !l.path_ids.empty()) {
          lease = l;
          have_lease = true;
        }
    }
    const std::string hold_id = "inject-hold";
    const auto heartbeat = [&] {
      hhadp::wire::Heartbeat hb;
      hb.run_id = to.run_id;
      hb.sender_id = hold_id;
      hb.role = "worker";
      t->publish(hb);
    };
    // Waits a second, still heartbeating while a lease is held.
    const auto linger = [&] {
      for (int i = 0; i < 10; ++i) {
        if (hold) heartbeat();
        std::this_thread::sleep_for(100ms);
      }
    };
    if (hold) {
      hhadp::wire::WorkRequest req;
      req.run_id = to.run_id;
      req.worker_id = hold_id;
      req.credit = 1;
      req.needs_snapshot = true;  // joins this incarnation, as a starting worker does
      bool held = false;
      auto next_request = std::chrono::steady_clock::now();
      while (!held) {
        if (std::chrono::steady_clock::now() > deadline) {
          std::cerr << "hhadp_inject: no lease of our own in run " << to.run_id << "\n";
          return 1;
        }
        if (std::chrono::steady_clock::now() >= next_request) {
          t->publish(req);
          heartbeat();
          next_request = std::chrono::steady_clock::now() + 200ms;
        }
        t->wait(20ms);
        std::vector<hhadp::wire::Lease> leases;
        t->take(leases);
        for (const auto& l : leases) held = held || (l.worker_id == hold_id && !l.path_ids.empty());
        std::vector<hhadp::wire::TableChunk> chunks;
        t->take(chunks);
      }
      std::cerr << "hhadp_inject: holding a lease" << std::endl;
    }
    // Discovery of our observation writer by the coordinator's reader happens with
    // the rest of the endpoints; give it a moment so the first samples are not lost.
    linger();

    // A well-formed batch for the observed lease; each kind below breaks one thing.
    hhadp::wire::ObservationBatch good;
    good.run_id = to.run_id;
    good.worker_id = lease.worker_id;
    good.lease_id = lease.lease_id;
    auto& gp = good.paths.emplace_back();
    gp.path_id = lease.path_ids.front();
    gp.table_version = lease.table_version;
    gp.cells = {0, 1, 2, 3};
    gp.values = {1.0e6, 2.0e6, 3.0e6, 4.0e6};
    gp.path_objective_N2 = 5.0e6;
    for (auto& c : gp.cells) c = std::min<std::uint64_t>(c, cells - 1);

    // `b.paths[0]` is the one path of `good`.
    std::map<std::string, std::function<void(hhadp::wire::ObservationBatch&)>> kinds = {
        // Plausible results for the real worker's live lease: only who sent them is wrong.
        {"plausible", [](auto&) {}},
        {"foreign_run", [&](auto& b) { b.run_id = to.run_id + "-other"; }},
        {"schema", [](auto& b) { b.schema_version = hhadp::wire::kSchemaVersion + 7; }},
        {"cell_out_of_range", [&](auto& b) { b.paths[0].cells[1] = cells; }},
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
         [&](auto& b) {
           b.lease_id += 1'000'000;
           b.paths[0].path_id = lease.path_ids.back();
         }},
    };
    nlohmann::json sent = nlohmann::json::object();
    for (int r = 0; r < repeat; ++r) {
      for (auto& [name, breakit] : kinds) {
        for (const std::string& id : {lease.worker_id, std::string("injector")}) {
          hhadp::wire::ObservationBatch b = good;
          b.worker_id = id;
          breakit(b);
          t->publish(b);
          sent[name] = sent.value(name, 0) + 1;
        }
      }
      if (hold) heartbeat();
      std::this_thread::sleep_for(300ms);
    }
    std::uint64_t flooded = 0;
    const auto flood_end =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(flood_s);
    while (std::chrono::steady_clock::now() < flood_end) {
      const std::string id = "flood-" + std::to_string(flooded);
      hhadp::wire::WorkRequest req;
      req.run_id = to.run_id;
      req.worker_id = id;
      req.credit = 64;
      req.needs_snapshot = flooded % 2 == 0;
      t->publish(req);
      hhadp::wire::Heartbeat hb;
      hb.run_id = to.run_id;
      hb.sender_id = id + "-hb";
      hb.role = "worker";
      t->publish(hb);
      hhadp::wire::ObservationBatch b = good;
      b.worker_id = id;
      b.paths[0].cells[0] = cells + flooded;
      t->publish(b);
      hhadp::wire::Control ctl;
      ctl.run_id = to.run_id;
      ctl.command = "checkpoint";
      t->publish(ctl);
      hhadp::wire::TableChunk ch;
      ch.run_id = to.run_id;
      ch.snapshot = flooded % 2 == 0;
      ch.from_version = ch.snapshot ? 0 : 1'000'000 + flooded;
      ch.to_version = 2'000'000 + flooded;
      ch.chunk_count = 1000;
      ch.chunk_index = static_cast<std::uint32_t>(flooded % 999);
      for (std::uint64_t c = 0; c < 2000; ++c) {
        ch.cells.push_back(c % cells);
        ch.values.push_back(1.0);
        ch.visits.push_back(1);
      }
      t->publish(ch);
      ++flooded;
      std::vector<hhadp::wire::RunAnnouncement> a;
      std::vector<hhadp::wire::Lease> l;
      std::vector<hhadp::wire::TableChunk> c;
      std::vector<hhadp::wire::Heartbeat> h;
      std::vector<hhadp::wire::Control> k;
      t->take(a);
      t->take(l);
      t->take(c);
      t->take(h);
      t->take(k);
      std::this_thread::sleep_for(1ms);
    }
    sent["flood_rounds"] = flooded;
    linger();  // let reliable delivery finish before leaving
    nlohmann::json out = {{"sent", sent},
                          {"worker_id", lease.worker_id},
                          {"lease_id", lease.lease_id},
                          {"publish_failures", t->stats().publish_failures}};
    std::cout << out.dump() << std::endl;
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "hhadp_inject: " << e.what() << "\n";
    return 1;
  }
}
