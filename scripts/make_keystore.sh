#!/usr/bin/env bash
# make_keystore.sh: an SROS2-layout DDS-Security keystore for hump_predictor, with openssl only.
#
# Usage:
#   scripts/make_keystore.sh KEYSTORE [--policy FILE] [--domain ID] [--days N] [--ca-name CN]
#   scripts/make_keystore.sh --print-policy        # the built-in policy, to copy and edit
#
# What it writes (the layout `ros2 security create_keystore` / `create_enclave` write, and the
# file names rcl and rmw_dds_common look for in an enclave directory):
#
#   KEYSTORE/private/ca.key.pem               CA private key (identity CA = permissions CA)
#   KEYSTORE/private/{identity,permissions}_ca.key.pem -> ca.key.pem
#   KEYSTORE/public/ca.cert.pem               self-signed CA certificate
#   KEYSTORE/public/{identity,permissions}_ca.cert.pem -> ca.cert.pem
#   KEYSTORE/enclaves/governance.xml, governance.p7s (signed by the permissions CA)
#   KEYSTORE/enclaves/<enclave>/              one directory per enclave of the policy:
#       key.pem, cert.pem                     the enclave's identity (subject CN=<enclave>)
#       permissions.xml, permissions.p7s      its grant (signed by the permissions CA)
#       governance.p7s, identity_ca.cert.pem, permissions_ca.cert.pem   relative symlinks
#   (crl.pem, which rcl also picks up, is not written: there is no revocation here.)
#
# Signed documents are S/MIME (multipart/signed, certificate included), as the DDS-Security
# spec, SROS2 and Fast DDS (SMIME_read_PKCS7 + PKCS7_verify with PKCS7_TEXT) expect; they are
# made with `openssl smime -sign -text`, and checked with `openssl smime -verify -text`.
#
# An existing CA in KEYSTORE is reused, so enclaves can be added later; every enclave named in
# the policy gets a new key, certificate and permissions. Keys are EC P-256, signatures
# ECDSA-SHA256, as SROS2 makes them.
#
# The policy (data, not code) is a text file, one rule per line, '#' starts a comment:
#   ENCLAVE  node       NODE...     the standard entities of an rclpy node NODE in the
#                                   enclave: rosout, parameter_events, ros_discovery_info and
#                                   its own parameter and type-description services
#   ENCLAVE  lifecycle  NODE...     the lifecycle services and transition_event of NODE
#   ENCLAVE  publish    TOPIC...    may publish ROS topic TOPIC      (DDS topic rt/TOPIC)
#   ENCLAVE  subscribe  TOPIC...    may subscribe to ROS topic TOPIC (rt/TOPIC)
#   ENCLAVE  serve      SERVICE...  may serve SERVICE  (subscribe rq/SERVICERequest,
#                                   publish rr/SERVICEReply)
#   ENCLAVE  call       SERVICE...  may call SERVICE   (publish rq/..Request, subscribe rr/..Reply)
# Names are fully qualified ROS names; the leading '/' is optional. Everything not granted is
# denied (<default>DENY</default>). Requires bash and openssl (Debian: apt-get install openssl).
#
# NOTE: the Fast DDS in the pinned PyPI wheels is built without DDS-Security (see
# docs/security.md), so a node there refuses to start with this keystore and
# ROS_SECURITY_ENABLE=true. The keystore is for a ROS 2 whose Fast DDS has security built in.

set -euo pipefail

read -r -d '' DEFAULT_POLICY <<'EOF' || true
# enclave          rule       names
/hump_predictor    node       hump_predictor
/hump_predictor    lifecycle  hump_predictor
/hump_predictor    subscribe  wind release measured_speed track_occupancy
/hump_predictor    publish    envelope diagnostics

# the operator's client: feeds the node, reads its output, calibrates and drives it
/yard_client       node       yard_client
/yard_client       publish    wind release measured_speed track_occupancy
/yard_client       subscribe  envelope diagnostics
/yard_client       call       hump_predictor/get_parameters hump_predictor/set_parameters
/yard_client       call       hump_predictor/set_parameters_atomically
/yard_client       call       hump_predictor/describe_parameters hump_predictor/list_parameters
/yard_client       call       hump_predictor/get_state hump_predictor/change_state

# least-privilege sources and sinks
/release_source    node       release_source
/release_source    publish    release
/wind_station      node       wind_station
/wind_station      publish    wind
/speed_detectors   node       speed_detectors
/speed_detectors   publish    measured_speed
/track_circuits    node       track_circuits
/track_circuits    publish    track_occupancy
/display           node       display
/display           subscribe  envelope diagnostics
EOF

die() { echo "make_keystore.sh: $*" >&2; exit 1; }

usage() { sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; }

