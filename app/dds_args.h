#pragma once
// Where a distributed run's messages go, as the command line gives it (the DDS flags of
// `train`, `coordinator` and `worker`), and the names a run and a worker get by default.
#include <string>

#include "common/name_value.h"
#include "transport/transport.h"

namespace hhadp::cli {

// Where a distributed run's messages go (transport/transport.h), as the command line
// gives it. DDS-Security: a directory made by deploy/security/make-certs.sh and the
// identity in it; the single-file flags override paths from the directory.
struct DdsArgs {
  DdsVendor vendor = TransportOptions{}.vendor;
  int domain_id = 0;
  std::string run_id;  // empty: a unique id per launch (coordinator, local training)
  std::string qos_file;
  std::string participant_profiles_file;
  std::string participant_profile;
  std::string cyclone_config_uri;
  std::string security_dir;
  std::string security_identity;  // empty: the role's default identity
  SecurityOptions security_files;
  bool secure() const;
  // Throws InputError for a domain id out of range (secured: up to 230), the other
  // vendor's participant set-up, or an identity without its directory.
  void Validate() const;

  template <class A>
  void Serialize(A* a) {
    a->Visit(Doc(MakeNameValue("dds", &vendor), "DDS vendor"));
    a->Visit(Doc(MakeNameValue("domain", &domain_id), "DDS domain id (0-232; secured: 0-230)"));
    a->Visit(Doc(HHADP_NVP(run_id), "Run id, the DDS partition (default: unique per launch)"));
    a->Visit(Doc(MakeNameValue("qos", &qos_file), "QoS profiles XML (default deploy/dds/qos.xml)"));
    a->Visit(Doc(MakeNameValue("participant_profiles", &participant_profiles_file),
                 "Fast DDS participant XML"));
    a->Visit(Doc(HHADP_NVP(participant_profile), "Fast DDS participant profile name"));
    a->Visit(Doc(MakeNameValue("cyclone_config", &cyclone_config_uri),
                 "Cyclone config URI (file://... or inline XML)"));
    a->Visit(Doc(HHADP_NVP(security_dir),
                 "DDS-Security with the files of deploy/security/make-certs.sh DIR"));
    a->Visit(Doc(HHADP_NVP(security_identity),
                 "NAME of the identity in --security-dir (default: the role's)"));
    a->Visit(Doc(MakeNameValue("security_identity_ca", &security_files.identity_ca_pem),
                 "Identity CA certificate (PEM)"));
    a->Visit(Doc(MakeNameValue("security_permissions_ca", &security_files.permissions_ca_pem),
                 "Permissions CA certificate (PEM)"));
    a->Visit(Doc(MakeNameValue("security_cert", &security_files.identity_cert_pem),
                 "This participant's certificate (PEM)"));
    a->Visit(Doc(MakeNameValue("security_key", &security_files.identity_key_pem),
                 "This participant's private key (PEM)"));
    a->Visit(Doc(MakeNameValue("security_governance", &security_files.governance_p7s),
                 "Signed governance (.p7s)"));
    a->Visit(Doc(MakeNameValue("security_permissions", &security_files.permissions_p7s),
                 "Signed permissions (.p7s)"));
  }
};

// The transport options of one participant. `identity`: the certificate name when
// security_identity is empty.
TransportOptions ToTransportOptions(const DdsArgs& d, TransportRole role, const std::string& name,
                                    const std::string& identity);

// This host's name with every character but [A-Za-z0-9-] replaced by '-' ("host" if none).
std::string HostName();
// A run id no other launch has: `prefix`, host, process, start time and a random tag.
std::string UniqueRunId(const std::string& prefix);

}  // namespace hhadp::cli
