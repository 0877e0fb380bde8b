#!/usr/bin/env bash
# Distributed-stack benchmark (issue: the distributed system). For each
# variant -- phased: the profiles' default (runtime.trigger=phased), every loop on its own timer released
# at its offset inside the period, a late input taken on arrival (docs/realtime.md#chain-pacing), placed as the profile says; pinned: input-triggered 1 kHz chain, the whole stack on one CPU
# (runtime.cpus=last; the profiles' placement), timer: timer-triggered chain,
# pinned, unpinned: input-triggered, the scheduler's choice of CPU
# (runtime.cpus=none) -- it flies figure8 across all processes for --seconds (default 60,
# the scenario is stretched to that length) and reports per component:
# achieved rate, loop period error p50/p99/max, deadline misses; per topic:
# one-way latency; the end-to-end sense->actuate latency; CPU % and RSS per
# process; and the distributed penalty (distributed RMSE / quadsim RMSE on the
# same profile). CPU: on-CPU time of every thread (/proc/PID/task/*/schedstat,
# ns) over consecutive 10 s windows of the flight; the median window is
# reported (this shared VM's load varies from minute to minute).
# Prints tables, writes JSON (--json FILE, default bench_distributed.json).
# --repeats N flies each mode N times back to back and adds a roll-up per mode
# (diverged flights, failsafe entries, medians of per-topic p99, loop p99,
# stack CPU, penalty; misses by our gap check, split software/machine by the
# probe; loop p99 over the probe's p99); --hog runs a SCHED_OTHER busy
# loop on every CPU for each whole flight; --squeeze takes 85 % of each ms of
# the 1 kHz chain's CPU at FIFO 99 for 40 ms every 5 s from 15 s on (nine
# squeezes a 60 s flight; tools/squeeze.py, docs/realtime.md#starved-inputs);
# --set k=v goes to every process.
# --secure flies every mode twice, plain then with DDS-Security (mode
# "M+secure", docs/security.md), certificates made for the run with
# --protection mixed|encrypt|sign (default mixed).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
seconds=60 json="bench_distributed.json" modes="phased pinned timer unpinned" extra=() repeats=1 hog=0 squeeze=0 secure=0 protection=mixed
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --json) json="$2"; shift 2 ;;
    --modes) modes="$2"; shift 2 ;;
    --set) extra+=(--set "$2"); shift 2 ;;
    --repeats) repeats="$2"; shift 2 ;;
    --hog) hog=1; shift ;;
    --squeeze) squeeze=1; shift ;;
    --secure) secure=1; shift ;;
    --protection) protection="$2"; shift 2 ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "bench_distributed.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
"$root/tools/setup.sh"
"$root/tools/build.sh" >/dev/null
bin="${BUILD_DIR:-$root/build}"
[[ "$repeats" =~ ^[1-9][0-9]*$ ]] || { echo "bench_distributed.sh: --repeats expects a positive integer" >&2; exit 2; }
work=$(mktemp -d /tmp/quad_bench.XXXXXX)
hogs=()
stop_hogs() { for h in "${hogs[@]}"; do kill "$h" 2>/dev/null || true; done; hogs=(); }
trap 'stop_hogs; for d in "$work"/*/; do "$root/deploy/down.sh" "$d" >/dev/null 2>&1 || true; done' EXIT
runs=()
profile="$root/deploy/profiles/default.yaml"
if [ "$secure" = 1 ]; then
  "$root/deploy/security/make_certs.sh" --dir "$work/security" --protection "$protection" >/dev/null
  modes="$(for m in $modes; do printf '%s %s+secure ' "$m" "$m"; done)"
