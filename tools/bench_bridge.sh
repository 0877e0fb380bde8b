#!/usr/bin/env bash
# The live view's cost: figure8 flights of --seconds across all processes,
# --repeats rounds of three, interleaved: no bridge; quad-bridge with no
# client; quad-bridge with a client subscribed to --topics at the default
# rate cap (tests/bridge/bench_client.mjs). Every flight starts the same
# idle or measuring Node.js process at the same moment (on this kernel a
# process start delays the real-time threads of its CPU, so each variant
# pays it). Per flight: the client's sample-to-client age p50/p99 (publish
# stamp to receipt), the bridge's CPU over the steady window (% of one
# core), the stack's sense-to-actuate p99 and software-attributed deadline
# misses, the machine's own probe p99. Prints medians and writes --json FILE
# (default bench_bridge.json; docs/results/live-view.md: tools/gen_results.py --bridge).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=30 repeats=3 json="bench_bridge.json"
topics="quad/plant/true_state,quad/attitude/actuator_cmd,bridge/live"
source "$root/deploy/lib.sh"
parse_options 2,13 "seconds repeats json topics" "$@"
[[ "$seconds" =~ ^[1-9][0-9]*$ && "$seconds" -ge 20 && "$repeats" =~ ^[1-9][0-9]?$ ]] || {
  echo "bench_bridge.sh: --seconds expects a count of at least 20, --repeats a count" >&2; exit 2; }
"$root/tools/setup.sh"; "$root/tools/build.sh"
source "$root/deploy/lib.sh"
source "$root/tools/npm_checks.sh"
npm_checks "$root/tests/bridge" || { echo "bench_bridge.sh: npm install failed: $(tail -3 "$npm_dir/npm-install.log")" >&2; exit 1; }
work=$(mktemp -d /tmp/quad_bench_bridge.XXXXXX)
current=""
cleanup() { [ -n "$current" ] && "$root/deploy/down.sh" "$current" >/dev/null 2>&1; rm -rf "$work"; }
trap cleanup EXIT
window_start=8; window=$(( seconds - 12 ))
cpu_ticks() {  # pid -> utime + stime [clock ticks], builtins only
  local stat; read -r stat < "/proc/$1/stat"; stat=${stat##*) }
  local f=($stat); REPLY=$(( f[11] + f[12] ))
}
for r in $(seq 1 "$repeats"); do
  for variant in none idle client; do
    run="$work/$variant$r"; current="$run"
    extra=(); [ "$variant" != none ] && extra=(--bridge 0)
    "$root/deploy/up.sh" --out "$run" --duration "$seconds" "${extra[@]}" > "$work/up.log" 2>&1 || { cat "$work/up.log" >&2; exit 1; }
    pause "$window_start"
    if [ "$variant" = client ]; then
      url=$(cat "$run/bridge_url"); ws="ws://${url#http://}"
      IFS=, read -r -a tl <<<"$topics"
      node "$npm_dir/bench_client.mjs" "${ws%/}" "$window" "$run/client.json" "${tl[@]}" &
    else
      node -e "setTimeout(() => {}, $window * 1000)" &
    fi
    node_pid=$!
    if [ "$variant" != none ]; then read -r bpid < "$run/pids/bridge.pid"; pause 1; cpu_ticks "$bpid"; c0=$REPLY; now_us; t0=$REPLY; fi
    wait "$node_pid" || { echo "bench_bridge.sh: the client failed" >&2; exit 1; }
    if [ "$variant" != none ]; then cpu_ticks "$bpid"; c1=$REPLY; now_us; t1=$REPLY
      echo "$c0 $c1 $t0 $t1 $(getconf CLK_TCK)" > "$run/bridge_cpu"; fi
    "$root/deploy/down.sh" "$run" >/dev/null; current=""
    echo "round $r, $variant: $(/usr/bin/python3 "$root/tools/print_summary.py" "$run/summary.json" 2>/dev/null | grep -m1 'sense -> actuate' | sed 's/  */ /g')" >&2
  done
done
/usr/bin/python3 - "$json" "$work" "$repeats" "$seconds" "$topics" <<'PY'
import json, re, statistics, sys
out, work, repeats, seconds, topics = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
med = statistics.median
flights = {v: [] for v in ("none", "idle", "client")}
for r in range(1, repeats + 1):
    for v in flights:
        d = f"{work}/{v}{r}"
        s = json.load(open(f"{d}/summary.json"))
        f = {"e2e_p99_us": s["e2e_latency_us"]["p99"],
             "software_misses": sum(t.get("deadline_missed_software", 0) for t in s["timing"].values()),
             "probe_p99_us": s["machine"]["stall_p99_us"], "verdict": s["verdict"]}
        if v != "none":
            c0, c1, t0, t1, hz = (float(x) for x in open(f"{d}/bridge_cpu").read().split())
            f["bridge_cpu_percent"] = 100 * (c1 - c0) / hz / ((t1 - t0) * 1e-6)
        if v == "client":
            m = re.search(r"age at its write p50 ([0-9.]+) ms, p99 ([0-9.]+) ms", open(f"{d}/logs/bridge.log").read())
            if m: f.update({"age_at_write_p50_ms": float(m.group(1)), "age_at_write_p99_ms": float(m.group(2))})
            c = json.load(open(f"{d}/client.json"))
            f.update({"age_p50_ms": c["age_ms"]["p50"], "age_p99_ms": c["age_ms"]["p99"], "age_max_ms": c["age_ms"]["max"],
                      "client_samples_per_s": sum(c["per_topic_per_s"].values()), "per_topic_per_s": c["per_topic_per_s"]})
        flights[v].append(f)
summary = {v: {k: med([f[k] for f in fs]) for k in fs[0] if isinstance(fs[0][k], (int, float))} for v, fs in flights.items()}
for v, fs in flights.items():
    for k in ("e2e_p99_us", "software_misses"):
        summary[v][k + "_range"] = [min(f[k] for f in fs), max(f[k] for f in fs)]
res = {"seconds": seconds, "repeats": repeats, "client_topics": topics.split(","), "rate_cap_hz": 50,
       "flights": flights, "median": summary,
       "targets": {"age_p99_ms": 20, "bridge_cpu_percent": 5}}
json.dump(res, open(out, "w"), indent=1)
c = summary["client"]
print(f"sample-to-client age p50 {c['age_p50_ms']:.1f} ms, p99 {c['age_p99_ms']:.1f} ms (target <= 20; at the bridge's write "
      f"p50 {c.get('age_at_write_p50_ms', float('nan')):.1f}, p99 {c.get('age_at_write_p99_ms', float('nan')):.1f} ms); "
      f"bridge CPU {summary['idle']['bridge_cpu_percent']:.1f} % idle, {c['bridge_cpu_percent']:.1f} % with a client (target <= 5)")
for v in ("none", "idle", "client"):
    m = summary[v]
    print(f"  {v:7s} sense->actuate p99 {m['e2e_p99_us']:.0f} us (range {m['e2e_p99_us_range'][0]:.0f}-{m['e2e_p99_us_range'][1]:.0f}), "
          f"software misses {m['software_misses']:.0f} (range {m['software_misses_range'][0]}-{m['software_misses_range'][1]}), probe p99 {m['probe_p99_us']:.0f} us")
print(f"wrote {out}")
PY
