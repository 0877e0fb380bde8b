#!/usr/bin/env bash
# The separation failsafe in flight (quad-fleet, docs/fleet.md#separation-failsafe):
# v1 takes off from v2's place and v2 from v1's, so their take-off paths cross.
#   - quadsim flies the same fleet with the failsafe only reporting: the two pass within 0.5 m;
#   - distributed, quad-fleet sees them come under fleet.min_separation_m
#     (5 m) and holds both trajectories (each vehicle's events: the hold
#     accepted), and the recorded minimum separation stays above 4 m;
#   - quadctl trajectory mission resumes v1 by hand while the pair is still
#     under the bound: quad-fleet sees v1 back on its mission and holds it
#     again; the pair stays apart;
#   - quad-fleet without a fleet in its profile exits 2.
source "$(dirname "$0")/lib.sh"
# 6 m apart, a bound of 5 m: v1 comes under it on its own within its first
# 2 s, whenever v2's stack starts (v2 stands at its start point till then).
crossing=(--set "fleet.vehicles=[{name: v1, start_m: [6, 0], offset_m: [0, 0]}, {name: v2, start_m: [0, 0], offset_m: [6, 0]}]"
          --set fleet.min_separation_m=5)
rc=0; "$bin/quad-fleet" --domain "$domain" > "$run/nofleet.txt" 2>&1 || rc=$?
[ "$rc" = 2 ] && grep -q "no fleet" "$run/nofleet.txt" || fail "quad-fleet without a fleet: exit $rc ($(cat "$run/nofleet.txt"))"
echo "ok   quad-fleet without a fleet exits 2: $(head -1 "$run/nofleet.txt")"
"$bin/quadsim" --scenario hover --duration 12 "${crossing[@]}" --set fleet.separation_action=report --out "$run/sim" > "$run/sim.txt" ||
  { rc=$?; [ "$rc" = 1 ] || { cat "$run/sim.txt"; fail "quadsim: exit $rc"; }; }
sim_min=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['fleet']['min_separation_m'])" "$run/sim/summary.json")
python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < 0.5 else 1)" "$sim_min" ||
  fail "quadsim: the crossing fleet's minimum separation is $sim_min m, expected under 0.5 m (the paths cross)"
echo "ok   quadsim, the failsafe reporting only: the take-off paths pass $sim_min m apart"
"$root/deploy/up.sh" --scenario hover --duration 16 --out "$run" --domain "$domain" --restart never "${crossing[@]}" \
  --set vehicle.deployment=process --set "scenario.window_s=[6,16]" > "$run/up.txt"
flight_dir="$run/vehicles/v2"
for i in $(seq 1 100); do grep -q "v2: trajectory holding" "$run/logs/fleet.log" && break; sleep 0.1; done
grep -q "v1: trajectory holding" "$run/logs/fleet.log" || { cat "$run/logs/fleet.log"; fail "quad-fleet held no vehicle within 10 s"; }
sleep 2
"$bin/quadctl" trajectory mission --vehicle v1 --domain "$domain" --qos "$run/qos/fleet.xml" > "$run/resume.txt" 2>&1 ||
  { cat "$run/resume.txt"; fail "quadctl trajectory mission --vehicle v1 failed"; }
grep -q "accepted: mission resumed" "$run/resume.txt" || { cat "$run/resume.txt"; fail "v1's trajectory did not resume: $(cat "$run/resume.txt")"; }
echo "ok   quadctl trajectory mission --vehicle v1: $(head -1 "$run/resume.txt")"
wait_flight_end 16
all_alive "(v2)"
flight_dir="$run/vehicles/v1" all_alive "(v1)"
"$root/deploy/down.sh" "$run" > "$run/down.txt"
"$bin/quad-report" "$run" --no-plots > "$run/report.txt" || { cat "$run/report.txt"; fail "quad-report on the fleet failed"; }
grep -q "v1: its trajectory flies the mission again (resumed)" "$run/logs/fleet.log" || { cat "$run/logs/fleet.log"; fail "quad-fleet did not see v1 resume"; }
[ "$(grep -c "v1: trajectory holding" "$run/logs/fleet.log")" -ge 2 ] || { cat "$run/logs/fleet.log"; fail "quad-fleet did not hold v1 again"; }
grep -qE "summary: .* separation events, 2 vehicles held" "$run/logs/fleet.log" || { cat "$run/logs/fleet.log"; fail "quad-fleet's summary: $(tail -1 "$run/logs/fleet.log")"; }
echo "ok   quad-fleet: $(grep -m1 "separation: " "$run/logs/fleet.log" | sed 's/^.*\] //'); v1 resumed, held again"
python3 - "$run" <<'PY' || exit 1
import json, sys
run = sys.argv[1]
def load(p): return json.load(open(f"{run}/{p}"))
def fail(m): print("FAIL:", m); sys.exit(1)
fleet = load("summary.json")["fleet"]
for name in ("v1", "v2"):
    events = " | ".join(load(f"vehicles/{name}/summary.json").get("events", []))
    if "holding at" not in events: fail(f"{name}: no hold in its events: {events[:400]}")
if not fleet["separation_events"]: fail(f"no separation event in the fleet's summary: {fleet}")
if fleet["held"] != ["v1", "v2"]: fail(f"the fleet's summary holds {fleet['held']}, expected v1 and v2")
if not fleet["min_separation_m"] > 4.0: fail(f"held, the pair came {fleet['min_separation_m']:.3f} m close (bound 5 m, expected above 4 m)")
print(f"ok   both trajectories held; the pair's minimum separation {fleet['min_separation_m']:.3f} m (bound 5 m)")
PY
