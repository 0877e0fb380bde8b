#!/usr/bin/env bash
# Two vehicles on one domain (deploy/up.sh --vehicles 2, docs/fleet.md):
#   - each vehicle's components publish only under quad/<vehicle>/;
#   - a writer on v1's commands (quadctl --vehicle v1 inject nan) reaches v1's
#     plant, which rejects it, and v2's plant never sees it;
#   - v1's attitude controller killed: v1's plant holds and descends, v2 flies
#     on untouched (verdict ok, no rejection, no failsafe but holds the probe
#     explains by a machine stall);
#   - quad-report on the fleet's folder: summary.json fleet with both vehicles,
#     their separation about the grid's spacing and no separation event;
#   - bad fleets exit 2 naming the fault before anything starts.
source "$(dirname "$0")/lib.sh"
expect_restarts=0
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
"$root/deploy/up.sh" --vehicles 2 --scenario hover --duration 16 --out "$run" --domain "$domain" --restart never \
  --set "scenario.window_s=[6,16]" > "$run/up.txt"
[ "$(cat "$run/fleet" | tr '\n' ' ')" = "v1 v2 " ] || fail "fleet list: $(cat "$run/fleet")"
flight_dir="$run/vehicles/v2"
sleep 7
"$bin/quadctl" inject nan --vehicle v1 --domain "$domain" --qos "$run/qos/fleet.xml" --seconds 1 > "$run/inject.txt" 2>&1 ||
  { cat "$run/inject.txt"; fail "quadctl --vehicle v1 inject nan failed"; }
grep -qE "injected [0-9]+ nan actuator_cmd samples .* to [1-9]" "$run/inject.txt" || { cat "$run/inject.txt"; fail "the injection reached no reader of v1"; }
sleep 1
kill -9 "$(cat "$run/vehicles/v1/pids/attitude.pid")"
echo "ok   injected into v1's commands ($(grep -oE 'injected [0-9]+' "$run/inject.txt")), then killed v1's attitude controller"
wait_flight_end 16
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
if "rejected actuator_cmd from 'inject'" not in text(v1): fail(f"v1's plant did not reject the injection: {text(v1)[:400]}")
if "failsafe" not in text(v1): fail(f"v1's plant shows no failsafe after its attitude controller died: {text(v1)[:400]}")
print("ok   v1: the injection rejected by its plant, its failsafe after the kill")
# A hold the machine explains (the probe saw the stall) is the VM's, not v1's; any other failsafe entry or a rejection is a cross-talk.
own = [e for e in v2.get("events", []) if "rejected" in e or ("failsafe" in e and "machine stall" not in e and "failsafe normal" not in e)]
if own: fail(f"v2 was touched: {own[:5]}")
if v2["verdict"] != "ok": fail(f"v2's verdict {v2['verdict']}")
print(f"ok   v2 untouched: no rejection, no failsafe but machine-stall holds, verdict ok (position RMSE {v2['tracking']['rmse_m']} m)")
f = fleet["fleet"]
if f["vehicles"] != 2 or [v["name"] for v in fleet["vehicles"]] != ["v1", "v2"]: fail(f"fleet summary: {fleet}")
if f["min_separation_m"] is None or f["samples"] < 500: fail(f"fleet: {f}")
# v1 descends after the kill: the two stay about the grid's 3 m apart horizontally, more in all.
if not 2.5 < f["min_separation_m"] < 3.5: fail(f"min separation {f['min_separation_m']} m, expected about 3 m")
if f["separation_events"]: fail(f"separation events: {f['separation_events']}")
print(f"ok   fleet summary: 2 vehicles, min separation {f['min_separation_m']:.3f} m over {f['samples']} samples, no separation event")
PY