KEYSTORE="" POLICY="" DOMAIN="${ROS_DOMAIN_ID:-0}" DAYS=3650 CA_NAME="hump_predictor keystore CA"
while [ $# -gt 0 ]; do
    case "$1" in
        --policy) POLICY="${2:?--policy needs a file}"; shift 2 ;;
        --domain) DOMAIN="${2:?--domain needs an id}"; shift 2 ;;
        --days) DAYS="${2:?--days needs a number}"; shift 2 ;;
        --ca-name) CA_NAME="${2:?--ca-name needs a name}"; shift 2 ;;
        --print-policy) printf '%s\n' "$DEFAULT_POLICY"; exit 0 ;;
        -h|--help) usage; exit 0 ;;
        -*) die "unknown option $1 (see --help)" ;;
        *) [ -z "$KEYSTORE" ] || die "only one KEYSTORE directory"; KEYSTORE="$1"; shift ;;
    esac
done
[ -n "$KEYSTORE" ] || { usage >&2; exit 2; }
if ! [[ "$DOMAIN" =~ ^[0-9]+$ ]] || [ "$DOMAIN" -gt 232 ]; then die "--domain: an id in [0, 232]"; fi
[[ "$DAYS" =~ ^[1-9][0-9]*$ ]] || die "--days: a positive number"
command -v openssl >/dev/null || die "openssl is missing (Debian/Ubuntu: apt-get install openssl)"
if [ -n "$POLICY" ]; then
    [ -r "$POLICY" ] || die "cannot read policy $POLICY"
    POLICY_TEXT="$(cat "$POLICY")"
else
    POLICY_TEXT="$DEFAULT_POLICY"
fi

xml_escape() { local s="$1"; s="${s//&/&amp;}"; s="${s//</&lt;}"; s="${s//>/&gt;}"; printf '%s' "$s"; }

# -- the policy, parsed: enclave -> space-separated DDS topic names per direction ----------
declare -A PUB SUB
ENCLAVES=()
add() {  # add ENCLAVE pub|sub DDS_TOPIC
    local -n table="$2"
    case " ${table[$1]:-} " in *" $3 "*) ;; *) table[$1]="${table[$1]:-} $3" ;; esac
}
lineno=0
while IFS= read -r line; do
    lineno=$((lineno + 1))
    line="${line%%#*}"
    read -r -a words <<<"$line" || true
    [ "${#words[@]}" -gt 0 ] || continue
    [ "${#words[@]}" -ge 3 ] || die "policy line $lineno: ENCLAVE RULE NAME... expected"
    enclave="${words[0]}" rule="${words[1]}"
    [[ "$enclave" =~ ^(/[A-Za-z_][A-Za-z0-9_]*)+$ ]] \
        || die "policy line $lineno: enclave '$enclave' is not a name such as /hump_predictor"
    case " ${ENCLAVES[*]:-} " in *" $enclave "*) ;; *) ENCLAVES+=("$enclave") ;; esac
    for name in "${words[@]:2}"; do
        name="${name#/}"
        [[ "$name" =~ ^[A-Za-z_][A-Za-z0-9_/]*$ ]] \
            || die "policy line $lineno: '$name' is not a ROS name"
        case "$rule" in
            publish) add "$enclave" PUB "rt/$name" ;;
            subscribe) add "$enclave" SUB "rt/$name" ;;
            serve) add "$enclave" SUB "rq/${name}Request"; add "$enclave" PUB "rr/${name}Reply" ;;
            call) add "$enclave" PUB "rq/${name}Request"; add "$enclave" SUB "rr/${name}Reply" ;;
            node)
                for t in rt/rosout rt/parameter_events ros_discovery_info; do
                    add "$enclave" PUB "$t"
                done
                add "$enclave" SUB ros_discovery_info
                for s in describe_parameters get_parameter_types get_parameters \
                         list_parameters set_parameters set_parameters_atomically \
                         get_type_description; do
                    add "$enclave" SUB "rq/$name/${s}Request"
                    add "$enclave" PUB "rr/$name/${s}Reply"
                done ;;
            lifecycle)
                add "$enclave" PUB "rt/$name/transition_event"
                for s in change_state get_state get_available_states get_available_transitions \
                         get_transition_graph; do
                    add "$enclave" SUB "rq/$name/${s}Request"
                    add "$enclave" PUB "rr/$name/${s}Reply"
                done ;;
            *) die "policy line $lineno: unknown rule '$rule' (node, lifecycle, publish, subscribe, serve, call)" ;;
        esac
    done
done <<<"$POLICY_TEXT"
[ "${#ENCLAVES[@]}" -gt 0 ] || die "the policy names no enclave"

