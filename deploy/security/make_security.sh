#!/usr/bin/env bash
# DDS Security for the services: a CA, one identity per role, a signed
# governance document and signed per-role permissions, and a Fast DDS
# profile per role (deploy/qos/local.xml plus the security plugins).
#   deploy/security/make_security.sh OUT_DIR [DOMAIN_MIN DOMAIN_MAX]
# Then start each service with --profile OUT_DIR/profile_<role>.xml
# (role: learner, envsim, actor, monitor).  Only the learner may write weights,
# control and progress, only envsims observations, rollouts and the live
# view's frames, only actors actions and UAV liveliness; the monitor only reads (the live view
# and the learner's progress); a participant without an identity of this CA
# matches nothing.
set -euo pipefail
OUT=$1
DMIN=${2:-0}
DMAX=${3:-232}
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
mkdir -p "$OUT"
cd "$OUT"
SUBJ_BASE="/C=ES/O=TAG-MAPPO"

openssl ecparam -name prime256v1 -genkey -noout -out ca_key.pem 2>/dev/null
openssl req -x509 -new -key ca_key.pem -subj "$SUBJ_BASE/CN=tag-ca" -days 3650 -out ca.pem 2>/dev/null

for role in learner envsim actor monitor; do
  openssl ecparam -name prime256v1 -genkey -noout -out "${role}_key.pem" 2>/dev/null
  openssl req -new -key "${role}_key.pem" -subj "$SUBJ_BASE/CN=tag-$role" -out "$role.csr" 2>/dev/null
  openssl x509 -req -in "$role.csr" -CA ca.pem -CAkey ca_key.pem -CAcreateserial -days 3650 \
    -out "${role}_cert.pem" 2>/dev/null
  rm -f "$role.csr"
done

cat > governance.xml <<GOV
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$DMIN</min><max>$DMAX</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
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
GOV

grant() {  # role publishes... -- subscribes...
  local role=$1; shift
  local pub="" sub="" side=pub
  for t in "$@"; do
    if [[ $t == -- ]]; then side=sub; continue; fi
    if [[ $side == pub ]]; then pub+="<topic>$t</topic>"; else sub+="<topic>$t</topic>"; fi
  done
  # A read-only role has no publish rule at all (an empty topic list is not
  # a valid one); DENY then refuses every writer it tries to create.
  local pub_rule="" sub_rule=""
  [[ -n $pub ]] && pub_rule="<publish><topics>$pub</topics></publish>"
  [[ -n $sub ]] && sub_rule="<subscribe><topics>$sub</topics></subscribe>"
  cat <<GRANT
    <grant name="tag_$role">
      <!-- RFC 2253 order (CN first), the reverse of openssl's -subj -->
      <subject_name>CN=tag-$role,O=TAG-MAPPO,C=ES</subject_name>
      <validity><not_before>2020-01-01T00:00:00</not_before><not_after>2040-01-01T00:00:00</not_after></validity>
      <allow_rule>
        <domains><id_range><min>$DMIN</min><max>$DMAX</max></id_range></domains>
        $pub_rule
        $sub_rule
      </allow_rule>
      <default>DENY</default>
    </grant>
GRANT
}
for role in learner envsim actor monitor; do
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"><permissions>'
    case $role in
      learner) grant learner tag/v1/learner/policy tag/v1/learner/control tag/v1/learner/progress -- tag/v1/env/rollout ;;
      envsim) grant envsim "tag/v1/env/obs/*" tag/v1/env/rollout tag/v1/env/monitor -- tag/v1/actor/action "tag/v1/actor/alive/*" tag/v1/learner/control ;;
      monitor) grant monitor -- tag/v1/env/monitor tag/v1/learner/progress ;;
      actor) grant actor tag/v1/actor/action "tag/v1/actor/alive/*" -- "tag/v1/env/obs/*" tag/v1/learner/policy ;;
    esac
    echo '</permissions></dds>'
  } > "permissions_$role.xml"
  openssl smime -sign -in "permissions_$role.xml" -text -out "permissions_$role.smime" \
    -signer ca.pem -inkey ca_key.pem
done
openssl smime -sign -in governance.xml -text -out governance.smime -signer ca.pem -inkey ca_key.pem

# A profile per role: the local transports plus the security plugins.
for role in learner envsim actor monitor; do
  props=""
  add() { props+="            <property><name>$1</name><value>$2</value></property>\n"; }
  add dds.sec.auth.plugin builtin.PKI-DH
  add dds.sec.auth.builtin.PKI-DH.identity_ca "file://$OUT/ca.pem"
  add dds.sec.auth.builtin.PKI-DH.identity_certificate "file://$OUT/${role}_cert.pem"
  add dds.sec.auth.builtin.PKI-DH.private_key "file://$OUT/${role}_key.pem"
  add dds.sec.access.plugin builtin.Access-Permissions
  add dds.sec.access.builtin.Access-Permissions.permissions_ca "file://$OUT/ca.pem"
  add dds.sec.access.builtin.Access-Permissions.governance "file://$OUT/governance.smime"
  add dds.sec.access.builtin.Access-Permissions.permissions "file://$OUT/permissions_$role.smime"
  add dds.sec.crypto.plugin builtin.AES-GCM-GMAC
  block="        <propertiesPolicy>\n          <properties>\n$props          </properties>\n        </propertiesPolicy>\n"
  awk -v block="$block" '{ if ($0 ~ /<\/rtps>/) printf "%s", block; print }' \
    "$HERE/../qos/local.xml" > "profile_$role.xml"
done
chmod 600 ./*_key.pem
echo "make_security: CA, identities, signed governance and permissions, profiles in $OUT"
