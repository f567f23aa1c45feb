#include "app/dds_args.h"

#include <unistd.h>

#include <cctype>
#include <ctime>
#include <filesystem>
#include <random>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp::cli {
namespace {

std::string DefaultQos() {
  for (const std::string& p : {std::string("deploy/dds/qos.xml"),
                               std::string(HHADP_SOURCE_DIR_STR) + "/deploy/dds/qos.xml"})
    if (std::filesystem::exists(p)) return p;
  return "";
}

}  // namespace

bool DdsArgs::secure() const {
  const SecurityOptions& f = security_files;
  return !security_dir.empty() || !f.identity_ca_pem.empty() || !f.permissions_ca_pem.empty() ||
         !f.identity_cert_pem.empty() || !f.identity_key_pem.empty() || !f.governance_p7s.empty() ||
         !f.permissions_p7s.empty();
}

void DdsArgs::Validate() const {
  if (domain_id < 0 || domain_id > 232)
    throw InputError(fmt::format("--domain {}: must be in [0, 232]", domain_id));
  if (secure() && domain_id > 230)
    throw InputError(fmt::format(
        "--domain {}: secure runs need a domain id <= 230 (the permissions of make-certs.sh "
        "cover 0-230)",
        domain_id));
  // The other vendor's participant set-up would be ignored.
  const bool fastdds = vendor == DdsVendor::kFastDds;
  const auto other = [&](const char* flag) {
    throw InputError(fmt::format("{}: a {} setting, and this participant runs {} (--dds {})", flag,
                                 fastdds ? "Cyclone DDS" : "Fast DDS",
                                 fastdds ? "Fast DDS" : "Cyclone DDS", ToString(vendor)));
  };
  if (!fastdds && !participant_profiles_file.empty()) other("--participant-profiles");
  if (!fastdds && !participant_profile.empty()) other("--participant-profile");
  if (fastdds && !cyclone_config_uri.empty()) other("--cyclone-config");
  if (!security_identity.empty() && security_dir.empty())
    throw InputError("--security-identity: names an identity in --security-dir, not given");
}

TransportOptions ToTransportOptions(const DdsArgs& d, TransportRole role, const std::string& name,
                                    const std::string& identity) {
  d.Validate();
  TransportOptions t;
  t.vendor = d.vendor;
  t.domain_id = d.domain_id;
  t.run_id = d.run_id;
  t.qos_profiles_file = d.qos_file.empty() ? DefaultQos() : d.qos_file;
  t.participant_profiles_file = d.participant_profiles_file;
  t.participant_profile = d.participant_profile;
  t.cyclone_config_uri = d.cyclone_config_uri;
  t.participant_name = name;
  t.role = role;
  if (d.secure()) {
    std::string id = d.security_identity.empty() ? identity : d.security_identity;
    if (id.empty()) id = name;
    SecurityOptions s;
    if (!d.security_dir.empty()) s = SecurityFromCertDir(d.security_dir, id);
    s.enabled = true;
    const SecurityOptions& f = d.security_files;
    auto over = [](std::string& dst, const std::string& src) {
      if (!src.empty()) dst = src;
    };
    over(s.identity_ca_pem, f.identity_ca_pem);
    over(s.permissions_ca_pem, f.permissions_ca_pem);
    over(s.identity_cert_pem, f.identity_cert_pem);
    over(s.identity_key_pem, f.identity_key_pem);
    over(s.governance_p7s, f.governance_p7s);
    over(s.permissions_p7s, f.permissions_p7s);
    t.security = s;  // TransportOptions::Validate names any file that cannot be read
  }
  return t;
}

std::string HostName() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  std::string h = host;
  for (char& c : h)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') c = '-';
  return h.empty() ? "host" : h;
}

std::string UniqueRunId(const std::string& prefix) {
  std::random_device rd;
  return fmt::format("{}-{}-{}-{}-{:04x}", prefix, HostName(), getpid(), std::time(nullptr),
                     rd() & 0xffffu);
}

}  // namespace hhadp::cli