# -- the CA ------------------------------------------------------------------------------------
umask 077
mkdir -p "$KEYSTORE/private" "$KEYSTORE/public" "$KEYSTORE/enclaves"
KEYSTORE="$(cd "$KEYSTORE" && pwd)"
CA_KEY="$KEYSTORE/private/ca.key.pem" CA_CERT="$KEYSTORE/public/ca.cert.pem"
if [ ! -s "$CA_KEY" ] || [ ! -s "$CA_CERT" ]; then
    openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$CA_KEY" 2>/dev/null
    openssl req -x509 -new -key "$CA_KEY" -sha256 -days "$DAYS" -subj "/CN=$CA_NAME" \
        -addext "basicConstraints=critical,CA:TRUE" \
        -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" -out "$CA_CERT"
    echo "created CA: $(openssl x509 -in "$CA_CERT" -noout -subject)"
else
    echo "reusing CA: $(openssl x509 -in "$CA_CERT" -noout -subject)"
fi
chmod 644 "$CA_CERT"
for kind in identity permissions; do
    ln -sfn ca.key.pem "$KEYSTORE/private/${kind}_ca.key.pem"
    ln -sfn ca.cert.pem "$KEYSTORE/public/${kind}_ca.cert.pem"
done

sign() {  # sign IN.xml OUT.p7s: S/MIME clear-signed by the permissions CA
    openssl smime -sign -text -md sha256 -in "$1" -out "$2" \
        -signer "$KEYSTORE/public/permissions_ca.cert.pem" \
        -inkey "$KEYSTORE/private/permissions_ca.key.pem"
    chmod 644 "$2"
}

SCHEMA="http://www.omg.org/spec/DDS-SECURITY/20170901"
# -- governance: authenticated, access-controlled, discovery and data protected ---------------
GOV="$KEYSTORE/enclaves/governance.xml"
cat >"$GOV" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by scripts/make_keystore.sh. Every participant must authenticate with a
     certificate of this keystore's CA and hold signed permissions for every topic it uses. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="$SCHEMA/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id>$DOMAIN</id>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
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
EOF
chmod 644 "$GOV"
sign "$GOV" "$KEYSTORE/enclaves/governance.p7s"

# -- the enclaves --------------------------------------------------------------------------------
topics_xml() {  # the <topic> lines of a space-separated list
    local t
    for t in $1; do printf '            <topic>%s</topic>\n' "$(xml_escape "$t")"; done
}
NOT_BEFORE="$(date -u +%Y-%m-%dT%H:%M:%S)"
NOT_AFTER="$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)"
for enclave in "${ENCLAVES[@]}"; do
    dir="$KEYSTORE/enclaves${enclave}"
    mkdir -p "$dir"
    # relative links back to the keystore root, as SROS2 makes them (keystore stays movable)
    up="$(realpath --relative-to="$dir" "$KEYSTORE")"
    openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$dir/key.pem" \
        2>/dev/null
    openssl req -new -key "$dir/key.pem" -subj "/CN=\\${enclave}" -out "$dir/cert.csr"
    openssl x509 -req -in "$dir/cert.csr" -CA "$CA_CERT" -CAkey "$CA_KEY" -sha256 \
        -days "$DAYS" -set_serial "0x$(openssl rand -hex 16)" -out "$dir/cert.pem" \
        -extfile <(printf 'basicConstraints=critical,CA:FALSE\n'
                   printf 'keyUsage=critical,digitalSignature,keyAgreement\n') 2>/dev/null
    rm -f "$dir/cert.csr"
    chmod 644 "$dir/cert.pem"
    name="$(xml_escape "$enclave")"
    cat >"$dir/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by scripts/make_keystore.sh from its policy: exactly these topics, nothing else. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="$SCHEMA/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name</subject_name>
      <validity>
        <not_before>$NOT_BEFORE</not_before>
        <not_after>$NOT_AFTER</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id>$DOMAIN</id>
        </domains>
        <publish>
          <topics>
$(topics_xml "${PUB[$enclave]:-}")
          </topics>
        </publish>
        <subscribe>
          <topics>
$(topics_xml "${SUB[$enclave]:-}")
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
    chmod 644 "$dir/permissions.xml"
    sign "$dir/permissions.xml" "$dir/permissions.p7s"
    ln -sfn "$up/enclaves/governance.p7s" "$dir/governance.p7s"
    ln -sfn "$up/public/identity_ca.cert.pem" "$dir/identity_ca.cert.pem"
    ln -sfn "$up/public/permissions_ca.cert.pem" "$dir/permissions_ca.cert.pem"
    read -r -a pubs <<<"${PUB[$enclave]:-}"
    read -r -a subs <<<"${SUB[$enclave]:-}"
    echo "enclave $enclave: ${#pubs[@]} publish, ${#subs[@]} subscribe grants"
done
echo "keystore ready: $KEYSTORE (domain $DOMAIN)"
