#!/usr/bin/env bash
# SIGSTOP the attitude controller for 60 ms at figure8's t = 10 s velocity jump
# (what a whole-VM stall does to one process): the plant's failsafe holds and
# hands back when commands resume, and the flight is back on the figure8
# afterwards (the command filter, docs/fault-tolerance.md#process-stalls). Then
# the recorder stops for 0.4 s: the reliable control/status loses nothing.
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 25
for i in $(seq 1 200); do grep -qa "flight starts" "$run/logs/plant.log" && break; sleep 0.05; done
grep -qa "flight starts" "$run/logs/plant.log" || fail "the flight did not start"
# The stall, timed from the plant's own log stamp of the flight start (its clock is sim time).
python3 - "$run/logs/plant.log" "$(cat "$run/pids/attitude.pid")" "$(cat "$run/pids/recorder.pid")" <<'PY'
import datetime, os, re, signal, sys, time
line = next(l for l in open(sys.argv[1], errors="replace") if "flight starts" in l)
hms = re.match(r"\[(\d+):(\d+):(\d+\.\d+)\]", line)
now = datetime.datetime.now()
start = now.replace(hour=int(hms[1]), minute=int(hms[2]), second=0, microsecond=0).timestamp() + float(hms[3])

def stamp(l):
    m = re.match(r"\[(\d+):(\d+):(\d+\.\d+)\]", l)
    return now.replace(hour=int(m[1]), minute=int(m[2]), second=0, microsecond=0).timestamp() + float(m[3])
# The plant's clock pauses on stalls longer than 5 ms: sim time lags the wall
# clock. Its status lines (1 Hz) give the lag; the stall starts 10 ms before
# sim t = 10 s so that it spans the jump.
time.sleep(max(0.0, start + 9.2 - time.time()))
status = [l for l in open(sys.argv[1], errors="replace") if re.search(r"\] sim [0-9.]+ s", l)]
lag = 0.0
if status:
    lag = max(0.0, stamp(status[-1]) - start - float(re.search(r"\] sim ([0-9.]+) s", status[-1])[1]))
time.sleep(max(0.0, start + 9.99 + lag - time.time()))
pid = int(sys.argv[2])
os.kill(pid, signal.SIGSTOP); time.sleep(0.060); os.kill(pid, signal.SIGCONT)
print(f"attitude stopped for 60 ms at {time.time() - start - 0.06:.3f} s after the flight start (sim lagging {1e3 * lag:.0f} ms)")
# Then the recorder, 0.4 s (a VM stall of the recording process): its socket
# overflows (the best-effort streams lose ~400 samples each), while the
# reliable control/status must lose none: its writers keep 8 samples
# (0.8 s at 10 Hz), which the repair resends (deploy/qos/quad_qos.xml).
time.sleep(max(0.0, start + 14.0 + lag - time.time()))
recorder = int(sys.argv[3])
os.kill(recorder, signal.SIGSTOP); time.sleep(0.400); os.kill(recorder, signal.SIGCONT)
print(f"recorder stopped for 400 ms at {time.time() - start - 0.4:.3f} s after the flight start")
PY
for i in $(seq 1 40); do
  sleep 1
  all_alive
  sim=$(grep -a "sim " "$run/logs/recorder.log" | tail -n 1 | sed -n 's/.*sim *\([0-9.]*\) s.*/\1/p')
  awk -v s="${sim:-0}" 'BEGIN { exit !(s >= 25.5) }' && break
done
"$root/deploy/down.sh" "$run" >/dev/null
grep -qa "failsafe hold" "$run/logs/plant.log" || fail "the 60 ms stall did not engage the plant's failsafe"
"$bin/quad-report" "$run" --csv "$run/csv" --no-plots >/dev/null || fail "quad-report failed"
python3 - "$run" <<'PY'
import bisect, csv, json, math, os, sys
from judge import Judge
run = sys.argv[1]
s = json.load(open(f"{run}/summary.json"))
j = Judge(os.environ["QUAD_TEST_NAME"], s)
print("verdict", s["verdict"], "rmse [mm]", {k: round(1e3 * v, 1) for k, v in s["tracking"]["rmse_m"].items()})
print("events", s.get("events", []))
assert s["verdict"] not in ("diverged", "no_data"), "the flight diverged after the stall"
assert any("failsafe normal" in e for e in s.get("events", [])), "control did not resume after the stall"
truth = [(float(r["sim_time"]), float(r["x"]), float(r["y"]), float(r["z"])) for r in csv.DictReader(open(f"{run}/csv/true_state.csv"))]
times = [t[0] for t in truth]
err2, n = 0.0, 0
for r in csv.DictReader(open(f"{run}/csv/reference.csv")):
    t = float(r["sim_time"])
    if not 18.0 <= t <= 25.0: continue
    i = min(bisect.bisect_left(times, t), len(times) - 1)
    _, x, y, z = truth[i]
    err2 += (x - float(r["x"])) ** 2 + (y - float(r["y"])) ** 2 + (z - float(r["z"])) ** 2; n += 1
assert n > 500, f"only {n} reference samples in 18-25 s"
rms = math.sqrt(err2 / n)
print(f"position error RMS over 18-25 s: {1e3 * rms:.1f} mm ({n} samples)")
assert rms < 0.03, f"not back on the figure8: {1e3 * rms:.1f} mm RMS over 18-25 s"
print("ok: the failsafe held through the stall, control resumed, the flight recovered")
rec = s["recorder"]
st, ts = rec["quad/control/status"], rec["quad/plant/true_state"]
print(f"recorder stall: true_state lost {ts['lost']} (best effort), control/status received {st['received']}, lost {st['lost']}")
j.check(st["received"] > 100, f"recorder: control/status received {st['received']}")
if ts["lost"] < 100:  # nothing overflowed: nothing for the repair to do
    j.waive("control/status repair across a 0.4 s recorder stall",
                    f"the recorder's socket held the stall: true_state lost only {ts['lost']}")
else:
    j.check(st["lost"] == 0, f"control/status lost {st['lost']} samples across a 0.4 s recorder stall (repaired)")
j.finish()
PY
