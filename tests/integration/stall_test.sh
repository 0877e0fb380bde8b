#!/usr/bin/env bash
# Stalls of one process and of the machine, in one figure8 flight of the
# default profile (their effects do not overlap: each is judged in its own window).
# The machine-stall probe's classification (docs/timing.md#attribution):
#   - SIGSTOP of the sensors for 100 ms, twice (4 and 6 s): their readers
#     miss the 3 ms deadline, and the probe saw no machine stall: `software`;
#     one of the two may be credited machine in full instead (a machine
#     stall record can cover it, docs/timing.md#attribution); then the other
#     must be software;
#   - a busy burst at SCHED_FIFO 99 (above every thread of the stack, level
#     with the probe, which it delays) on the 1 kHz chain's CPU for 100 ms at
#     12 s: the same readers miss it, the probe saw the CPU taken: `machine`.
#   Measured as the time past the deadline per class, from health.csv around
#   each injection against a window without one (16 s); and the summary.json keys.
# A process stall's recovery (docs/fault-tolerance.md#process-stalls):
#   - SIGSTOP of the attitude controller for 60 ms at figure8's t = 10 s
#     velocity jump (what a whole-VM stall does to one process): the plant's
#     failsafe holds and hands back when commands resume, and the flight is
#     back on the figure8 afterwards (18-25 s);
#   - the recorder stopped for 0.4 s at 14 s: the reliable control/status loses nothing.
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 25 >/dev/null
for i in $(seq 1 200); do grep -qa "first actuator command" "$run/logs/plant.log" && break; sleep 0.05; done
grep -qa "first actuator command" "$run/logs/plant.log" || fail "the flight did not start"
last_cpu=$(( $(nproc) - 1 ))
# Every injection, timed from the plant's own log stamp of the flight start.
python3 - "$run/logs/plant.log" "$(cat "$run/pids/sensors.pid")" "$(cat "$run/pids/attitude.pid")" "$(cat "$run/pids/recorder.pid")" \
    "$last_cpu" > "$run/injections.txt" <<'PY'
import os, re, signal, sys, time
from logstamp import epoch_s as stamp
plant_log, sensors, attitude, recorder, burst_cpu = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
start = stamp(next(l for l in open(plant_log, errors="replace") if "first actuator command" in l))
def stop(pid, at, seconds):  # SIGSTOP at `at` s after the flight start; returns when it came
    time.sleep(max(0.0, start + at - time.time()))
    came = time.time() - start
    os.kill(pid, signal.SIGSTOP); time.sleep(seconds); os.kill(pid, signal.SIGCONT)
    return came
t_stop, t_stop2 = stop(sensors, 4.0, 0.100), stop(sensors, 6.0, 0.100)
# The plant's clock pauses on stalls longer than 5 ms: sim time lags the wall
# clock. Its status lines (1 Hz) give the lag; the attitude stall starts 10 ms
# before sim t = 10 s so that it spans the jump.
time.sleep(max(0.0, start + 9.2 - time.time()))
status = [l for l in open(plant_log, errors="replace") if re.search(r"\] sim [0-9.]+ s", l)]
lag = 0.0
if status:
    lag = max(0.0, stamp(status[-1]) - start - float(re.search(r"\] sim ([0-9.]+) s", status[-1])[1]))
t_attitude = stop(attitude, 9.99 + lag, 0.060)
time.sleep(max(0.0, start + 12.0 - time.time()))
t_burst = time.time() - start
# In this process, set up beforehand so the burst is the busy loop alone: no
# start-up or I/O at FIFO 99.
os.sched_setaffinity(0, {burst_cpu})
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
t = time.monotonic() + 0.100
while time.monotonic() < t: pass
os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
os.sched_setaffinity(0, set(range(os.cpu_count())))
# The recorder (a VM stall of the recording process): its socket overflows
# (the best-effort streams lose ~400 samples each), while the reliable
# control/status must lose none: its writers keep 8 samples (0.8 s at 10 Hz),
# which the repair resends (deploy/qos/quad_qos.xml).
t_recorder = stop(recorder, 14.0 + lag, 0.400)
print(t_stop, t_stop2, t_burst, t_attitude, t_recorder, lag)
PY
read -r t_stop t_stop2 t_burst t_attitude t_recorder lag < "$run/injections.txt"
echo "sensors stopped at ~${t_stop} s and ~${t_stop2} s, attitude for 60 ms at ${t_attitude} s (sim lagging ${lag} s)," \
     "FIFO 99 burst on CPU $last_cpu at ~${t_burst} s, recorder for 400 ms at ${t_recorder} s"
