#!/usr/bin/env bash
# Latency benchmark (issue: DDS runtime layer). In one invocation:
#  (a) raw Fast DDS ping-pong between two processes, (b) the same through our
#  runtime wrappers, ~200-byte sample at 1 kHz for --seconds each (default 10),
#  (c) a periodic 1 kHz loop alone (SCHED_FIFO when permitted).
# (a)-(c) run pinned to one CPU (--cpus, default the last one: what the
# stack's runtime.cpus=last option does), and (a)-(b) again unpinned, as the
# default profiles run the stack (JSON key "unpinned"; --cpus none: unpinned only).
# The whole set runs --repeats times (default 3; raw and runtime back to back
# each time, so load drift hits both): the figures are the medians over the
# repeats and the ratios those of the medians ("repeats" in the JSON keeps
# each run; single runs' ratios scatter by +-0.4 at ~15 us); max_us is the
# largest of all.
# Prints a table and writes JSON (--json FILE, default bench_latency.json).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=10 json="bench_latency.json" cpus=last repeats=3
source "$root/deploy/lib.sh"
parse_options 2,13 "seconds json cpus repeats" "$@"
[[ "$repeats" =~ ^[1-9][0-9]?$ ]] || { echo "bench_latency.sh: --repeats expects 1-99, got '$repeats'" >&2; exit 2; }
"$root/tools/setup.sh"
"$root/tools/build.sh" >/dev/null
bin="${BUILD_DIR:-$root/build}/bench_pingpong"
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$tmp"; }
trap cleanup EXIT
domain=$(( ($$ % 100) + 120 ))
[ "$cpus" = last ] && cpus=$(( $(nproc) - 1 ))
pingpong() {  # pingpong MODE TAG [taskset prefix...]
  local mode=$1 tag=$2; shift 2
  "$@" "$bin" --role pong --mode "$mode" --domain "$domain" --seconds "$seconds" --realtime > "$tmp/pong_$tag.log" 2>&1 &
  pids+=($!)
  "$@" "$bin" --role ping --mode "$mode" --domain "$domain" --seconds "$seconds" --realtime --json "$tmp/$tag.json"
  wait "${pids[-1]}" 2>/dev/null || true
  domain=$((domain + 1))
}
for r in $(seq "$repeats"); do
  if [ "$cpus" != none ]; then
    pingpong raw "raw.$r" taskset -c "$cpus"
    pingpong runtime "runtime.$r" taskset -c "$cpus"
    pingpong raw "raw_unpinned.$r"
    pingpong runtime "runtime_unpinned.$r"
    taskset -c "$cpus" "$bin" --loop --seconds "$seconds" --realtime --json "$tmp/loop.$r.json"
  else
    pingpong raw "raw.$r"; pingpong runtime "runtime.$r"
    cp "$tmp/raw.$r.json" "$tmp/raw_unpinned.$r.json"; cp "$tmp/runtime.$r.json" "$tmp/runtime_unpinned.$r.json"
    "$bin" --loop --seconds "$seconds" --realtime --json "$tmp/loop.$r.json"
  fi
done
python3 - "$tmp" "$json" "$cpus" "$repeats" <<'PY'
import json, statistics, sys
tmp, out, cpus, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
load = lambda tag: [json.load(open(f"{tmp}/{tag}.{r}.json")) for r in range(1, n + 1)]
med = statistics.median
keys = ("p50_us", "p99_us", "max_us", "count")
def summary(runs):  # medians over the repeats; max of the maxima
    return {"p50_us": med(x["p50_us"] for x in runs), "p99_us": med(x["p99_us"] for x in runs),
            "max_us": max(x["max_us"] for x in runs), "count": int(med(x["count"] for x in runs))}
def pair(raw_tag, rt_tag):
    raw, rt = load(raw_tag), load(rt_tag)
    a, b = summary(raw), summary(rt)
    return {"raw": a, "runtime": b, "ratio_p50": b["p50_us"] / a["p50_us"] if a["p50_us"] else None,
            "ratio_p99": b["p99_us"] / a["p99_us"] if a["p99_us"] else None,
            "repeats": [{"raw": {k: a[k] for k in keys}, "runtime": {k: b[k] for k in keys}} for a, b in zip(raw, rt)]}
res = pair("raw", "runtime")
loops = load("loop")
res["loop"] = {"period_error_p50_us": med(x["period_error_p50_us"] for x in loops),
               "period_error_p99_us": med(x["period_error_p99_us"] for x in loops),
               "max_us": max(x["max_us"] for x in loops), "realtime": all(x.get("realtime") for x in loops),
               "repeats_p99_us": [x["period_error_p99_us"] for x in loops]}
res["cpus"] = cpus
res["repeat_count"] = n
res["unpinned"] = pair("raw_unpinned", "runtime_unpinned")
json.dump(res, open(out, "w"), indent=2)
print("one-way latency, 200 B at 1 kHz (round trip / 2), both processes on CPU %s; medians of %d repeats:" % (cpus, n))
print("%-10s %9s %9s %9s %8s" % ("", "p50_us", "p99_us", "max_us", "count"))
for name in ("raw", "runtime"):
    r = res[name]; print("%-10s %9.1f %9.1f %9.1f %8d" % (name, r["p50_us"], r["p99_us"], r["max_us"], r["count"]))
print("ratio runtime/raw: p50 %.2f, p99 %.2f" % (res["ratio_p50"], res["ratio_p99"]))
u = res["unpinned"]
print("unpinned:  raw p50 %.1f p99 %.1f us, runtime p50 %.1f p99 %.1f us, ratio p50 %.2f, p99 %.2f" % (
    u["raw"]["p50_us"], u["raw"]["p99_us"], u["runtime"]["p50_us"], u["runtime"]["p99_us"], u["ratio_p50"], u["ratio_p99"]))
print("per-repeat ratio p50/p99: pinned %s, unpinned %s" % (
    ", ".join("%.2f/%.2f" % (x["runtime"]["p50_us"] / x["raw"]["p50_us"], x["runtime"]["p99_us"] / x["raw"]["p99_us"]) for x in res["repeats"]),
    ", ".join("%.2f/%.2f" % (x["runtime"]["p50_us"] / x["raw"]["p50_us"], x["runtime"]["p99_us"] / x["raw"]["p99_us"]) for x in u["repeats"])))
l = res["loop"]
print("1 kHz loop alone (%s, CPU %s): period error p50 %.1f us, p99 %.1f us (repeats %s), max %.1f us" % (
    "SCHED_FIFO" if l["realtime"] else "SCHED_OTHER", cpus, l["period_error_p50_us"], l["period_error_p99_us"],
    "/".join("%.0f" % v for v in l["repeats_p99_us"]), l["max_us"]))
print("wrote " + out)
PY
