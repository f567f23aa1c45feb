// Transport factory, option validation and the vendor-neutral helpers of internal.h.
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>

#include "common/error.h"
#include "transport/internal.h"

namespace hhadp {
namespace transport_internal {
namespace {

constexpr std::array<TopicInfo, kTopicCount> kTopics = {{
    {"hhadp_RunAnnouncement", "hhadp.run_announcement.writer", "hhadp.run_announcement.reader"},
    {"hhadp_WorkRequest", "hhadp.work_request.writer", "hhadp.work_request.reader"},
    {"hhadp_Lease", "hhadp.lease.writer", "hhadp.lease.reader"},
    {"hhadp_ObservationBatch", "hhadp.observation_batch.writer", "hhadp.observation_batch.reader"},
    {"hhadp_TableChunk", "hhadp.table_chunk.writer", "hhadp.table_chunk.reader"},
    {"hhadp_Heartbeat", "hhadp.heartbeat.writer", "hhadp.heartbeat.reader"},
    {"hhadp_Control", "hhadp.control.writer", "hhadp.control.reader"},
}};

}  // namespace

const TopicInfo& Info(Topic topic) {
  return kTopics.at(static_cast<std::size_t>(topic));
}

bool Subscribes(TransportRole role, Topic topic) {
  switch (role) {
    case TransportRole::kObserver:
      return true;
    case TransportRole::kCoordinator:
      // RunAnnouncement: lets a coordinator notice a second coordinator on its run.
      // Control: an operator's checkpoint request.
      return topic == Topic::kWorkRequest || topic == Topic::kObservationBatch ||
             topic == Topic::kHeartbeat || topic == Topic::kControl ||
             topic == Topic::kRunAnnouncement;
    case TransportRole::kWorker:
      return topic == Topic::kRunAnnouncement || topic == Topic::kLease ||
             topic == Topic::kTableChunk || topic == Topic::kHeartbeat || topic == Topic::kControl;
    case TransportRole::kOperator:
      return topic == Topic::kHeartbeat;
  }
  return false;
}

bool Publishes(TransportRole role, Topic topic) {
  switch (role) {
    case TransportRole::kObserver:
      return true;
    case TransportRole::kCoordinator:
      return topic == Topic::kRunAnnouncement || topic == Topic::kLease ||
             topic == Topic::kTableChunk || topic == Topic::kHeartbeat || topic == Topic::kControl;
    case TransportRole::kWorker:
      return topic == Topic::kWorkRequest || topic == Topic::kObservationBatch ||
             topic == Topic::kHeartbeat;
    case TransportRole::kOperator:
      return topic == Topic::kControl;
  }
  return false;
}

std::string GuidHex(const unsigned char* bytes, std::size_t size) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex(2 * size, '0');
  for (std::size_t i = 0; i < size; ++i) {
    hex[2 * i] = kDigits[bytes[i] >> 4];
    hex[2 * i + 1] = kDigits[bytes[i] & 0xf];
  }
  return hex;
}

void RequireSecuritySupport(const TransportOptions& options, bool library_has_security) {
  if (!options.security.enabled || library_has_security) return;
  throw InputError("transport.security.enabled = true: this " +
                   std::string(ToString(options.vendor)) +
                   " library was built without DDS-Security and would run unsecured; use a "
                   "build with security or run without --security-*");
}

TransportStats StatsCounter::snapshot() const {
  TransportStats s;
  s.published = published_.load(std::memory_order_relaxed);
  s.received = received_.load(std::memory_order_relaxed);
  s.rejected_foreign_run = foreign_run_.load(std::memory_order_relaxed);
  s.rejected_schema = bad_schema_.load(std::memory_order_relaxed);
  s.publish_failures = publish_failures_.load(std::memory_order_relaxed);
  s.writers_refused = writers_refused_.load(std::memory_order_relaxed);
  return s;
}

std::string ResolvedQosFile(const TransportOptions& options) {
  if (!options.qos_profiles_file.empty()) return options.qos_profiles_file;
  return std::string(HHADP_DEFAULT_QOS_FILE);
}

}  // namespace transport_internal

