#!/usr/bin/env bash
# kill -9 the attitude controller mid-flight: the plant's command deadline
# fires, the failsafe engages (hold, then descent) and is logged; restarting
# the controller resumes control (failsafe back to normal, altitude regained).
source "$(dirname "$0")/lib.sh"
# --restart never: the plant's failsafe alone; the restart below is by hand.
"$root/deploy/up.sh" --profile "$root/deploy/profiles/hover.yaml" --out "$run" --domain "$domain" --duration 30 --restart never
sleep 7
kill -KILL "$(cat "$run/pids/attitude.pid")"
# Restart while the vehicle is still in the air: hold (after 20 ms) and
# descent (after 220 ms) have begun by then; the new process is flying
# ~0.5-1 s later. (The plant's failsafe has no attitude loop: a longer outage
# tumbles the vehicle to the ground, README "Not done yet".)
sleep 0.4
"$root/deploy/restart.sh" attitude "$run"
sleep 6
grep -q "failsafe hold" "$run/logs/plant.log" || fail "plant did not log the failsafe hold"
grep -q "failsafe descent" "$run/logs/plant.log" || fail "plant did not enter the controlled descent"
grep -q "deadline missed on quad/attitude/actuator_cmd" "$run/logs/plant.log" || fail "plant did not log the deadline miss"
grep -q "failsafe normal" "$run/logs/plant.log" || fail "control did not resume after the restart"
"$bin/quadctl" status --domain "$domain" --json > "$run/s.json"
"$root/deploy/down.sh" "$run" >/dev/null
python3 - "$run" <<'PY'
import json, re, sys
run = sys.argv[1]
s = json.load(open(f"{run}/summary.json"))
events = s.get("events", [])
print("events:", events)
assert any("failsafe hold" in e for e in events), "no failsafe event in summary.json"
assert any("failsafe normal" in e for e in events), "no recovery event in summary.json"
# The plant's last status line: back near z = 5 m after the recovery.
z = [float(m.group(1)) for m in re.finditer(r"z (-?[0-9.]+) m, failsafe normal", open(f"{run}/logs/plant.log").read())]
assert z and abs(z[-1] - 5.0) < 0.2, f"altitude after recovery {z[-1] if z else None}"
print("ok: failsafe engaged, logged and recovered; final z %.3f m" % z[-1])
PY
