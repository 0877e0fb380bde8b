#!/usr/bin/env bash
# Distributed-stack benchmark (issue: the distributed system). For each
# trigger mode of the 1 kHz chain (input-triggered and timer-triggered) it
# flies figure8 across all processes for --seconds (default 60, the scenario
# is stretched to that length) and reports per component: achieved rate, loop
# period error p50/p99/max, deadline misses; per topic: one-way latency; the
# end-to-end sense->actuate latency; CPU % and RSS per process; and the
# distributed penalty (distributed RMSE / quadsim RMSE on the same profile).
# Prints tables, writes JSON (--json FILE, default bench_distributed.json).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
seconds=60 json="bench_distributed.json" modes="input timer"
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --json) json="$2"; shift 2 ;;
    --modes) modes="$2"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "bench_distributed.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
"$root/tools/setup.sh"
"$root/tools/build.sh" >/dev/null
bin="${BUILD_DIR:-$root/build}"
work=$(mktemp -d /tmp/quad_bench.XXXXXX)
trap '"$root/deploy/down.sh" "$work/input" >/dev/null 2>&1 || true; "$root/deploy/down.sh" "$work/timer" >/dev/null 2>&1 || true' EXIT
profile="$root/deploy/profiles/default.yaml"
for mode in $modes; do
  out="$work/$mode"
  "$root/deploy/up.sh" --profile "$profile" --out "$out" --duration "$seconds" --set "runtime.trigger=$mode" \
      --set "scenario.window_s=[10,$seconds]" >/dev/null
  ticks0=$(getconf CLK_TCK)
  start=$(date +%s.%N)
  sleep "$seconds"; sleep 3
  # CPU and RSS per process from /proc, before stopping.
  : > "$out/cpu.txt"
  for f in "$out"/pids/*.pid; do
    pid=$(cat "$f"); name=$(basename "$f" .pid)
    if alive "$pid"; then
      read -r -a st < "/proc/$pid/stat"
      # utime + stime (fields 14, 15) and start time (22) in clock ticks
      up=$(awk '{print $1}' /proc/uptime)
      echo "$name ${st[13]} ${st[14]} ${st[21]} $up $ticks0 $(awk '/VmRSS/ {print $2}' "/proc/$pid/status")" >> "$out/cpu.txt"
    fi
  done
  "$root/deploy/down.sh" "$out" >/dev/null
  "$bin/quadsim" --profile "$profile" --duration "$seconds" --set "scenario.window_s=[10,$seconds]" --set "runtime.trigger=$mode" \
      --out "$out/inprocess" >/dev/null || true
done
python3 - "$work" "$json" $modes <<'PY'
import json, math, sys
work, out, modes = sys.argv[1], sys.argv[2], sys.argv[3:]
res = {}
for mode in modes:
    d = json.load(open(f"{work}/{mode}/summary.json")); q = json.load(open(f"{work}/{mode}/inprocess/summary.json"))
    norm = lambda s: math.sqrt(sum(v * v for v in s["tracking"]["rmse_m"].values()))
    procs = {}
    total_cpu = 0.0
    for line in open(f"{work}/{mode}/cpu.txt"):
        name, ut, stt, start, up, hz, rss = line.split()
        life = float(up) - int(start) / int(hz)
        cpu = 100.0 * (int(ut) + int(stt)) / int(hz) / life if life > 0 else 0.0
        procs[name] = {"cpu_percent": round(cpu, 1), "rss_kb": int(rss)}
        total_cpu += cpu
    res[mode] = {"timing": d.get("timing", {}), "latency_us": d.get("latency_us", {}), "e2e_latency_us": d.get("e2e_latency_us"),
                 "processes": procs, "stack_cpu_percent_of_one_core": round(total_cpu, 1),
                 "rmse_distributed_m": norm(d), "rmse_inprocess_m": norm(q), "distributed_penalty": norm(d) / norm(q),
                 "verdict": d["verdict"], "recorder": d.get("recorder", {})}
json.dump(res, open(out, "w"), indent=2)
for mode, r in res.items():
    print(f"\n=== 1 kHz chain {mode}-triggered: figure8, verdict {r['verdict']}, distributed penalty {r['distributed_penalty']:.2f} "
          f"({1e3*r['rmse_distributed_m']:.2f} mm vs {1e3*r['rmse_inprocess_m']:.2f} mm), stack CPU {r['stack_cpu_percent_of_one_core']:.0f} % of one core")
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
print("wrote " + out)
PY
