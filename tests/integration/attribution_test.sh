#!/usr/bin/env bash
# The machine-stall probe's classification (README "Attribution"), in one
# figure8 flight of the default profile:
#   - SIGSTOP of the sensors for 40 ms: their readers miss the 3 ms deadline,
#     and the probe saw no machine stall: `software`;
#   - a busy burst at SCHED_FIFO 99 (above every thread of the stack, level
#     with the probe, which it delays) on the 1 kHz chain's CPU for ~40 ms:
#     the same readers miss it, the probe saw the CPU taken: `machine`.
# Counted from health.csv (the cumulative software/machine split per
# component) around each injection, and the summary.json keys.
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 20 >/dev/null
for i in $(seq 1 200); do grep -qa "flight starts" "$run/logs/plant.log" && break; sleep 0.05; done
grep -qa "flight starts" "$run/logs/plant.log" || fail "the flight did not start"
last_cpu=$(( $(nproc) - 1 ))
python3 - "$run/logs/plant.log" "$(cat "$run/pids/sensors.pid")" "$last_cpu" > "$run/injections.txt" <<'PY'
import datetime, os, re, signal, sys, time
line = next(l for l in open(sys.argv[1], errors="replace") if "flight starts" in l)
m = re.match(r"\[(\d+):(\d+):(\d+\.\d+)\]", line)
now = datetime.datetime.now()
start = now.replace(hour=int(m[1]), minute=int(m[2]), second=0, microsecond=0).timestamp() + float(m[3])
time.sleep(max(0.0, start + 6.0 - time.time()))
pid = int(sys.argv[2])
t_stop = time.time() - start
os.kill(pid, signal.SIGSTOP); time.sleep(0.040); os.kill(pid, signal.SIGCONT)
time.sleep(max(0.0, start + 11.0 - time.time()))
t_burst = time.time() - start
# In this process, set up beforehand so the burst is the busy loop alone: no
# start-up or I/O at FIFO 99.
os.sched_setaffinity(0, {int(sys.argv[3])})
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
t = time.monotonic() + 0.040
while time.monotonic() < t: pass
os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
print(t_stop, t_burst)
PY
read -r t_stop t_burst < "$run/injections.txt"
echo "sensors stopped at ~${t_stop} s, FIFO 99 burst on CPU $last_cpu at ~${t_burst} s"
wait_flight_end 20.5
"$root/deploy/down.sh" "$run" >/dev/null
"$bin/quad-report" "$run" --csv "$run/csv" --no-plots >/dev/null || fail "quad-report failed"
python3 - "$run" "$t_stop" "$t_burst" <<'PY'
import csv, json, sys
run, t_stop, t_burst = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
s = json.load(open(f"{run}/summary.json"))
m = s.get("machine")
assert m and m["probe_samples"] > 10000, f"no machine section from the probe: {m}"
for k in ("stall_p99_us", "stall_max_us", "stalls_over_2ms"): assert k in m, k
for c, v in s["timing"].items():
    for k in ("deadline_missed_software", "deadline_missed_machine", "overruns_software", "overruns_machine"):
        assert k in v, f"timing.{c}.{k} missing"
rows = list(csv.DictReader(open(f"{run}/csv/health.csv")))
readers = ("observer", "attitude", "position", "trajectory")  # the sensors' readers
def increase(t0, key):
    # Cumulative count per reader: last sample before t0 - 0.6 s against the first after t0 + 1.2 s.
    total = 0
    for name in readers:
        r = [(float(x["sim_time"]), int(x[key])) for x in rows if x["instance"] == name]
        before = [v for t, v in r if t <= t0 - 0.6]
        after = [v for t, v in r if t >= t0 + 1.2]
        assert before and after, f"{name}: no health around t={t0}"
        total += after[0] - before[-1]
    return total
sw_stop, mach_stop = increase(t_stop, "deadline_missed_software"), increase(t_stop, "deadline_missed_machine")
sw_burst, mach_burst = increase(t_burst, "deadline_missed_software"), increase(t_burst, "deadline_missed_machine")
print(f"SIGSTOP 40 ms:     software +{sw_stop}, machine +{mach_stop} (over {len(readers)} readers)")
print(f"FIFO 99 burst:     software +{sw_burst}, machine +{mach_burst}")
print(f"machine: probe lateness p99 {m['stall_p99_us']:.0f} us, max {m['stall_max_us']:.0f} us, {m['stalls_over_2ms']} stalls >= 2 ms")
# Each reader of the stopped sensors sees one 40 ms gap: software. (Machine
# misses in the same window are this VM's own stalls, real ones: not asserted.)
assert sw_stop >= 3, "the SIGSTOP's misses were not counted as software"
# The burst's gaps are machine; software misses there would be misclassified ones.
assert mach_burst >= 3, "the burst's misses were not counted as machine"
assert sw_burst < mach_burst / 2, "the burst's misses were counted as software"
assert m["stall_max_us"] >= 30000, f"the probe did not see the ~40 ms burst: max {m['stall_max_us']:.0f} us"
print("ok: SIGSTOP classified software, a CPU taken above the stack classified machine")
PY