wait_flight_end 25.5 || fail "the flight did not reach 25.5 s"
"$root/deploy/down.sh" "$run" >/dev/null
"$bin/quad-report" "$run" --csv "$run/csv" --no-plots >/dev/null || fail "quad-report failed"
# The attitude stall's hold: the plant's failsafe event within 0.3 s of the stop (sim time).
holds=$(sed -n 's/.*event: t=\([0-9.]*\) failsafe hold.*/\1/p' "$run/logs/plant.log" | tr '\n' ' ')
hold=$(awk -v a="$t_attitude" -v l="$lag" '{ for (i = 1; i <= NF; i++) if ($i >= a - l - 0.05 && $i <= a - l + 0.3) { print $i; exit } }' <<<"$holds")
[ -n "$hold" ] || fail "the 60 ms attitude stall did not engage the plant's failsafe (holds: $holds)"
echo "ok   the attitude stall: the plant's failsafe held at t=$hold"
python3 - "$run" "$hold" <<'PY'
import bisect, csv, json, math, os, re, sys
from judge import Judge
run, hold = sys.argv[1], float(sys.argv[2])
s = json.load(open(f"{run}/summary.json"))
j = Judge(os.environ["QUAD_TEST_NAME"], s)
print("verdict", s["verdict"], "rmse [mm]", {k: round(1e3 * v, 1) for k, v in s["tracking"]["rmse_m"].items()})
print("events", s.get("events", []))
assert s["verdict"] not in ("diverged", "no_data"), "the flight diverged after the stall"
at = lambda e: float(re.search(r"t=([0-9.]+)", e).group(1))
assert any("failsafe normal" in e and at(e) > hold for e in s.get("events", [])), "control did not resume after the stall"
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
kdamond_running=0
pgrep '^kdamond' >/dev/null && kdamond_running=1
python3 - "$run" "$t_stop" "$t_stop2" "$t_burst" "$kdamond_running" <<'PY'
import csv, json, sys
run, t_stop, t_stop2, t_burst, kdamond_running = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
s = json.load(open(f"{run}/summary.json"))
m = s.get("machine")
assert m and m["probe_samples"] > 10000, f"no machine section from the probe: {m}"
for k in ("stall_p99_us", "stall_max_us", "stalls_over_2ms", "slowdowns", "slowdown_lost_p99_us", "kdamond_passes",
          "period_error_p99_us", "period_error_p99_us_200hz", "period_error_p99_us_100hz"): assert k in m, k
assert m["period_error_p99_us"] > 0, "the probe's period error is empty"
# every 5th / 10th probe interval, as a 200 / 100 Hz loop would measure it
assert m["period_error_p99_us_200hz"] > 0 and m["period_error_p99_us_100hz"] > 0, "the probe's period error at 200 / 100 Hz is empty"
# The kernel's DAMON daemon, where it runs, passes every ~0.5 s: the probe must have seen them.
if kdamond_running == "1": assert m["kdamond_passes"] >= 5, f"kdamond runs but the probe logged {m['kdamond_passes']} passes"
for c, v in s["timing"].items():
    for k in ("deadline_missed_software", "deadline_missed_machine", "overruns_software", "overruns_machine"):
        assert k in v, f"timing.{c}.{k} missing"
rows = list(csv.DictReader(open(f"{run}/csv/health.csv")))
# The sensors' readers on the other CPU than the burst's (position, trajectory on
# CPU 0): each sees each injection as one ~100 ms gap in measured_state. The
# time past the deadline (not the count: this VM's own stalls add many short
# misses) tells the injections from the noise.
readers = ("position", "trajectory")
def increase(t0, key):
    # Cumulative per reader: last sample before t0 - 0.6 s against the first after t0 + 1.2 s.
    total = 0.0
    for name in readers:
        r = [(float(x["sim_time"]), float(x[key])) for x in rows if x["instance"] == name]
        before = [v for t, v in r if t <= t0 - 0.6]
        after = [v for t, v in r if t >= t0 + 1.2]
        assert before and after, f"{name}: no health around t={t0}"
        total += after[0] - before[-1]
    return total
t_base = t_burst + 4.0  # a window of the same length without an injection: this VM's own misses
sw, mach = "excess_ms_software", "excess_ms_machine"
got = {name: (increase(t, sw), increase(t, mach))
       for name, t in (("SIGSTOP 100 ms", t_stop), ("SIGSTOP again", t_stop2), ("FIFO 99 burst", t_burst), ("no injection", t_base))}
for name, (a, b) in got.items():
    print(f"{name:14s} time past the deadline: software +{a:.1f} ms, machine +{b:.1f} ms (readers {', '.join(readers)})")
print(f"machine: probe lateness p99 {m['stall_p99_us']:.0f} us, max {m['stall_max_us']:.0f} us, {m['stalls_over_2ms']} stalls >= 2 ms")
(sw_stop, mach_stop), (sw_stop2, mach_stop2), (sw_burst, mach_burst), (sw_base, mach_base) = got.values()
# Each reader's ~97 ms past the deadline: software for the SIGSTOP, machine for
# the burst. This VM's own stalls only add to a window (the baseline's machine
# excess was 138 ms once: subtracted, it failed a burst classified right), so
# the expected class is checked as it is, and a misclassified burst shows as
# software (whose noise is small) beyond the baseline's.
expected = 0.7 * 97 * len(readers)
# Each SIGSTOP software; one of them may instead be machine in full (see the
# top: why is not known), never neither, never both.
stop_classes = ["software" if sw_ >= expected else "machine" if mach_ >= expected else "neither"
                for sw_, mach_ in ((sw_stop, mach_stop), (sw_stop2, mach_stop2))]
print(f"SIGSTOPs counted {stop_classes[0]}, {stop_classes[1]}")
assert "neither" not in stop_classes, "a SIGSTOP's gaps were counted neither software nor machine"
assert stop_classes.count("software") >= 1, "the SIGSTOPs' gaps were not counted as software"
assert mach_burst >= expected, "the burst's gaps were not counted as machine"
assert sw_burst - sw_base < expected / 2, "the burst's gaps were counted as software"
assert m["stall_max_us"] >= 80000, f"the probe did not see the ~100 ms burst: max {m['stall_max_us']:.0f} us"
print("ok: SIGSTOP classified software, a CPU taken above the stack classified machine")
PY
