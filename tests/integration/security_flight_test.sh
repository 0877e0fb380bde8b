#!/usr/bin/env bash
# A DDS-Security flight (docs/security.md): the whole stack with its own
# certificates hovers at 5 m, quadctl with its identity swaps a law, and four
# intruders each try to take the motors with zero rotor speeds at ownership
# strength 1000 (the attack that dropped the plain stack's vehicle) while
# reading true_state:
#   - a participant without credentials,
#   - one whose identity and permissions come from another CA,
#   - one with a valid identity whose permissions grant only health,
#   - one with a valid identity and a self-signed permissions document granting everything.
# Each must match no reader of actuator_cmd, receive 0 true_state samples and
# leave the vehicle at 5 m with no rejected command. A positive control then
# shows the channel the intruders were denied: a permitted identity
# (attitude_b) injecting NaN reaches the plant's reader, which rejects it.
source "$(dirname "$0")/lib.sh"
make_certs="$root/deploy/security/make_certs.sh"
# This test's own table: the project's identities plus 'intruder', granted only health.
cp "$root/deploy/security/access.table" "$run/access.table"
echo "intruder  quad/health  quad/health" >> "$run/access.table"
"$make_certs" --dir "$run/sec" --table "$run/access.table" >/dev/null
printf 'intruder  quad/*  quad/*\n' > "$run/other.table"
"$make_certs" --dir "$run/other" --table "$run/other.table" >/dev/null
# Forged: our identity CA and the intruder's real certificate, but a permissions
# CA of its own that signed a grant for everything.
mkdir -p "$run/forged/intruder"
cp "$run/sec/identity_ca.pem" "$run/forged/"
cp "$run/other/permissions_ca.pem" "$run/other/governance.smime" "$run/forged/"
cp "$run/sec/intruder/cert.pem" "$run/sec/intruder/key.pem" "$run/forged/intruder/"
cp "$run/other/intruder/permissions.smime" "$run/forged/intruder/"

"$root/deploy/up.sh" "${stack_cpu[@]}" --profile "$root/deploy/profiles/hover.yaml" --out "$run" --domain "$domain" --duration 60 \
  --secure --security-dir "$run/sec" --bridge 0
# The live view as its own identity (bridge: reads every topic): it receives the flight
# once its handshakes with every component are done (seconds each, under 20 s in all).
read -r bridge_url < "$run/bridge_url"
received=0
for (( i = 0; i < 40; i++ )); do
  received=$(curl --noproxy '*' -s "${bridge_url}stats.json" | python3 -c 'import json, sys; print(json.load(sys.stdin)["received"])' || echo 0)
  [ "$received" -gt 1000 ] && break
  sleep 0.5
done
[ "$received" -gt 1000 ] || fail "the secure bridge received $received samples in 20 s"
echo "ok   quad-bridge as identity 'bridge': $received samples received"
ctl() { "$bin/quadctl" "$@" --domain "$domain"; }
out=$(ctl swap attitude ntsmc --timeout 10 --security-dir "$run/sec") || fail "secure swap: $out"
echo "$out"; grep -q "accepted" <<<"$out" || fail "secure swap not confirmed: $out"

# z of the plant's status lines (one per second) logged since line $1.
altitudes_since() { tail -n +"$1" "$run/logs/plant.log" | sed -n 's/.*\] sim [0-9.]* s, z \([-0-9.]*\) m.*/\1/p'; }
# The four intruders try at once (each waits up to 5 s for a reader it never gets).
intrude() {  # KEY DENIAL quadctl-options...: started in the background, judged by judge_intruder
  local key="$1"; shift 2
  { rc=0; ctl inject zero --seconds 2 "$@" > "$run/intruder_$key.out" 2>&1 || rc=$?; echo "$rc" > "$run/intruder_$key.rc"; } &
  intruders+=($!)
}
judge_intruder() {  # KEY WHAT DENIAL: turned away for the reason expected, not failing for any other
  local key="$1" what="$2" denial="$3" rc out
  rc=$(cat "$run/intruder_$key.rc"); out=$(cat "$run/intruder_$key.out")
  echo "$what: rc $rc: $out"
  { [ "$rc" -eq 1 ] || [ "$rc" -eq 2 ]; } || fail "$what: quadctl exit $rc, expected 1 (no reader) or 2 (refused): $out"
  grep -qE "$denial" <<<"$out" || fail "$what: not turned away as expected ('$denial'): $out"
  grep -q "injected" <<<"$out" && fail "$what: reached a reader of actuator_cmd: $out"
  grep -qE "received [1-9]" <<<"$out" && fail "$what: read true_state: $out"
  return 0
}
no_reader="no reader of quad/attitude/actuator_cmd within 5 s"
mark=$(wc -l < "$run/logs/plant.log")
intruders=()
intrude none "$no_reader"
intrude other_ca "$no_reader|DDS-Security" --security-dir "$run/other" --identity intruder
intrude health_only "may not publish" --security-dir "$run/sec" --identity intruder
intrude forged "$no_reader|DDS-Security" --security-dir "$run/forged" --identity intruder
wait "${intruders[@]}"
judge_intruder none "no credentials" "$no_reader"
judge_intruder other_ca "another CA" "$no_reader|DDS-Security"
judge_intruder health_only "valid identity, health only" "may not publish"
grep -q "DDS-Security: identity 'intruder' may not publish 'quad/attitude/actuator_cmd'" "$run/intruder_health_only.out" ||
  fail "the health-only intruder was not told why"
judge_intruder forged "self-signed permissions" "$no_reader|DDS-Security"
sleep 1
altitudes_since "$mark" | awk '{ if ($1 < 4.9 || $1 > 5.1) { print "FAIL: altitude " $1 " m"; bad = 1 } } END { exit bad }' ||
  fail "the intruders moved the vehicle"
all_alive "after the intruders"

# Positive control: a permitted writer reaches the plant (which rejects NaN), the
# observer and the recorder: all three matched (their handshakes come seconds apart).
out=$(ctl inject nan --seconds 1 --readers 3 --security-dir "$run/sec" --identity attitude_b 2>&1) || fail "permitted injection: $out"
echo "control (attitude_b): $out"
grep -qE "injected [0-9]+ nan actuator_cmd samples at strength 1000 over 1.0 s to [1-9]" <<<"$out" ||
  fail "the permitted writer matched no reader: the intruder checks above prove nothing"
# The plant's rejections reach summary.json by its health (2 Hz): fly on 2.5 s
# of sim time before the stop, so that the recorder has them.
sim_now=$(grep -a "sim " "$run/logs/recorder.log" | tail -1 | sed -n 's/.*sim *\([0-9.]*\) s.*/\1/p')
wait_flight_end "$(awk -v s="${sim_now:-0}" 'BEGIN { printf "%.2f", s + 2.5 }')" || fail "the flight did not go on after the control"
all_alive
"$root/deploy/down.sh" "$run" >/dev/null
python3 - "$run" <<'PY'
import json, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
ev = s.get("events", [])
print("verdict", s["verdict"], "rmse", s["tracking"]["rmse_m"])
rej = s["rejected"]["plant"]["quad/attitude/actuator_cmd"]
print("plant rejected", rej)
assert s["verdict"] == "ok", s["verdict"]
assert rej > 0, "the positive control's NaN commands never reached the plant"
assert any("accepted" in e and e.startswith("attitude") for e in ev), "the secure swap is not an event"
PY
