#pragma once
// The one interface the trainer and worker see for messaging. Implementations:
// in-process (tests, serial runs), Fast DDS and Cyclone DDS (transport/*_transport.cpp;
// the vendor headers never leave this folder).
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/name_value.h"
#include "transport/messages.h"

namespace hhadp {

// The DDS library a participant runs on; participants of either vendor interoperate.
enum class DdsVendor { kFastDds, kCyclone };
inline constexpr EnumNameTable<DdsVendor, 2> kDdsVendorNames{
    {{DdsVendor::kFastDds, "fastdds"}, {DdsVendor::kCyclone, "cyclone"}}};
constexpr const auto& EnumNames(DdsVendor) {
  return kDdsVendorNames;
}

// What a participant publishes and reads (transport_internal::Publishes and Subscribes;
// deploy/security/make-certs.sh grants each role exactly these topics). kOperator: an
// operator's tool that asks a coordinator for a checkpoint (Control) and watches
// heartbeats. kObserver: every topic both ways (tests, monitors; no certificate role).
enum class TransportRole { kCoordinator, kWorker, kOperator, kObserver };

struct SecurityOptions {
  bool enabled = false;
  std::string identity_ca_pem;  // file paths (deploy/security/make-certs.sh makes them)
  std::string permissions_ca_pem;
  std::string identity_cert_pem;
  std::string identity_key_pem;
  std::string governance_p7s;
  std::string permissions_p7s;
};

struct TransportOptions {
  DdsVendor vendor = DdsVendor::kCyclone;
  // No DDS: MakeTransport gives a transport on a private in-process hub (MakeInProcTransport
  // shares one; neither reads `vendor`).
  bool in_process = false;
  int domain_id = 0;
  std::string run_id;             // used as the DDS partition
  std::string qos_profiles_file;  // XML QoS profiles (deploy/dds/qos.xml by default)
  // Participant-level (network) set-up, see deploy/dds/ and docs/DDS.md. Empty = vendor
  // defaults (SHM + multicast UDP for Fast DDS, multicast UDP for Cyclone).
  std::string participant_profiles_file;  // Fast DDS XML with <participant> profiles
  std::string participant_profile;        // Fast DDS participant profile name in that file
  std::string cyclone_config_uri;         // Cyclone config, as CYCLONEDDS_URI ("file://...")
  std::string participant_name;
  TransportRole role = TransportRole::kWorker;
  SecurityOptions security;
  void Validate() const;  // throws InputError naming the bad field
};

// The name of the in-process transport (Transport::vendor(), the tools' --vendor).
inline constexpr std::string_view kInProcName = "inproc";
// Sets the options' transport by name, as the tools take it: a DDS vendor's name, or
// kInProcName. Throws InputError for another name.
void SelectTransport(TransportOptions& options, std::string_view name);

// Counters a transport keeps about what it refused or could not deliver.
struct TransportStats {
  std::uint64_t published = 0;
  std::uint64_t received = 0;
  std::uint64_t rejected_foreign_run = 0;  // run_id does not match
  std::uint64_t rejected_schema = 0;       // schema_version does not match
  std::uint64_t publish_failures = 0;
  // Topics this transport published on whose writer the middleware would not create
  // (DDS-Security permissions deny the topic); every publish on them is a failure.
  std::uint64_t writers_refused = 0;

  template <class A>
  void Serialize(A* a) {
    a->Visit(HHADP_NVP(received));
    a->Visit(HHADP_NVP(published));
    a->Visit(HHADP_NVP(rejected_foreign_run));
    a->Visit(HHADP_NVP(rejected_schema));
    a->Visit(HHADP_NVP(publish_failures));
    a->Visit(HHADP_NVP(writers_refused));
  }
};

class Transport {
 public:
  virtual ~Transport() = default;

  virtual void publish(const wire::RunAnnouncement& m) = 0;
  virtual void publish(const wire::WorkRequest& m) = 0;
  virtual void publish(const wire::Lease& m) = 0;
  virtual void publish(const wire::ObservationBatch& m) = 0;
  virtual void publish(const wire::TableChunk& m) = 0;
  virtual void publish(const wire::Heartbeat& m) = 0;
  virtual void publish(const wire::Control& m) = 0;

  // Move every sample that has arrived since the last call into `out` (appended).
  // Samples of another run id or schema version are dropped and counted.
  virtual void take(std::vector<wire::RunAnnouncement>& out) = 0;
  virtual void take(std::vector<wire::WorkRequest>& out) = 0;
  virtual void take(std::vector<wire::Lease>& out) = 0;
  virtual void take(std::vector<wire::ObservationBatch>& out) = 0;
  virtual void take(std::vector<wire::TableChunk>& out) = 0;
  virtual void take(std::vector<wire::Heartbeat>& out) = 0;
  virtual void take(std::vector<wire::Control>& out) = 0;

  // Blocks until any sample may be available or the timeout passes.
  virtual void wait(std::chrono::milliseconds timeout) = 0;

  // Non-blocking: true when every TableChunk published so far has been acknowledged by
  // every matched reliable reader (or there is nothing to wait for). The coordinator
  // paces large snapshots with it so the KEEP_LAST chunk history never overwrites a
  // chunk a reader still lacks (docs/DISTRIBUTED.md, Table sync).
  virtual bool table_chunks_acknowledged() { return true; }

  // Number of matched remote participants (for "waiting for coordinator" logic).
  virtual int matched_peers() const = 0;
  // True only when the participant was created with DDS-Security by a vendor library
  // built with it (never from the options alone): what "(DDS-Security)" in a log means.
  virtual bool secured() const { return false; }
  // This participant as receivers see it in wire::*::sender (its GUID in hex).
  virtual std::string participant_id() const = 0;
  virtual TransportStats stats() const = 0;
  // The vendor's name (kDdsVendorNames), or "inproc".
  virtual std::string vendor() const = 0;
};

std::unique_ptr<Transport> MakeTransport(const TransportOptions& options);

// The SecurityOptions (enabled) for participant `name` in a directory made by
// deploy/security/make-certs.sh: DIR/identity_ca.pem, DIR/permissions_ca.pem,
// DIR/governance.p7s, DIR/permissions.p7s, DIR/NAME/cert.pem, DIR/NAME/key.pem.
SecurityOptions SecurityFromCertDir(const std::string& dir, const std::string& name);

// The in-process transport: every Transport made from the same hub sees every
// message published by the others (a tiny loopback "domain").
class InProcHub;
std::shared_ptr<InProcHub> MakeInProcHub();
std::unique_ptr<Transport> MakeInProcTransport(std::shared_ptr<InProcHub> hub,
                                               const TransportOptions& options);
// The options of an in-process participant of run `run_id` in `role` (the rest default).
TransportOptions InProcOptions(const std::string& run_id, TransportRole role);

}  // namespace hhadp
