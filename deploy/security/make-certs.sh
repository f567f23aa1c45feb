#!/usr/bin/env bash
# Makes a complete DDS-Security set-up for hhadp (both Fast DDS and Cyclone DDS):
#   make-certs.sh OUTDIR [NAME | ROLE:NAME ...]     (default names: coordinator worker)
# Every identity gets the grant of one role (docs/DISTRIBUTED.md, "Threat model"):
#   coordinator  publishes RunAnnouncement, Lease, TableChunk, Control, Heartbeat;
#                reads WorkRequest, ObservationBatch, Heartbeat, Control, RunAnnouncement
#   worker       publishes WorkRequest, ObservationBatch, Heartbeat;
#                reads RunAnnouncement, Lease, TableChunk, Heartbeat, Control
#   operator     publishes Control (a coordinator acts on `checkpoint` only); reads Heartbeat
# A bare NAME takes the role its name says: coordinator, coordinator-*, worker, worker-*,
# operator, operator-*. Any other NAME must be written ROLE:NAME (e.g. worker:host1-3 for
# `hhadp worker --worker-id host1-3`, which uses DIR/host1-3/); the script refuses to guess.
# OUTDIR gets:
#   identity_ca.pem, identity_ca_key.pem        CA that signs participant identities
#   permissions_ca.pem, permissions_ca_key.pem  CA that signs governance/permissions
#   governance.xml/.p7s   encrypt + authenticate everything, unauthenticated
#                         participants refused, discovery/liveliness/RTPS protected,
#                         read and write access control on every topic, data and
#                         metadata encrypted, domains 0-230 (Cyclone refuses ids > 230
#                         in these files)
#   permissions.xml/.p7s  one grant per NAME (the OMG DDS-Security 1.1 permissions
#                         document both vendors read): its role's topics, every
#                         partition (= run id), domains 0-230, everything else denied
#   NAME/cert.pem, NAME/key.pem   identity of participant NAME (subject CN=NAME,O=hhadp,C=XX)
# Every run makes new CAs: files of an earlier run do not validate against them, so
# every host needs the new set.
# Keys are EC P-256 (ECDSA-SHA256, supported by both vendors). The *_key.pem files
# of the CAs are secrets: keep them off the worker hosts. TransportOptions.security
# takes the paths (SecurityFromCertDir(OUTDIR, NAME) fills them).
# Subject names: the certificate subject, printed in RFC 2253 form (last RDN
# first: `openssl x509 -noout -subject -nameopt RFC2253` shows
# CN=NAME,O=hhadp,C=XX), must equal the permissions <subject_name> string
# exactly, so the DN is built C, O, CN (-subj /C=XX/O=hhadp/CN=NAME). With the
# reverse DN order Fast DDS 2.9 refuses to create the participant with no detail
# in its log (docs/DDS.md, vendor note 6).
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: $0 OUTDIR [NAME | ROLE:NAME ...]" >&2
  exit 2
fi
out="$1"
shift
specs=("$@")
[ ${#specs[@]} -eq 0 ] && specs=(coordinator worker)

# The role of a bare NAME, from the name; empty when the name does not say.
role_of_name() {
  case "$1" in
    coordinator | coordinator-*) echo coordinator ;;
    worker | worker-*) echo worker ;;
    operator | operator-*) echo operator ;;
    *) echo "" ;;
  esac
}

# Parallel arrays: names[i] gets the grant of roles[i]. Checked before anything is written.
names=()
roles=()
for spec in "${specs[@]}"; do
  if [[ "$spec" == *:* ]]; then
    role="${spec%%:*}"
    name="${spec#*:}"
  else
    name="$spec"
    role="$(role_of_name "$name")"
  fi
  if [ -z "$role" ]; then
    echo "make-certs: cannot tell the role of '$name'; write coordinator:$name, worker:$name or operator:$name" >&2
    exit 2
  fi
  case "$role" in
    coordinator | worker | operator) ;;
    *)
      echo "make-certs: unknown role '$role' in '$spec' (coordinator, worker or operator)" >&2
      exit 2
      ;;
  esac
  # The name becomes a directory and a certificate subject: no separators or DN syntax.
  if ! [[ "$name" =~ ^[A-Za-z0-9._-]+$ ]]; then
    echo "make-certs: name '$name' may hold only [A-Za-z0-9._-]" >&2
    exit 2
  fi
  # One certificate subject gets one grant: a second would give it a second role.
  for n in "${names[@]}"; do
    if [ "$n" = "$name" ]; then
      echo "make-certs: name '$name' given twice" >&2
      exit 2
    fi
  done
  names+=("$name")
  roles+=("$role")
