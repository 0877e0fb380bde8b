#!/usr/bin/env bash
# A 5 m hover across all processes:
#   - steady flight (the window 8-16 s): every process up, (0,0,5) held within
#     a few cm, rates within 1 % of nominal, no deadline misses at the plant
#     and the attitude controller that no machine stall explains
#     (machine-judged), the profile's placement and thread priorities, the
#     probe on every CPU, the send-timeout shim in every node.
# A killed component's failsafe and landing are the kill matrix's, its
# restart supervise_test's.
source "$(dirname "$0")/lib.sh"
# The profile's placement (docs/realtime.md#placement): the rates must not
# suffer from it. --restart never: any restart would be a crash.
"$root/deploy/up.sh" --profile "$root/deploy/profiles/hover.yaml" --out "$run" --domain "$domain" --duration 30 \
    --set "scenario.window_s=[8,16]" --restart never
# quadctl is a new participant each time (with a long lease: its exit never
# meets a lease check, deploy/qos/quad_qos.xml); 5 s windows leave room for its
# discovery; both end before the kill.
sleep 5
"$bin/quadctl" status --domain "$domain" --json --seconds 5 > "$run/s1.json"
sleep 1
"$bin/quadctl" status --domain "$domain" --json --seconds 5 > "$run/s2.json"
all_alive
# The profile's placement: the 1 kHz chain on the last CPU, the position
# controller, trajectory and recorder on CPU 0; every thread of each process,
# the DDS library's included, is allowed on its CPU only.
last_cpu=$(( $(nproc) - 1 ))
for f in "$run"/pids/*.pid; do
  name=$(basename "$f" .pid)
  [ "$name" = probe ] && continue  # places its own threads, below
  case "$name" in position*|trajectory|recorder) want=0 ;; *) want=$last_cpu ;; esac
  allowed=$(cat /proc/"$(cat "$f")"/task/*/status 2>/dev/null | awk '/Cpus_allowed_list/ {print $2}' | sort -u | tr '\n' ' ')
  [ "$allowed" = "$want " ] || fail "$name: threads allowed on CPUs '$allowed', expected '$want'"
done
echo "ok   every thread on its placement's CPU (chain on $last_cpu, the rest on 0)"
# Thread roles: the loop FIFO 80 (recorder 40), the DDS library's threads
# FIFO 70 (recorder 30), housekeeping FIFO 5; nothing SCHED_OTHER.
for f in "$run"/pids/*.pid; do
  name=$(basename "$f" .pid)
  prios=$(ps -L -o cls=,rtprio= -p "$(cat "$f")" | awk '{print $1 $2}' | sort -u | tr '\n' ' ')
  case "$name" in recorder) want="FF30 FF40 FF5 " ;; probe) want="FF5 FF99 TS- " ;; *) want="FF5 FF70 FF80 " ;; esac
  [ "$prios" = "$want" ] || fail "$name: thread policies '$prios', expected '$want'"
done
echo "ok   thread roles: loop, DDS and housekeeping priorities"
# The machine-stall probe: a FIFO 99 thread pinned to each CPU (its main thread sleeps at 99 too).
probe_cpus=$(python3 - "$(cat "$run/pids/probe.pid")" <<'PY'
import glob, os, sys
cpus = set()
for t in glob.glob(f"/proc/{sys.argv[1]}/task/*"):
    tid = int(os.path.basename(t))
    allowed = os.sched_getaffinity(tid)
    if os.sched_getscheduler(tid) == os.SCHED_FIFO and os.sched_getparam(tid).sched_priority == 99 and len(allowed) == 1:
        cpus |= allowed
print(" ".join(str(c) for c in sorted(cpus)))
PY
)
[ "$probe_cpus" = "$(seq -s ' ' 0 "$last_cpu")" ] || fail "probe: FIFO 99 threads pinned to CPUs '$probe_cpus', expected every CPU"
echo "ok   probe: a FIFO 99 thread on each CPU ($probe_cpus)"
all_alive
"$root/deploy/down.sh" "$run" >/dev/null
# Every node's exit summary: the redundant send timeouts Fast DDS asks for
# before each datagram were answered in user space (send_timeout_shim.hpp),
# i.e. the library's calls reach the shim in the real executables.
for name in plant sensors observer attitude position trajectory recorder probe; do
  refused=$(sed -n 's/.*send timeouts refused without a kernel entry: \([0-9]*\).*/\1/p' "$run/logs/$name.log" | tail -1)
  [ -n "$refused" ] && [ "$refused" -gt 100 ] || fail "$name: send timeouts refused '${refused}', expected more than 100 (the shim not in place?)"