fi
# cpu_snapshot DIR FILE: per process of run folder DIR, the on-CPU ns of all
# its threads ("component ns" lines). Builtins only, as everything this script
# does while a flight runs (deploy/lib.sh: a fork holds the stack's real-time
# threads of its CPU on this kernel; the windows are computed after the flight).
cpu_snapshot() {
  local f t v pid name sum
  : > "$2"
  for f in "$1"/pids/*.pid; do
    read -r pid < "$f" || continue
    name=${f##*/}; name=${name%.pid}; sum=0
    for t in /proc/"$pid"/task/*/schedstat; do
      { read -r v _ < "$t"; } 2>/dev/null || continue
      sum=$(( sum + v ))
    done
    printf '%s %s\n' "$name" "$sum" >> "$2"
  done
}
for mode in $modes; do
 for rep in $(seq "$repeats"); do
  key="$mode-$rep"
  runs+=("$key")
  out="$work/$key"
  echo "bench_distributed: $key ($seconds s figure8$([ "$hog" = 1 ] && echo ", busy loop per CPU")$([ "$squeeze" = 1 ] && echo ", squeezes of the chain's CPU"))" >&2
  if [ "$hog" = 1 ]; then
    for cpu in $(seq 0 $(( $(nproc) - 1 ))); do taskset -c "$cpu" bash -c 'while :; do :; done' & hogs+=($!); done
  fi
  secure_args=()
  [ "${mode%+secure}" != "$mode" ] && secure_args=(--security-dir "$work/security")
  case "${mode%+secure}" in
    pinned) sets=(--set runtime.trigger=input --set runtime.cpus=last) ;;
    phased) sets=(--set runtime.trigger=phased --set runtime.cpus=last) ;;
    timer) sets=(--set runtime.trigger=timer --set runtime.cpus=last) ;;
    unpinned) sets=(--set runtime.trigger=input --set runtime.cpus=none --set placement.position=none
                    --set placement.trajectory=none --set placement.recorder=none) ;;
    onecpu) sets=(--set runtime.trigger=input --set runtime.cpus=last --set placement.position=last
                  --set placement.trajectory=last --set placement.recorder=last) ;;
    *) echo "bench_distributed.sh: unknown mode '$mode' (pinned, timer, unpinned)" >&2; exit 2 ;;
  esac
  "$root/deploy/up.sh" --profile "$profile" --out "$out" --duration "$seconds" "${sets[@]}" "${extra[@]}" "${secure_args[@]}" \
      --set "scenario.window_s=[10,$seconds]" >/dev/null
  started=$EPOCHSECONDS
  if [ "$squeeze" = 1 ]; then
    squeezes=$(( seconds > 20 ? (seconds - 20) / 5 + 1 : 1 ))
    "$root/tools/squeeze.py" --cpu $(( $(nproc) - 1 )) --start-in 15 --every 5 --length-ms 40 --duty 0.85 \
        --count "$squeezes" > "$out/squeezes.txt" 2>&1 & hogs+=($!)
  fi
  pause 10  # start-up and take-off
  windows=$(( (seconds - 15) / 10 ))
  [ "$windows" -ge 1 ] || windows=1
  for (( w = 1; w <= windows; w++ )); do
    now_us; echo "${REPLY}000" > "$out/cpu_w$w.t0"; cpu_snapshot "$out" "$out/cpu_w$w.a"
    pause 10
    now_us; echo "${REPLY}000" > "$out/cpu_w$w.t1"; cpu_snapshot "$out" "$out/cpu_w$w.b"
  done
  : > "$out/rss.txt"
  for f in "$out"/pids/*.pid; do
    read -r pid < "$f" || continue
    alive "$pid" || continue
    name=${f##*/}
    while read -r key value _; do
      [ "$key" = "VmRSS:" ] && echo "${name%.pid} $value" >> "$out/rss.txt"
    done < "/proc/$pid/status"
  done
  left=$(( started + seconds + 3 - EPOCHSECONDS ))
  [ "$left" -gt 0 ] && pause "$left"  # the scenario's end
  "$root/deploy/down.sh" "$out" >/dev/null
  stop_hogs
  : > "$out/cpu_windows.txt"
  for w in $(seq "$windows"); do
    dt=$(( $(cat "$out/cpu_w$w.t1") - $(cat "$out/cpu_w$w.t0") ))
    join <(sort "$out/cpu_w$w.a") <(sort "$out/cpu_w$w.b") |
        awk -v w="$w" -v dt="$dt" '{printf "%d %s %.2f\n", w, $1, 100.0 * ($3 - $2) / dt}' >> "$out/cpu_windows.txt"
  done
  # Failsafe entries inside the scenario (the shutdown's, after it, do not count).
  grep -a "event: t=.* failsafe hold" "$out/logs/plant.log" | sed -n 's/.*event: t=\([0-9.]*\) .*/\1/p' |
      awk -v end="$seconds" '$1 <= end { n++ } END { print n + 0 }' > "$out/failsafe_entries.txt" || true
  # Of those, the holds the probe shows inside a machine stall longer than the command timeout.
  grep -a "event: t=.* failsafe hold (machine stall" "$out/logs/plant.log" | sed -n 's/.*event: t=\([0-9.]*\) .*/\1/p' |
      awk -v end="$seconds" '$1 <= end { n++ } END { print n + 0 }' > "$out/failsafe_machine.txt" || true
  "$bin/quadsim" --profile "$profile" --duration "$seconds" --set "scenario.window_s=[10,$seconds]" --set "runtime.trigger=$([ "${mode%+secure}" = timer ] && echo timer || echo input)" \
      --out "$out/inprocess" >/dev/null || true
 done
