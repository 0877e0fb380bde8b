#!/usr/bin/env bash
# DDS-Security start-up checks (docs/security.md), with real component
# processes and certificates this test makes: every bad credential stops the
# component at start-up with exit code 2 and a message that names the file and
# the reason (Fast DDS alone would give no participant, or one that silently
# never matches): a missing file, an expired certificate, a certificate from
# another CA, a key of another identity, a permissions document edited after
# signing, a grant for another subject, and a topic the permissions do not
# grant. Good credentials start the same component.
source "$(dirname "$0")/lib.sh"
make_certs="$root/deploy/security/make_certs.sh"
"$make_certs" --dir "$run/sec" --expired probe >/dev/null
"$make_certs" --dir "$run/other" >/dev/null  # another identity CA and permissions CA, same names
profile="$root/deploy/profiles/hover.yaml"
# start DIR IDENTITY [component executable]: runs it for 1 s; prints its log, returns its exit code.
start() {
  local dir="$1" identity="$2" exe="${3:-quad-plant}" rc=0
  timeout 20 "$bin/$exe" --profile "$profile" --domain "$domain" --duration 1 \
    --set runtime.security.enabled=true --set "runtime.security.dir=$dir" \
    --set "runtime.security.identity=$identity" >"$run/out.log" 2>&1 || rc=$?
  cat "$run/out.log"
  return $rc
}
expect_refusal() {  # WHAT PATTERN DIR IDENTITY [exe]
  local what="$1" pattern="$2" out rc=0
  shift 2
  out=$(start "$@") || rc=$?
  [ "$rc" = 2 ] || fail "$what: exit code $rc, expected 2: $out"
  grep -qE "$pattern" <<<"$out" || fail "$what: no clear message (expected /$pattern/): $out"
  echo "ok: $what -> $(grep -oE "DDS-Security: .*" <<<"$out" | head -n 1)"
}
copy_of() { rm -rf "$run/$1"; cp -r "$run/sec" "$run/$1"; }

out=$(start "$run/sec" plant) || fail "good credentials did not start the plant: $out"
grep -q "waiting for quad/attitude/actuator_cmd" <<<"$out" || fail "the plant did not come up: $out"
echo "ok: good credentials start the plant"

expect_refusal "missing folder" "DDS-Security: $run/none/identity_ca.pem: identity CA not found" "$run/none" plant
copy_of nokey; rm "$run/nokey/plant/key.pem"
expect_refusal "missing private key" "DDS-Security: $run/nokey/plant/key.pem: private key not found" "$run/nokey" plant
expect_refusal "expired certificate" "$run/sec/probe/cert.pem: identity certificate rejected: certificate has expired" "$run/sec" probe quad-probe
copy_of foreign; cp "$run/other/plant/cert.pem" "$run/other/plant/key.pem" "$run/foreign/plant/"
expect_refusal "certificate from another CA" "foreign/plant/cert.pem: identity certificate rejected: unable to get local issuer certificate" "$run/foreign" plant
copy_of wrongkey; cp "$run/sec/sensors/key.pem" "$run/wrongkey/plant/key.pem"
expect_refusal "key of another identity" "wrongkey/plant/key.pem: does not match the identity certificate" "$run/wrongkey" plant
copy_of tampered; sed -i 's#<topic>quad/attitude/actuator_cmd</topic>#<topic>quad/*</topic>#' "$run/tampered/plant/permissions.smime"
grep -q "<topic>quad/\*</topic>" "$run/tampered/plant/permissions.smime" || fail "the test could not edit the permissions"
expect_refusal "permissions edited after signing" "tampered/plant/permissions.smime: permissions: the signature does not verify" "$run/tampered" plant
copy_of swapped; cp "$run/sec/sensors/permissions.smime" "$run/swapped/plant/permissions.smime"
expect_refusal "grant for another subject" "no grant for the certificate's subject 'CN=plant,O=quad-dds-testbed,C=DE' \(grants for: 'CN=sensors" "$run/swapped" plant
copy_of othergov; cp "$run/other/governance.smime" "$run/othergov/governance.smime"
expect_refusal "governance signed by another CA" "othergov/governance.smime: governance: the signature does not verify against the permissions CA" "$run/othergov" plant
# Valid credentials, but the sensors' identity may not publish the plant's topic.
expect_refusal "topic not granted" "DDS-Security: identity 'sensors' may not (publish 'quad/plant/true_state'|subscribe to 'quad/attitude/actuator_cmd') \(permissions '$run/sec/sensors/permissions.smime'" "$run/sec" sensors
# quadctl: the same checks and messages, exit code 2.
rc=0; out=$("$bin/quadctl" swap attitude ntsmc --domain "$domain" --timeout 1 --security-dir "$run/sec" --identity plant 2>&1) || rc=$?
[ "$rc" = 2 ] && grep -qE "identity 'plant' may not (publish 'quad/control/select'|subscribe to 'quad/control/status')" <<<"$out" || fail "quadctl as plant: rc $rc: $out"
echo "ok: quadctl with an identity that may not publish control/select -> $out"
# quad-replay: its own identity may play every topic; another's may not.
"$bin/quadsim" --scenario hover --duration 1 --out "$run/rec" >/dev/null || fail "quadsim"
rc=0; out=$(timeout 30 "$bin/quad-replay" "$run/rec/recording.mcap" --domain "$domain" --secure --set "runtime.security.dir=$run/sec" 2>&1) || rc=$?
[ "$rc" = 0 ] && grep -q "6 topics" <<<"$out" || fail "quad-replay --secure as replay: rc $rc: $out"
echo "ok: quad-replay --secure plays a recording as identity 'replay'"
rc=0; out=$(timeout 30 "$bin/quad-replay" "$run/rec/recording.mcap" --domain "$domain" --secure --set "runtime.security.dir=$run/sec" \
  --set runtime.security.identity=sensors 2>&1) || rc=$?
[ "$rc" = 2 ] && grep -qE "identity 'sensors' may not (publish|subscribe to)" <<<"$out" || fail "quad-replay --secure as sensors: rc $rc: $out"
echo "ok: quad-replay with an identity that may not play the topics -> exit 2"
