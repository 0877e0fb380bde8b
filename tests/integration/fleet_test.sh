#!/usr/bin/env bash
# Two vehicles on one domain, secure (deploy/up.sh --secure with a fleet,
# docs/fleet.md, docs/security.md#a-fleet): v1 a process per component, v2 one
# quad-vehicle process with its recorder a process beside it (a secure process
# runs at one priority). Each vehicle's components hold the access table's
# grants under their vehicle's namespace (identities v1.plant, ...; v2.vehicle):
#   - each vehicle's components publish only under quad/<vehicle>/;
#   - quadctl as v1.quadctl reads v1's status; quad-fleet hears each vehicle
#     through its identity NAME.fleet;
#   - an identity of v2 (v2.attitude_b, which may command v2's motors) is
#     refused v1's motors; v1.attitude_b's injection reaches v1's plant,
#     which rejects it, and v2's plant never sees it;
#   - v1's attitude controller killed: v1's plant holds and descends, v2 flies
#     on untouched (verdict ok, no rejection, no failsafe but holds the probe
#     explains by a machine stall);
#   - quad-report on the fleet's folder: summary.json fleet with both vehicles,
#     their separation about the grid's spacing and no separation event;
#   - bad fleets exit 2 naming the fault before anything starts, and so does
#     a secure quad-vehicle asked for its recorder beside it.
source "$(dirname "$0")/lib.sh"
bad_fleet() {  # up.sh ARGS... must exit 2 with a message naming the fleet, starting nothing
  local out rc=0
  out=$("$root/deploy/up.sh" --out "$run/bad" --domain "$domain" "$@" 2>&1) || rc=$?
  [ "$rc" = 2 ] || fail "up.sh $*: exit $rc, expected 2 ($out)"
  grep -qE "vehicles|fleet" <<<"$out" || fail "up.sh $*: no clear message: $out"
  [ -d "$run/bad/pids" ] && fail "up.sh $* left a stack behind"
  return 0
}
bad_fleet --vehicles 0
bad_fleet --vehicles x
bad_fleet --set "fleet.vehicles=[{name: a}, {name: a, offset_m: [3, 0]}]"
bad_fleet --set "fleet.vehicles=[{name: a}, {name: b, start_m: [0.3, 0], offset_m: [3, 0]}]"
echo "ok   bad fleets (a count of 0, not a number, two vehicles of one name, start points 0.3 m apart) exit 2 with the reason"
rc=0; out=$("$bin/quad-vehicle" --set runtime.security.enabled=true --set "runtime.security.dir=$run" --record "$run/badrec" 2>&1) || rc=$?
{ [ "$rc" = 2 ] && grep -q "one priority" <<<"$out"; } || fail "quad-vehicle --record under DDS-Security: exit $rc, expected 2 with the reason: $out"
echo "ok   quad-vehicle refuses its recorder beside it under DDS-Security (exit 2)"
"$root/deploy/up.sh" --set "fleet.vehicles=[{name: v1}, {name: v2, offset_m: [3, 0], deployment: process}]" --scenario hover --duration 60 \
  --out "$run" --domain "$domain" --restart never --secure --security-dir "$run/sec" --set "scenario.window_s=[6,60]" > "$run/up.txt"
[ "$(cat "$run/fleet" | tr '\n' ' ')" = "v1 v2 " ] || fail "fleet list: $(cat "$run/fleet")"
[ "$(cd "$run/vehicles/v2/pids" && ls | tr '\n' ' ')" = "recorder.pid vehicle.pid " ] || fail "v2's processes: $(ls "$run/vehicles/v2/pids")"
for v in v1 v2; do for c in plant attitude quadctl attitude_b vehicle; do
  [ -s "$run/sec/$v.$c/cert.pem" ] || fail "no identity $v.$c in $run/sec"
done; done
echo "ok   a secure fleet: identities made per vehicle ($(ls -d "$run"/sec/v1.* | wc -l) for v1)"
flight_dir="$run/vehicles/v2"
# Secure discovery: the handshakes of every pair of participants, quadctl's own below too, take seconds;
# the 60 s duration only bounds them on a slow machine (the flight is stopped below).
for (( i = 0; i < 60; i++ )); do
  grep -qs "v1: heard" "$run/logs/fleet.log" && grep -qs "v2: heard" "$run/logs/fleet.log" && break
  pause 0.5
