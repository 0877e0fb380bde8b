#!/usr/bin/env bash
# A secure fleet (deploy/up.sh --secure with two vehicles, docs/security.md#a-fleet):
# each vehicle's components hold the access table's grants under their
# vehicle's namespace (identities v1.plant, v1.attitude, ...; v2 flies as one
# quad-vehicle process, identity v2.vehicle):
#   - both vehicles fly a hover to the end, verdict ok;
#   - quadctl as v1.quadctl reads v1's components' status; quad-fleet hears
#     each vehicle through its identity NAME.fleet;
#   - an identity of v2 (v2.attitude_b, which may command v2's motors) is
#     refused v1's motors: it may not publish quad/v1/attitude/actuator_cmd;
#   - v1.attitude_b's injection reaches v1's plant, which rejects it, and v2
#     never sees it (the channel the other vehicle's identity was denied).
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" --set "fleet.vehicles=[{name: v1}, {name: v2, offset_m: [3, 0], deployment: process}]" --scenario hover --duration 25 --out "$run" --domain "$domain" --restart never \
  --secure --security-dir "$run/sec" --set "scenario.window_s=[6,25]" > "$run/up.txt"
[ -f "$run/vehicles/v2/pids/vehicle.pid" ] || fail "v2 is not one vehicle process: $(ls "$run/vehicles/v2/pids")"
for v in v1 v2; do for c in plant attitude quadctl attitude_b vehicle; do
  [ -s "$run/sec/$v.$c/cert.pem" ] || fail "no identity $v.$c in $run/sec"
done; done
echo "ok   a secure fleet: identities made per vehicle ($(ls -d "$run"/sec/v1.* | wc -l) for v1)"
flight_dir="$run/vehicles/v2"
sleep 10
ctl() { "$bin/quadctl" "$@" --domain "$domain" --qos "$run/qos/fleet.xml" --security-dir "$run/sec"; }
out=$(ctl status --vehicle v1 --seconds 3 2>&1) || fail "quadctl status --vehicle v1 as v1.quadctl: $out"
grep -q "attitude" <<<"$out" || fail "quadctl status as v1.quadctl saw no attitude controller: $out"
echo "ok   quadctl as v1.quadctl reads v1's status"
# The separation failsafe's link to each vehicle as NAME.fleet (reads its true_state, may command its trajectory).
for v in v1 v2; do grep -q "$v: heard" "$run/logs/fleet.log" || { cat "$run/logs/fleet.log"; fail "quad-fleet (as $v.fleet) does not hear $v"; }; done
echo "ok   quad-fleet hears both vehicles as v1.fleet and v2.fleet"
rc=0
out=$(ctl inject nan --vehicle v1 --identity v2.attitude_b --seconds 1 2>&1) || rc=$?
[ "$rc" != 0 ] || fail "v2.attitude_b's injection into v1's commands was not refused: $out"
grep -q "identity 'v2.attitude_b' may not publish 'quad/v1/attitude/actuator_cmd'" <<<"$out" || fail "v2's identity refused without the reason: $out"
echo "ok   v2.attitude_b may not publish quad/v1/attitude/actuator_cmd (exit $rc)"
out=$(ctl inject nan --vehicle v1 --identity v1.attitude_b --seconds 1 2>&1) || fail "v1.attitude_b's injection: $out"
grep -qE "injected [0-9]+ nan actuator_cmd samples .* to [1-9]" <<<"$out" || fail "v1.attitude_b's injection reached no reader: $out"
echo "ok   v1.attitude_b's injection reaches v1's plant ($(grep -oE 'injected [0-9]+' <<<"$out"))"
wait_flight_end 25
flight_dir="$run/vehicles/v1" all_alive "(v1)"
"$root/deploy/down.sh" "$run" > "$run/down.txt"
"$bin/quad-report" "$run" --no-plots > "$run/report.txt" || { cat "$run/report.txt"; fail "quad-report on the fleet failed"; }
python3 - "$run" <<'PY' || exit 1
import json, sys
run = sys.argv[1]
def load(p): return json.load(open(f"{run}/{p}"))
v1, v2 = load("vehicles/v1/summary.json"), load("vehicles/v2/summary.json")
def fail(m): print("FAIL:", m); sys.exit(1)
events = lambda s: json.dumps(s.get("events", []))
if "rejected actuator_cmd from 'inject'" not in events(v1): fail(f"v1's plant did not reject v1.attitude_b's injection: {events(v1)[:400]}")
if "rejected" in events(v2): fail(f"v2 saw a rejection: {events(v2)[:400]}")
for name, s in (("v1", v1), ("v2", v2)):
    if s["verdict"] != "ok": fail(f"{name}: verdict {s['verdict']}")
print(f"ok   both vehicles ok (RMSE v1 {v1['tracking']['rmse_m']} m, v2 {v2['tracking']['rmse_m']} m); only v1's plant rejected the injection")
PY
