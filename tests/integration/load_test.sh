#!/usr/bin/env bash
# figure8 (18 s, through the t = 10 s velocity jump) with the profile's default scheduling while a busy loop
# (SCHED_OTHER, as any other job on the machine) runs on every CPU for the
# whole flight: the stack's threads are all SCHED_FIFO (docs/realtime.md#scheduling),
# so the load must not cost the vehicle. Generous bounds (a test, not a
# benchmark): verdict ok (limit_cycle waived when setpoints came late across
# CPUs: docs/limitations.md), penalty against quadsim < 3, fewer than 8 failsafe
# entries, every control-path topic's one-way p99 < 5 ms within a CPU. With root, ksoftirqd
# of every CPU at FIFO (runtime.softirq_priority) through the flight, and back
# to its policy after down.sh.
source "$(dirname "$0")/lib.sh"
hogs=()
stop_hogs() { local rc=$?; for h in "${hogs[@]}"; do kill "$h" 2>/dev/null; done; ( exit $rc ); keep_on_failure; }
trap stop_hogs EXIT
for cpu in $(seq 0 $(( $(nproc) - 1 ))); do
  taskset -c "$cpu" bash -c 'while :; do :; done' &
  hogs+=($!)
done
softirq_policies() { local c; for c in $(seq 0 $(( $(nproc --all) - 1 ))); do "$root/deploy/softirq.sh" status | awk -v k="ksoftirqd/$c" '$1 == k {printf "%s/%s ", $4, $5}'; done; }
softirq_before=$(softirq_policies)
# The window from 11 s: the t = 10 s jump's saturation is no limit cycle.
window=(--set "scenario.window_s=[11,18]")
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 18 "${window[@]}"
if [ "$(id -u)" = 0 ]; then
  expected=$(for c in $(seq 0 $(( $(nproc --all) - 1 ))); do printf 'FF/70 '; done)
  [ "$(softirq_policies)" = "$expected" ] || fail "ksoftirqd in flight: $(softirq_policies), expected $expected (the profile uses every CPU)"
fi
wait_flight_end 18.5
"$root/deploy/down.sh" "$run" >/dev/null
[ "$(softirq_policies)" = "$softirq_before" ] || fail "ksoftirqd after down.sh: $(softirq_policies), before up.sh: $softirq_before"
for h in "${hogs[@]}"; do kill "$h" 2>/dev/null; done
hogs=()
"$bin/quadsim" --profile "$root/deploy/profiles/default.yaml" --duration 18 "${window[@]}" --out "$run/inprocess" >/dev/null
python3 - "$run" <<'PY'
import json, math, os, sys
from judge import Judge
run = sys.argv[1]
d = json.load(open(f"{run}/summary.json")); q = json.load(open(f"{run}/inprocess/summary.json"))
norm = lambda s: math.sqrt(sum(v * v for v in s["tracking"]["rmse_m"].values()))
penalty = norm(d) / norm(q)
failsafe = sum(1 for e in d["events"] if "failsafe hold" in e)
worst = max((v["p99"], k) for k, v in d["latency_us"].items())
print(f"under load: verdict {d['verdict']}, RMSE {1e3*norm(d):.2f} mm vs quadsim {1e3*norm(q):.2f} mm (penalty {penalty:.2f}), "
      f"failsafe entries {failsafe} (of the last events), worst topic p99 {worst[0]:.0f} us ({worst[1]}), e2e p99 {d['e2e_latency_us']['p99']:.0f} us")
j = Judge(os.environ["QUAD_TEST_NAME"], d)
j.check(penalty < 3.0, f"penalty against quadsim {penalty:.2f} < 3")
j.timing(failsafe < 8, f"{failsafe} failsafe entries < 8", main=True)
# One-way p99 per reader: within a CPU judged; from one CPU to the other, a
# known limitation (docs/limitations.md#cross-cpu-delivery-under-load): with a
# busy loop on every CPU about 1 % of those deliveries come 60-100 ms late.
cpu0 = {"position", "trajectory", "recorder"}
writer_cpu0 = {"quad/position/attitude_setpoint", "quad/trajectory/reference"}
cross_cpu_late = False
for reader, topics in d.get("latency_by_reader_us", {}).items():
    for topic, st in topics.items():
        text = f"{reader} <- {topic}: one-way p99 {st['p99']:.0f} us < 5 ms"
        if (reader in cpu0) == (topic in writer_cpu0):
            j.timing(st["p99"] < 5000.0, text)
        elif st["p99"] >= 5000.0:
            cross_cpu_late = True
            j.waive(text, "cross-CPU delivery under a busy loop on every CPU: docs/limitations.md")
# The busy loops are SCHED_OTHER: whatever they cost shows beside the machine's
# own stalls. A setpoint later than the attitude controller's timeout (the
# limitation above) makes it fly level for a few ms, which may read as a
# limit cycle (torque total variation): then only that verdict is waived;
# diverged always fails.
if d["verdict"] == "limit_cycle" and cross_cpu_late:
    j.waive("verdict limit_cycle is ok", "setpoints late across CPUs under a busy loop on every CPU: docs/limitations.md")
else:
    j.timing(d["verdict"] == "ok", f"verdict {d['verdict']}")
j.finish()
PY
