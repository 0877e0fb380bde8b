#!/usr/bin/env bash
# DDS-Security artefacts for every identity of deploy/security/access.table
# (docs/security.md), made with openssl into a folder outside git:
#   deploy/security/make_certs.sh [--dir DIR] [--table FILE] [--days N]
#       [--protection mixed|encrypt|sign|none] [--org NAME] [--expired IDENTITY]... [--force]
#       [--vehicles NAME,...]   a fleet: also NAME.<identity> per row, its topics under quad/NAME/
#   DIR (default runs/security, or $QUAD_SECURITY_DIR) gets
#     identity_ca.pem        the CA that signs identity certificates (PKI-DH)
#     permissions_ca.pem     a separate CA that signs governance and permissions
#     governance.smime       signed governance (discovery and liveliness protected;
#                            per topic class protection, see governance_xml below)
#     <identity>/cert.pem key.pem permissions.smime   one per table row
#   The CA keys stay in DIR/private (mode 700). Nothing is remade while DIR is
#   complete, its certificates are valid for at least one more day and it was
#   made from the same table, protection and org (DIR/made_from); --force remakes
#   everything. --expired NAME makes NAME's identity certificate already expired
#   (tests). components/dds/security.cpp reads exactly this layout.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
dir="${QUAD_SECURITY_DIR:-$root/runs/security}"
table="$root/deploy/security/access.table"
days=365 protection=mixed org="quad-dds-testbed" force=0 expired=() vehicles=""
source "$root/deploy/lib.sh"
parse_options 2,18 "dir table days protection org expired+ force! vehicles" "$@"
command -v openssl >/dev/null || { echo "make_certs.sh: openssl not found (apt-get install openssl)" >&2; exit 2; }
[ -f "$table" ] || { echo "make_certs.sh: access table '$table' not found" >&2; exit 2; }
[[ "$days" =~ ^[1-9][0-9]*$ ]] || { echo "make_certs.sh: --days '$days': expected a positive integer" >&2; exit 2; }
case "$protection" in mixed|encrypt|sign|none) ;; *) echo "make_certs.sh: --protection '$protection': expected mixed, encrypt, sign or none" >&2; exit 2 ;; esac
[[ "$org" =~ ^[A-Za-z0-9._-]+$ ]] || { echo "make_certs.sh: --org '$org': letters, digits, . _ - only" >&2; exit 2; }