done
ctl() { "$bin/quadctl" "$@" --domain "$domain" --qos "$run/qos/fleet.xml" --security-dir "$run/sec"; }
out=$(ctl status --vehicle v1 --seconds 6 2>&1) || fail "quadctl status --vehicle v1 as v1.quadctl: $out"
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
out=$(ctl inject nan --vehicle v1 --identity v1.attitude_b --seconds 1 --readers 3 2>&1) || fail "v1.attitude_b's injection (to its plant, observer and recorder): $out"
grep -qE "injected [0-9]+ nan actuator_cmd samples .* to [1-9]" <<<"$out" || fail "v1.attitude_b's injection reached no reader: $out"
echo "ok   v1.attitude_b's injection reaches v1's plant, observer and recorder ($(grep -oE "injected [0-9]+.*readers" <<<"$out"))"
sleep 1
kill -9 "$(cat "$run/vehicles/v1/pids/attitude.pid")"
echo "ok   killed v1's attitude controller"
sleep 2  # v1's hold and descent
wait_flight_end 15 || fail "v2's flight did not reach sim 15 s within 60 s"
all_alive "(v2, while v1 lost its attitude controller)"
"$root/deploy/down.sh" "$run" > "$run/down.txt"
"$bin/quad-report" "$run" --no-plots > "$run/report.txt" || { cat "$run/report.txt"; fail "quad-report on the fleet failed"; }
python3 - "$run" <<'PY' || exit 1
import json, sys
run = sys.argv[1]
def load(p): return json.load(open(f"{run}/{p}"))
v1, v2, fleet = load("vehicles/v1/summary.json"), load("vehicles/v2/summary.json"), load("summary.json")
def fail(m): print("FAIL:", m); sys.exit(1)
def text(s): return json.dumps(s.get("events", []))
# The namespace: every topic a vehicle's recorder counted is under its name.
for name, s in (("v1", v1), ("v2", v2)):
    names = list(s.get("latency_us", {}).keys())  # as the readers name their topics
    if not names: fail(f"{name}: no topic figures in its summary")
    stray = [t for t in names if t.startswith("quad/") and not t.startswith(f"quad/{name}/")]
    if stray: fail(f"{name}: topics outside its namespace: {stray}")
print("ok   each vehicle's topics under quad/<vehicle>/ only")
if "rejected actuator_cmd from 'inject'" not in text(v1): fail(f"v1's plant did not reject v1.attitude_b's injection: {text(v1)[:400]}")
if "failsafe" not in text(v1): fail(f"v1's plant shows no failsafe after its attitude controller died: {text(v1)[:400]}")
print("ok   v1: the injection rejected by its plant, its failsafe after the kill")
# A hold the machine explains (the probe saw the stall) is the VM's, not v1's; any other failsafe entry or a rejection is a cross-talk.
own = [e for e in v2.get("events", []) if "rejected" in e or ("failsafe" in e and "machine stall" not in e and "failsafe normal" not in e)]
if own: fail(f"v2 was touched: {own[:5]}")
if v2["verdict"] != "ok": fail(f"v2's verdict {v2['verdict']}")
print(f"ok   v2 untouched: no rejection, no failsafe but machine-stall holds, verdict ok (position RMSE x/y/z {v2['tracking']['rmse_m']['x']:.4f}/{v2['tracking']['rmse_m']['y']:.4f}/{v2['tracking']['rmse_m']['z']:.4f} m)")
f = fleet["fleet"]
if f["vehicles"] != 2 or [v["name"] for v in fleet["vehicles"]] != ["v1", "v2"]: fail(f"fleet summary: {fleet}")
if f["min_separation_m"] is None or f["samples"] < 500: fail(f"fleet: {f}")
# v1 descends after the kill: the two stay about the grid's 3 m apart horizontally, more in all.
if not 2.5 < f["min_separation_m"] < 3.5: fail(f"min separation {f['min_separation_m']} m, expected about 3 m")
if f["separation_events"]: fail(f"separation events: {f['separation_events']}")
print(f"ok   fleet summary: 2 vehicles, min separation {f['min_separation_m']:.3f} m over {f['samples']} samples, no separation event")
PY