done
org="hhadp"
country="XX"
days=3650

mkdir -p "$out"
cd "$out"

make_ca() {  # $1 = file prefix, $2 = common name
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1_key.pem" 2>/dev/null
  openssl req -x509 -new -key "$1_key.pem" -sha256 -days "$days" \
    -subj "/C=$country/O=$org/CN=$2" -out "$1.pem"
}

make_identity() {  # $1 = participant name
  mkdir -p "$1"
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1/key.pem" 2>/dev/null
  openssl req -new -key "$1/key.pem" -subj "/C=$country/O=$org/CN=$1" -out "$1/csr.pem"
  openssl x509 -req -in "$1/csr.pem" -CA identity_ca.pem -CAkey identity_ca_key.pem \
    -CAcreateserial -days "$days" -sha256 -out "$1/cert.pem" 2>/dev/null
  rm -f "$1/csr.pem"
}

write_governance() {
  cat > governance.xml <<'XML'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
}

# The topics each role may publish and subscribe to (transport_internal::Publishes and
# Subscribes in transport/transport.cpp create exactly these endpoints).
topics_xml() {  # $1 = role, $2 = publish | subscribe
  local t
  case "$1/$2" in
    coordinator/publish) t="hhadp_RunAnnouncement hhadp_Lease hhadp_TableChunk hhadp_Control hhadp_Heartbeat" ;;
    coordinator/subscribe) t="hhadp_WorkRequest hhadp_ObservationBatch hhadp_Heartbeat hhadp_Control hhadp_RunAnnouncement" ;;
    worker/publish) t="hhadp_WorkRequest hhadp_ObservationBatch hhadp_Heartbeat" ;;
    worker/subscribe) t="hhadp_RunAnnouncement hhadp_Lease hhadp_TableChunk hhadp_Heartbeat hhadp_Control" ;;
    operator/publish) t="hhadp_Control" ;;
    operator/subscribe) t="hhadp_Heartbeat" ;;
  esac
  for topic in $t; do printf '<topic>%s</topic>' "$topic"; done
}

write_grant() {  # $1 = participant name, $2 = role
  local not_before not_after
  not_before="$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)"
  not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"
  cat <<XML
    <grant name="hhadp_$2_$1">
      <subject_name>CN=$1,O=$org,C=$country</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
        <publish>
          <topics>$(topics_xml "$2" publish)</topics>
          <partitions><partition>*</partition></partitions>
        </publish>
        <subscribe>
          <topics>$(topics_xml "$2" subscribe)</topics>
          <partitions><partition>*</partition></partitions>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
XML
}

write_permissions() {
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"'
    echo '     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">'
    echo '  <permissions>'
    for i in "${!names[@]}"; do write_grant "${names[$i]}" "${roles[$i]}"; done
    echo '  </permissions>'
    echo '</dds>'
  } > permissions.xml
}

sign() {  # $1 = xml file; S/MIME clear-signed by the permissions CA
  openssl smime -sign -in "$1" -text -out "${1%.xml}.p7s" \
    -signer permissions_ca.pem -inkey permissions_ca_key.pem
}

make_ca identity_ca "hhadp Identity CA"
make_ca permissions_ca "hhadp Permissions CA"
for n in "${names[@]}"; do make_identity "$n"; done
write_governance
write_permissions
sign governance.xml
sign permissions.xml
echo "make-certs: wrote CAs, governance, permissions and ${#names[@]} identities to $(pwd)"
for i in "${!names[@]}"; do echo "  ${names[$i]}: ${roles[$i]}"; done
