#!/usr/bin/env bash
# The estimator in the distributed stack (docs/estimation.md): a 5 m hover
# with estimator.kind ekf. quad-sensors publishes the IMU and the motion
# capture, quad-estimator publishes measured_state; the controllers and the
# observer fly on the estimate.
#   - the estimator runs, the sensors publish no measured_state of their own;
#   - the hover holds (0, 0, 5) within 5 cm; summary.json `estimator`: kind
#     ekf, the estimate within 5 mm of the truth (RMSE), poses fused;
#   - the recording holds the motion capture and the estimator's status;
#   - kill -9 of the estimator at ~8 s: its supervisor restarts it, it starts
#     on the first pose and publishes once converged (the plant's failsafe
#     flies meanwhile), no other process dies or restarts, and the vehicle
#     flies on: tilt < 45 deg (the kill matrix's bound) and within 0.5 m of the hover point.
source "$(dirname "$0")/lib.sh"
expect_restarts=1
"$root/deploy/up.sh" "${stack_cpu[@]}" --profile "$root/deploy/profiles/hover.yaml" --out "$run" --domain "$domain" --duration 18 \
    --set estimator.kind=ekf >/dev/null
[ -f "$run/pids/estimator.pid" ] || fail "up.sh started no estimator"
for i in $(seq 1 200); do grep -qa "first actuator command" "$run/logs/plant.log" && break; sleep 0.05; done
grep -qa "first actuator command" "$run/logs/plant.log" || fail "the flight did not start (on the estimate)"
sleep 8
victim=$(cat "$run/pids/estimator.pid")
kill -KILL "$victim"
for i in $(seq 1 300); do
  pid=$(cat "$run/pids/estimator.pid" 2>/dev/null || true)
  [ -n "$pid" ] && [ "$pid" != "$victim" ] && alive "$pid" && break
  sleep 0.01
done
[ "$pid" != "$victim" ] || fail "the estimator was not restarted"
wait_flight_end 18.5
all_alive "after the estimator's restart"
"$root/deploy/down.sh" "$run" >/dev/null
"$bin/quad-report" "$run" --csv "$run/csv" --no-plots >/dev/null || fail "quad-report failed"
python3 - "$run" <<'PY'
import csv, json, math, sys
run = sys.argv[1]
s = json.load(open(f"{run}/summary.json"))
e = s.get("estimator")
assert e and e["kind"] == "ekf", f"summary.json estimator: {e}"
print(f"estimate RMSE position {1e3 * e['rmse']['position_m']:.2f} mm, velocity {1e3 * e['rmse']['velocity_mps']:.1f} mm/s, "
      f"attitude {1e3 * e['rmse']['attitude_rad']:.2f} mrad over {e['samples']} samples; mocap {e['mocap']}")
assert e["samples"] > 5000, f"too few estimates aligned with the truth: {e['samples']}"
assert e["rmse"]["position_m"] < 0.005, e["rmse"]
# The counts are the restarted estimator's (the last status): ~9 s of the
# 18 at 100 Hz. It fuses nearly every pose it received (its input statistics,
# the last in its log: the killed instance printed none), and it received
# them all its life: a pose every 10 ms but in its first 3 s (its start, the
# matching, the statistics' first second), within 10 %.
import re
log = open(f"{run}/logs/estimator.log", errors="replace").read()
received = [int(n) for n in re.findall(r"input quad/sensors/mocap: (\d+) samples", log)]
life = [float(x) for x in re.findall(r"\[supervise\] estimator: exit: exited with code \d+ after ([0-9.]+) s", log)]
assert received and life, f"the restarted estimator's statistics or lifetime not in its log: {received}, {life}"
assert received[-1] > 0.9 * 100 * (life[-1] - 3.0), f"the restarted estimator received too few poses: {received[-1]} in {life[-1]} s"
assert e["mocap"]["fused"] >= 0.9 * received[-1], f"fused {e['mocap']} of {received[-1]} poses received"
rec = s["recorder"]
for topic in ("quad/sensors/mocap", "quad/estimator/status"):
    assert rec.get(topic, {}).get("received", 0) > 100, f"{topic}: {rec.get(topic)}"
ev = [json.loads(l) for l in open(f"{run}/supervisor.jsonl") if l.strip()]
restarts = [x["component"] for x in ev if x["event"] == "restart"]
assert restarts == ["estimator"], f"restarts: {restarts}"
# The sensors published no measured_state (one writer: the estimator, at the
# sensors' rate, silent while it restarts and converges): a second writer
# would double the recorder's count against true_state's.
ms, ts = rec["quad/sensors/measured_state"]["received"], rec["quad/plant/true_state"]["received"]
print(f"measured_state received {ms}, true_state {ts}")
assert 0.5 * ts < ms <= 1.02 * ts, f"measured_state {ms} against true_state {ts}: not the estimator's alone"
# Its log says how it started again.
assert "started in flight" in open(f"{run}/logs/estimator.log", errors="replace").read(), "the restarted estimator did not start on a pose"
converged = [x for x in s.get("events", []) if "estimator converged" in x]
print("restart:", converged)
assert converged, "the restarted estimator never converged (published nothing)"
rows = list(csv.DictReader(open(f"{run}/csv/true_state.csv")))
t = [float(r["sim_time"]) for r in rows]
tilt = [math.degrees(math.acos(max(-1.0, min(1.0, math.cos(float(r["phi"])) * math.cos(float(r["theta"])))))) for r in rows]
after = [i for i, x in enumerate(t) if x > 6.5]
dist = max(math.dist((float(rows[i]["x"]), float(rows[i]["y"]), float(rows[i]["z"])), (0, 0, 5)) for i in after)
print(f"after the kill: tilt max {max(tilt[i] for i in after):.1f} deg, farthest {dist:.3f} m from the hover point")
assert max(tilt[i] for i in after) < 45.0, "tilted over"  # the kill matrix's bound (issue 12)
assert dist < 0.5, f"left the hover point by {dist:.2f} m"
m = s["tracking"]["rmse_m"]
assert max(m.values()) < 0.05, f"hover RMSE {m}"
PY
echo "ok: hover on the estimate; the estimator restarted in flight"