done
echo "ok   every node answered Fast DDS's refused send timeouts without a kernel entry"
python3 - "$run" <<'PY'
import json, os, sys
from judge import Judge
run = sys.argv[1]
s1 = {c["instance"]: c for c in json.load(open(f"{run}/s1.json"))["components"]}
s2 = {c["instance"]: c for c in json.load(open(f"{run}/s2.json"))["components"]}
s = json.load(open(f"{run}/summary.json"))
j = Judge(os.environ["QUAD_TEST_NAME"], s)
nominal = {"plant": 1000, "sensors": 1000, "observer": 1000, "attitude": 1000, "position": 200, "trajectory": 100}
# A machine stall stops every loop for its length, and the rate is over the
# loop's whole run: a rate short of 1 % by fewer ticks than the probe's
# longest stall holds is the machine's (the run at least its sim time).
stall_s = (s.get("machine", {}).get("stall_max_us", 0) or 0) * 1e-6
for name, hz in nominal.items():
    j.check(name in s2, f"{name} reports health")
    if name not in s2: continue
    rate = s2[name]["rate_hz"]
    short_ticks = (0.99 * hz - rate) * max(s2[name].get("sim_time", 0.0), 1.0)
    explains = (f"the probe's longest stall, {stall_s * 1e3:.0f} ms, holds {stall_s * hz:.0f} ticks: "
                f"more than the {short_ticks:.1f} short" if 0 < short_ticks <= stall_s * hz else None)
    j.timing(abs(rate - hz) <= 0.01 * hz, f"{name} rate {rate:.2f} Hz within 1% of {hz}", stall_explains=explains)
span_s = s2["plant"]["sim_time"] - s1["plant"]["sim_time"]
for name, inputs in (("plant", 1), ("attitude", 3)):
    # Our gap check's misses that no machine stall explains (docs/timing.md):
    # at most 0.5 % of the inputs' samples.
    gap = lambda s: s[name]["deadline_missed_gap"] - s[name]["deadline_missed_gap_machine"]
    d = gap(s2) - gap(s1)
    dds = s2[name]["deadline_missed"] - s1[name]["deadline_missed"]
    machine = (s2[name]["deadline_missed_gap_machine"] - s1[name]["deadline_missed_gap_machine"])
    j.timing(d <= 0.005 * 1000 * span_s * inputs,
             f"{name}: {d} software deadline misses in {span_s:.1f} s of steady flight ({machine} machine; deadline_missed {dds})", main=True)
r = s["tracking"]["rmse_m"]; mx = s["tracking"]["max_m"]
# The machine's stalls chatter the 1 kHz attitude loop (limit_cycle) while position stays within 2 cm.
j.timing(s["verdict"] == "ok", f"verdict {s['verdict']}")
j.check(max(r.values()) < 0.02, f"position RMSE {r} < 2 cm")
j.check(max(mx.values()) < 0.05, f"max position error {mx} < 5 cm")
j.check(s["mode"] == "distributed", "mode distributed")
lost = s["recorder"]["quad/plant/true_state"]["lost"]; rec = s["recorder"]["quad/plant/true_state"]["received"]
j.check(rec > 10000 and lost <= 0.01 * rec, f"recorder: true_state received {rec}, lost {lost}")
# control/status: reliable, two writers on one keyless topic (keep-last 1: a
# recorder stall longer than two samples' interval loses one).
st = s["recorder"]["quad/control/status"]
j.check(st["received"] > 100, f"recorder: control/status received {st['received']}")
j.timing(st["lost"] == 0, f"recorder: control/status lost {st['lost']}")
# The plant's last status line at z = 5 m.
import re
z = [float(m.group(1)) for m in re.finditer(r"z (-?[0-9.]+) m, failsafe normal", open(f"{run}/logs/plant.log").read())]
j.check(bool(z) and abs(z[-1] - 5.0) < 0.2, f"altitude at the end {z[-1] if z else None} m (5 +- 0.2)")
j.finish()
PY