SecurityOptions SecurityFromCertDir(const std::string& dir, const std::string& name) {
  SecurityOptions s;
  s.enabled = true;
  s.identity_ca_pem = dir + "/identity_ca.pem";
  s.permissions_ca_pem = dir + "/permissions_ca.pem";
  s.identity_cert_pem = dir + "/" + name + "/cert.pem";
  s.identity_key_pem = dir + "/" + name + "/key.pem";
  s.governance_p7s = dir + "/governance.p7s";
  s.permissions_p7s = dir + "/permissions.p7s";
  return s;
}

namespace {

[[noreturn]] void Reject(const std::string& field, const std::string& value,
                         const std::string& why) {
  throw InputError("transport." + field + " = " + value + ": " + why);
}

bool Readable(const std::string& path) {
  return std::ifstream(path).good();
}

void RequireReadable(const std::string& field, const std::string& path) {
  if (path.empty()) Reject(field, "\"\"", "a file path is required");
  if (!Readable(path)) Reject(field, path, "cannot open the file");
}

// Run ids become DDS partition names; keep them free of the partition wildcard
// characters (* ? [ ] \) so a run id can never match another run's partition.
bool ValidRunIdChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '_' || c == '.' || c == ':';
}

void ValidateRunId(const std::string& run_id) {
  if (run_id.empty()) Reject("run_id", "\"\"", "must not be empty (it is the DDS partition)");
  if (run_id.size() > 128) Reject("run_id", run_id, "longer than 128 characters");
  for (char c : run_id) {
    if (!ValidRunIdChar(c)) Reject("run_id", run_id, "only [A-Za-z0-9._:-] are allowed");
  }
}

void ValidateSecurity(const TransportOptions& o) {
  const SecurityOptions& s = o.security;
  if (!s.enabled) return;
  if (o.in_process) Reject("security.enabled", "true", "the inproc transport has no security");
  RequireReadable("security.identity_ca_pem", s.identity_ca_pem);
  RequireReadable("security.permissions_ca_pem", s.permissions_ca_pem);
  RequireReadable("security.identity_cert_pem", s.identity_cert_pem);
  RequireReadable("security.identity_key_pem", s.identity_key_pem);
  RequireReadable("security.governance_p7s", s.governance_p7s);
  RequireReadable("security.permissions_p7s", s.permissions_p7s);
}

void ValidateParticipantConfig(const TransportOptions& o) {
  if (!o.participant_profiles_file.empty()) {
    RequireReadable("participant_profiles_file", o.participant_profiles_file);
  }
  const std::string file_scheme = "file://";
  if (o.cyclone_config_uri.rfind(file_scheme, 0) == 0) {
    RequireReadable("cyclone_config_uri", o.cyclone_config_uri.substr(file_scheme.size()));
  }
}

}  // namespace

void TransportOptions::Validate() const {
  // 232 is the largest domain id whose RTPS port numbers (7400 + 250 * id + ...) fit.
  if (domain_id < 0 || domain_id > 232) {
    Reject("domain_id", std::to_string(domain_id), "must be in [0, 232]");
  }
  ValidateRunId(run_id);
  RequireReadable("qos_profiles_file", transport_internal::ResolvedQosFile(*this));
  ValidateParticipantConfig(*this);
  ValidateSecurity(*this);
}

void SelectTransport(TransportOptions& options, std::string_view name) {
  options.in_process = name == kInProcName;
  if (options.in_process) return;
  const std::optional<DdsVendor> v = FromString<DdsVendor>(name);
  if (!v) Reject("vendor", std::string(name), "must be fastdds, cyclone or inproc");
  options.vendor = *v;
}

std::unique_ptr<Transport> MakeTransport(const TransportOptions& options) {
  options.Validate();
  if (options.in_process) {
    // A private hub: only this transport (and nobody else) shares it.
    return MakeInProcTransport(MakeInProcHub(), options);
  }
#if defined(HHADP_WITH_DDS)
  if (options.vendor == DdsVendor::kFastDds)
    return transport_internal::MakeFastDdsTransport(options);
  return transport_internal::MakeCycloneTransport(options);
#else
  throw InputError("transport.vendor = " + std::string(ToString(options.vendor)) +
                   ": this hhadp was built without DDS (HHADP_WITH_DDS=OFF)");
#endif
}

}  // namespace hhadp