done
python3 - "$work" "$json" "$hog" "$squeeze" "${runs[@]}" <<'PY'
import json, math, statistics, sys
work, out, hog, squeeze, modes = sys.argv[1], sys.argv[2], sys.argv[3] == "1", sys.argv[4] == "1", sys.argv[5:]
res = {}
for mode in modes:
    d = json.load(open(f"{work}/{mode}/summary.json")); q = json.load(open(f"{work}/{mode}/inprocess/summary.json"))
    norm = lambda s: math.sqrt(sum(v * v for v in s["tracking"]["rmse_m"].values()))
    windows = {}
    for line in open(f"{work}/{mode}/cpu_windows.txt"):
        w, name, pct = line.split()
        windows.setdefault(int(w), {})[name] = float(pct)
    totals = sorted((sum(v.values()), w) for w, v in windows.items())
    median_w = totals[len(totals) // 2][1]
    rss = dict(l.split() for l in open(f"{work}/{mode}/rss.txt"))
    procs = {name: {"cpu_percent": round(pct, 1), "rss_kb": int(rss.get(name, 0))} for name, pct in windows[median_w].items()}
    total_cpu = sum(windows[median_w].values())
    res[mode] = {"timing": d.get("timing", {}), "latency_us": d.get("latency_us", {}), "e2e_latency_us": d.get("e2e_latency_us"),
                 "processes": procs, "stack_cpu_percent_of_one_core": round(total_cpu, 1),
                 "stack_cpu_windows_percent": [round(t, 1) for t, _ in totals],
                 "rmse_distributed_m": norm(d), "rmse_inprocess_m": norm(q), "distributed_penalty": norm(d) / norm(q),
                 "verdict": d["verdict"], "recorder": d.get("recorder", {}), "inputs": d.get("inputs", {}),
                 "failsafe_entries": int(open(f"{work}/{mode}/failsafe_entries.txt").read().strip() or 0),
                 "failsafe_entries_machine": int(open(f"{work}/{mode}/failsafe_machine.txt").read().strip() or 0),
                 "machine": d.get("machine", {}),
                 "deadline_missed_software": sum(t.get("deadline_missed_software", 0) for t in d.get("timing", {}).values()),
                 "deadline_missed_machine": sum(t.get("deadline_missed_machine", 0) for t in d.get("timing", {}).values())}
# The probe's period-error p99 as a loop at rate_hz would see it (None when not measured): every
# 5th / 10th probe interval for 200 / 100 Hz, the probe's own (1 kHz) for any other rate.
def probe_at_rate(r, rate_hz):
    key = ("period_error_p99_us_200hz" if abs(rate_hz - 200) < 5 else
           "period_error_p99_us_100hz" if abs(rate_hz - 100) < 5 else "period_error_p99_us")
    return r["machine"].get(key) or None
# Per component: the median over flights of its loop's period-error p99 / reference(flight, component),
# flights without that reference left out.
def loop_ratio(rs, reference):
    out = {}
    for c in sorted({c for r in rs for c in r["timing"]}):
        ratios = [r["timing"][c]["period_error_us"]["p99"] / reference(r, c) for r in rs if c in r["timing"] and reference(r, c)]
        if ratios:
            out[c] = statistics.median(ratios)
    return out
# Roll-up per mode over its repeats.
rollup = {}
for key, r in res.items():
    rollup.setdefault(key.rsplit("-", 1)[0], []).append(r)
summary = {}
for mode, rs in rollup.items():
    med = statistics.median
    topics = sorted({t for r in rs for t in r["latency_us"]})
    summary[mode] = {
        "flights": len(rs), "hog": hog, "squeeze": squeeze,
        "diverged": sum(r["verdict"] == "diverged" for r in rs),
        "not_ok": sum(r["verdict"] != "ok" for r in rs),
        "failsafe_entries": sum(r["failsafe_entries"] for r in rs),
        "failsafe_entries_machine": sum(r["failsafe_entries_machine"] for r in rs),
        "topic_p99_us_median": {t: med([r["latency_us"][t]["p99"] for r in rs if t in r["latency_us"]]) for t in topics},
        "e2e_p99_us_median": med([(r["e2e_latency_us"] or {}).get("p99", 0) for r in rs]),
        "loop_p99_us_median": {c: med([r["timing"][c]["period_error_us"]["p99"] for r in rs if c in r["timing"]])
                               for c in sorted({c for r in rs for c in r["timing"]})},
        "deadline_missed_gap_total": sum(v["deadline_missed_gap"] for r in rs for inst in r["inputs"].values() for v in inst.values()),
        "deadline_missed_dds_total": sum(v["deadline_missed_dds"] or 0 for r in rs for inst in r["inputs"].values() for v in inst.values()),
        "stack_cpu_percent_median": med([r["stack_cpu_percent_of_one_core"] for r in rs]),
        "penalty_median": med([r["distributed_penalty"] for r in rs]),
        # The machine-stall probe (docs/timing.md#attribution): misses split, and each
        # loop's period-error p99 over the probe's p99 in the same flight.
        "deadline_missed_software_total": sum(r["deadline_missed_software"] for r in rs),
        "deadline_missed_machine_total": sum(r["deadline_missed_machine"] for r in rs),
        "probe_p99_us_median": med([r["machine"].get("stall_p99_us", 0) for r in rs]),
        "probe_stalls_over_2ms_total": sum(r["machine"].get("stalls_over_2ms", 0) for r in rs),
        "probe_slowdowns_total": sum(r["machine"].get("slowdowns", 0) for r in rs),
        "kdamond_passes_total": sum(r["machine"].get("kdamond_passes", 0) for r in rs),
        "kdamond_pass_max_us": max([r["machine"].get("kdamond_pass_max_us", 0) for r in rs] or [0]),
        "loop_p99_over_probe_p99_median": loop_ratio(rs, lambda r, c: r["machine"].get("stall_p99_us")),
        # The same over the probe's own period error (|wake-up interval - 1 ms|, measured as the loops'
        # is: a late wake-up counts twice in both): like with like.
        "loop_p99_over_probe_period_error_p99_median": loop_ratio(rs, lambda r, c: r["machine"].get("period_error_p99_us")),
        "probe_period_error_p99_us_median": med([r["machine"].get("period_error_p99_us", 0) for r in rs]),
        # ... and over the probe's at the loop's own rate (every 5th / 10th probe interval for a 200 / 100 Hz
        # loop): the same machine events per second, not ten times as many samples to dilute them.
        "loop_p99_over_probe_period_error_p99_at_rate_median":
            loop_ratio(rs, lambda r, c: probe_at_rate(r, r["timing"][c]["rate_hz"])),
    }
json.dump({"flights": res, "rollup": summary}, open(out, "w"), indent=2)
for mode, r in res.items():
    print(f"\n=== {mode}: figure8, verdict {r['verdict']}, distributed penalty {r['distributed_penalty']:.2f} "
          f"({1e3*r['rmse_distributed_m']:.2f} mm vs {1e3*r['rmse_inprocess_m']:.2f} mm), stack CPU {r['stack_cpu_percent_of_one_core']:.0f} % of one core "
          f"(median of 10 s windows {r['stack_cpu_windows_percent']})")
    print("%-11s %8s %9s %9s %9s %8s %7s %8s" % ("component", "rate_Hz", "perr_p50", "perr_p99", "perr_max", "dl_miss", "cpu_%", "rss_MB"))
    for name, t in r["timing"].items():
        pe = t["period_error_us"]; p = r["processes"].get(name, {})
        print("%-11s %8.1f %7.0fus %7.0fus %7.0fus %8d %7.1f %8.1f" % (name, t["rate_hz"], pe["p50"], pe["p99"], pe["max"], t["deadline_missed"],
              p.get("cpu_percent", 0), p.get("rss_kb", 0) / 1024))
    print("%-40s %8s %8s %8s" % ("topic (worst reader)", "p50_us", "p99_us", "max_us"))
    for name, l in r["latency_us"].items():
        print("%-40s %8.0f %8.0f %8.0f" % (name, l["p50"], l["p99"], l["max"]))
    e = r["e2e_latency_us"] or {}
    print("e2e sense->actuate: p50 %.0f us, p99 %.0f us, max %.0f us" % (e.get("p50", 0), e.get("p99", 0), e.get("max", 0)))
for mode, s in summary.items():
    print(f"\n=== roll-up {mode}: {s['flights']} flights{' with a busy loop per CPU' if hog else ''}"
          f"{' and squeezes of the chain CPU' if squeeze else ''}: {s['flights'] - s['not_ok']} ok, {s['diverged']} diverged, {s['failsafe_entries']} failsafe entries "
          f"({s['failsafe_entries_machine']} inside machine stalls); "
          f"penalty median {s['penalty_median']:.2f}, stack CPU median {s['stack_cpu_percent_median']:.0f} %, "
          f"e2e p99 median {s['e2e_p99_us_median']:.0f} us; misses: ours {s['deadline_missed_gap_total']}, DDS {s['deadline_missed_dds_total']}")
    print("  topic p99 medians [us]: " + ", ".join(f"{t.split('/')[-1]} {v:.0f}" for t, v in s["topic_p99_us_median"].items()))
    print("  loop p99 medians [us]: " + ", ".join(f"{c} {v:.0f}" for c, v in s["loop_p99_us_median"].items()))
    print(f"  machine: probe p99 median {s['probe_p99_us_median']:.0f} us, {s['probe_stalls_over_2ms_total']} stalls >= 2 ms, {s['probe_slowdowns_total']} slowdowns, "
          f"{s['kdamond_passes_total']} kdamond passes (max {s['kdamond_pass_max_us'] / 1e3:.1f} ms); "
          f"gap-check misses software {s['deadline_missed_software_total']}, machine {s['deadline_missed_machine_total']}")
    print("  loop p99 / probe p99 (lateness): " + ", ".join(f"{c} {v:.2f}" for c, v in s["loop_p99_over_probe_p99_median"].items()))
    if s["loop_p99_over_probe_period_error_p99_median"]:
        print(f"  loop p99 / probe period-error p99 (median {s['probe_period_error_p99_us_median']:.0f} us): "
              + ", ".join(f"{c} {v:.2f}" for c, v in s["loop_p99_over_probe_period_error_p99_median"].items()))
    if s["loop_p99_over_probe_period_error_p99_at_rate_median"]:
        print("  loop p99 / probe period-error p99 at the loop's rate (every 5th / 10th probe interval for 200 / 100 Hz): "
              + ", ".join(f"{c} {v:.2f}" for c, v in s["loop_p99_over_probe_period_error_p99_at_rate_median"].items()))
print("wrote " + out)
PY