# The table: identity, publishes, subscribes (comma lists, "-" for none).
names=() publishes=() subscribes=()
lineno=0
while IFS= read -r line || [ -n "$line" ]; do
  lineno=$((lineno + 1))
  line="${line%%#*}"
  [ -n "${line//[[:space:]]/}" ] || continue
  read -r name pub sub extra <<<"$line"
  if [ -z "${sub:-}" ] || [ -n "${extra:-}" ] || ! [[ "$name" =~ ^[a-z][a-z0-9_]*$ ]]; then
    echo "make_certs.sh: $table:$lineno: expected 'identity publishes subscribes' (identity: lower case, digits, _)" >&2; exit 2
  fi
  for list in "$pub" "$sub"; do
    [ "$list" = "-" ] || [[ "$list" =~ ^[A-Za-z0-9_/*?.-]+(,[A-Za-z0-9_/*?.-]+)*$ ]] || {
      echo "make_certs.sh: $table:$lineno: bad topic list '$list'" >&2; exit 2; }
  done
  names+=("$name") publishes+=("$pub") subscribes+=("$sub")
done < "$table"
[ "${#names[@]}" -gt 0 ] || { echo "make_certs.sh: $table has no identity" >&2; exit 2; }
# A fleet (docs/security.md#a-fleet): each vehicle's identities hold the rows'
# grants with every topic under the vehicle's namespace, so one vehicle's
# components cannot write (or read) another's topics.
under_vehicle() {  # VEHICLE LIST: quad/X -> quad/VEHICLE/X
  [ "$2" = "-" ] && { echo "-"; return; }
  local t out=""
  IFS=',' read -ra ts <<<"$2"
  for t in "${ts[@]}"; do out+="${out:+,}quad/$1/${t#quad/}"; done
  echo "$out"
}
if [ -n "$vehicles" ]; then
  rows=${#names[@]}
  IFS=',' read -ra fleet <<<"$vehicles"
  for v in "${fleet[@]}"; do
    [[ "$v" =~ ^[a-z][a-z0-9_]{0,23}$ ]] || { echo "make_certs.sh: --vehicles '$v': a vehicle name is 1-24 of a-z 0-9 _, starting with a letter" >&2; exit 2; }
    for (( i = 0; i < rows; i++ )); do
      names+=("$v.${names[$i]}") publishes+=("$(under_vehicle "$v" "${publishes[$i]}")") subscribes+=("$(under_vehicle "$v" "${subscribes[$i]}")")
    done
  done
fi
for e in "${expired[@]}"; do
  printf '%s\n' "${names[@]}" | grep -qxF "$e" || { echo "make_certs.sh: --expired '$e' is not in $table" >&2; exit 2; }
done

made_from="table $(sha256sum "$table" | cut -d' ' -f1) protection $protection org $org expired ${expired[*]:-none} vehicles ${vehicles:-none} script $(sha256sum "$0" | cut -d' ' -f1)"
complete() {
  [ -f "$dir/made_from" ] && [ "$(cat "$dir/made_from")" = "$made_from" ] || return 1
  local f n
  for f in identity_ca.pem permissions_ca.pem governance.smime; do [ -s "$dir/$f" ] || return 1; done
  openssl x509 -in "$dir/identity_ca.pem" -noout -checkend 86400 >/dev/null || return 1
  openssl x509 -in "$dir/permissions_ca.pem" -noout -checkend 86400 >/dev/null || return 1
  for n in "${names[@]}"; do
    for f in cert.pem key.pem permissions.smime; do [ -s "$dir/$n/$f" ] || return 1; done
    printf '%s\n' "${expired[@]:-}" | grep -qxF "$n" && continue
    openssl x509 -in "$dir/$n/cert.pem" -noout -checkend 86400 >/dev/null || return 1
  done
}
if [ "$force" = 0 ] && complete; then
  echo "make_certs.sh: $dir is up to date (${#names[@]} identities)"
  exit 0
fi

mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
rm -rf "$dir/private" "$dir/made_from"
mkdir -m 700 "$dir/private"

# openssl ca: it alone sets explicit validity dates (an expired test certificate).
ca_conf() {  # NAME -> a minimal CA configuration in $work/NAME
  mkdir -p "$work/$1"
  : > "$work/$1/index.txt"
  cat > "$work/$1/ca.cnf" <<EOF
[ ca ]
default_ca = quad_ca
[ quad_ca ]
database = $work/$1/index.txt
new_certs_dir = $work/$1
serial = $work/$1/serial
default_md = sha256
policy = any
unique_subject = no
copy_extensions = none
[ any ]
countryName = optional
organizationName = optional
commonName = supplied
[ leaf ]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
EOF
  printf '%04X%04X%04X%04X%04X%04X%04X%04X\n' $RANDOM $RANDOM $RANDOM $RANDOM $RANDOM $RANDOM $RANDOM $RANDOM > "$work/$1/serial"
}
make_ca() {  # FILE-STEM CN
  openssl ecparam -name prime256v1 -genkey -noout -out "$dir/private/$1.key" 2>/dev/null
  openssl req -new -x509 -sha256 -days "$((days + 1))" -key "$dir/private/$1.key" \
    -subj "/C=DE/O=$org/CN=$2" -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" -out "$dir/$1.pem"
}
make_ca identity_ca "$org identity CA"
make_ca permissions_ca "$org permissions CA"

sign_smime() {  # IN OUT: S/MIME signed by the permissions CA (what Access-Permissions verifies)
  openssl smime -sign -text -in "$1" -out "$2" -signer "$dir/permissions_ca.pem" -inkey "$dir/private/permissions_ca.key"
}
iso() { date -u -d "$1" +%Y-%m-%dT%H:%M:%S; }

# Governance: one document for the whole domain range (up.sh picks a domain
# per run). Every participant must authenticate and hold permissions; discovery
# and liveliness are encrypted; each topic class gets its data protection:
#   mixed   (default) commands and setpoints ENCRYPT (AES-GCM), 1 kHz streams,
#           reference and diagnostics SIGN (AES-GMAC: authenticated, not secret)
#   encrypt every topic ENCRYPT;  sign  every topic SIGN
#   none    no topic data protected (join, discovery, liveliness and the
#           permissions still enforced): for measuring the per-sample cost
# docs/security.md has the measured cost of each.
command_kind=ENCRYPT stream_kind=SIGN
[ "$protection" = encrypt ] && stream_kind=ENCRYPT
[ "$protection" = sign ] && command_kind=SIGN
[ "$protection" = none ] && command_kind=NONE stream_kind=NONE
topic_rule() {  # EXPRESSION KIND
  cat <<EOF
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>$2</data_protection_kind>
        </topic_rule>
EOF
}
{
  cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
EOF
  for t in quad/attitude/actuator_cmd quad/position/attitude_setpoint quad/control/select quad/control/status; do
    topic_rule "$t" "$command_kind"
    topic_rule "quad/*/${t#quad/}" "$command_kind"  # a fleet's vehicle's
  done
  topic_rule "*" "$stream_kind"  # streams, reference, diagnostics, health (first match wins)
  cat <<EOF
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
} > "$work/governance.xml"
sign_smime "$work/governance.xml" "$dir/governance.smime"

topics_xml() {  # COMMA-LIST
  [ "$1" = "-" ] && return 0
  local t
  IFS=',' read -ra ts <<<"$1"
  for t in "${ts[@]}"; do printf '              <topic>%s</topic>\n' "$t"; done
}
not_before="$(iso "now - 1 hour")" not_after="$(iso "now + $days days")"
make_identity() {  # INDEX: one row's key, certificate and signed permissions
  local i="$1" n="${names[$1]}" subject dates
  mkdir -p "$dir/$n"
  (umask 077; openssl req -new -sha256 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout "$dir/$n/key.pem" \
    -subj "/C=DE/O=$org/CN=$n" -out "$work/$n.csr" 2>/dev/null)
  if printf '%s\n' "${expired[@]:-}" | grep -qxF "$n"; then
    dates=(-startdate "$(date -u -d '2 days ago' +%Y%m%d%H%M%SZ)" -enddate "$(date -u -d '1 day ago' +%Y%m%d%H%M%SZ)")
  else
    dates=(-days "$days")
  fi
  # A CA database of its own: identities are made in parallel.
  ca_conf "ca_$n"
  openssl ca -batch -notext -config "$work/ca_$n/ca.cnf" -extensions leaf -cert "$dir/identity_ca.pem" \
    -keyfile "$dir/private/identity_ca.key" "${dates[@]}" -in "$work/$n.csr" -out "$dir/$n/cert.pem" 2>"$work/$n.ca.log" \
    || { cat "$work/$n.ca.log" >&2; return 1; }
  # The grant's subject must be the certificate's, in RFC 2253 order as openssl prints it.
  subject="$(openssl x509 -in "$dir/$n/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')"
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <permissions>
    <grant name="$n">
      <subject_name>$subject</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
EOF
    if [ "${publishes[$i]}" != "-" ]; then
      printf '        <publish>\n          <topics>\n'; topics_xml "${publishes[$i]}"; printf '          </topics>\n        </publish>\n'
    fi
    if [ "${subscribes[$i]}" != "-" ]; then
      printf '        <subscribe>\n          <topics>\n'; topics_xml "${subscribes[$i]}"; printf '          </topics>\n        </subscribe>\n'
    fi
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } > "$work/$n.permissions.xml"
  sign_smime "$work/$n.permissions.xml" "$dir/$n/permissions.smime"
}
# One identity per CPU at a time (a fleet's 48 take seconds one by one).
running=() cpus=$(nproc)
for i in "${!names[@]}"; do
  make_identity "$i" &
  running+=($!)
  if (( ${#running[@]} >= cpus )); then wait "${running[0]}" || exit 1; running=("${running[@]:1}"); fi
done
for p in "${running[@]}"; do wait "$p" || exit 1; done
echo "$made_from" > "$dir/made_from"
echo "make_certs.sh: made ${#names[@]} identities in $dir (protection $protection, valid $days days)"
