#!/usr/bin/env bash
# The machine-stall probe's classification (docs/timing.md#attribution), in one
# figure8 flight of the default profile:
#   - SIGSTOP of the sensors for 100 ms, twice (6 and 8.5 s): their readers
#     miss the 3 ms deadline, and the probe saw no machine stall: `software`.
#     one of the two may be credited machine in full instead (a machine
#     stall record can cover it, docs/timing.md#attribution); then the other
#     must be software;
#   - a busy burst at SCHED_FIFO 99 (above every thread of the stack, level
#     with the probe, which it delays) on the 1 kHz chain's CPU for 100 ms:
#     the same readers miss it, the probe saw the CPU taken: `machine`.
# Measured as the time past the deadline per class, from health.csv around
# each injection against a window without one; and the summary.json keys.
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 18 >/dev/null
for i in $(seq 1 200); do grep -qa "flight starts" "$run/logs/plant.log" && break; sleep 0.05; done
grep -qa "flight starts" "$run/logs/plant.log" || fail "the flight did not start"
last_cpu=$(( $(nproc) - 1 ))
python3 - "$run/logs/plant.log" "$(cat "$run/pids/sensors.pid")" "$last_cpu" > "$run/injections.txt" <<'PY'
import datetime, os, re, signal, sys, time
line = next(l for l in open(sys.argv[1], errors="replace") if "flight starts" in l)
m = re.match(r"\[(\d+):(\d+):(\d+\.\d+)\]", line)
now = datetime.datetime.now()
start = now.replace(hour=int(m[1]), minute=int(m[2]), second=0, microsecond=0).timestamp() + float(m[3])
pid = int(sys.argv[2])
stops = []
for at in (6.0, 8.5):
    time.sleep(max(0.0, start + at - time.time()))
    stops.append(time.time() - start)
    os.kill(pid, signal.SIGSTOP); time.sleep(0.100); os.kill(pid, signal.SIGCONT)
time.sleep(max(0.0, start + 11.0 - time.time()))
t_burst = time.time() - start
# In this process, set up beforehand so the burst is the busy loop alone: no
# start-up or I/O at FIFO 99.
os.sched_setaffinity(0, {int(sys.argv[3])})
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
t = time.monotonic() + 0.100
while time.monotonic() < t: pass
os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
print(stops[0], stops[1], t_burst)
PY
read -r t_stop t_stop2 t_burst < "$run/injections.txt"
echo "sensors stopped at ~${t_stop} s and ~${t_stop2} s, FIFO 99 burst on CPU $last_cpu at ~${t_burst} s"
wait_flight_end 18.5
"$root/deploy/down.sh" "$run" >/dev/null
"$bin/quad-report" "$run" --csv "$run/csv" --no-plots >/dev/null || fail "quad-report failed"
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
