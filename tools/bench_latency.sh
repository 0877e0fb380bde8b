#!/usr/bin/env bash
# Latency benchmark (issue: DDS runtime layer). In one invocation:
#  (a) raw Fast DDS ping-pong between two processes, (b) the same through our
#  runtime wrappers, ~200-byte sample at 1 kHz for --seconds each (default 10),
#  (c) a periodic 1 kHz loop alone (SCHED_FIFO when permitted).
# Prints a table and writes JSON (--json FILE, default bench_latency.json).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=10 json="bench_latency.json"
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --json) json="$2"; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "bench_latency.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
"$root/tools/setup.sh"
"$root/tools/build.sh" >/dev/null
bin="${BUILD_DIR:-$root/build}/bench_pingpong"
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$tmp"; }
trap cleanup EXIT
domain=$(( ($$ % 100) + 120 ))
for mode in raw runtime; do
  "$bin" --role pong --mode "$mode" --domain "$domain" --seconds "$seconds" --realtime > "$tmp/pong_$mode.log" 2>&1 &
  pids+=($!)
  "$bin" --role ping --mode "$mode" --domain "$domain" --seconds "$seconds" --realtime --json "$tmp/$mode.json"
  wait "${pids[-1]}" 2>/dev/null || true
  domain=$((domain + 1))
done
"$bin" --loop --seconds "$seconds" --realtime --json "$tmp/loop.json"
python3 - "$tmp" "$json" <<'PY'
import json, sys
tmp, out = sys.argv[1], sys.argv[2]
raw = json.load(open(f"{tmp}/raw.json")); rt = json.load(open(f"{tmp}/runtime.json")); loop = json.load(open(f"{tmp}/loop.json"))
res = {"raw": {k: raw[k] for k in ("p50_us", "p99_us", "max_us", "count")},
       "runtime": {k: rt[k] for k in ("p50_us", "p99_us", "max_us", "count")},
       "ratio_p50": rt["p50_us"] / raw["p50_us"] if raw["p50_us"] else None,
       "ratio_p99": rt["p99_us"] / raw["p99_us"] if raw["p99_us"] else None,
       "loop": {k: loop[k] for k in ("period_error_p50_us", "period_error_p99_us", "max_us")}}
res["loop"]["realtime"] = loop.get("realtime")
json.dump(res, open(out, "w"), indent=2)
print("one-way latency, 200 B at 1 kHz (round trip / 2):")
print("%-10s %9s %9s %9s %8s" % ("", "p50_us", "p99_us", "max_us", "count"))
for name in ("raw", "runtime"):
    r = res[name]; print("%-10s %9.1f %9.1f %9.1f %8d" % (name, r["p50_us"], r["p99_us"], r["max_us"], r["count"]))
print("ratio runtime/raw: p50 %.2f, p99 %.2f" % (res["ratio_p50"], res["ratio_p99"]))
l = res["loop"]
print("1 kHz loop alone (%s): period error p50 %.1f us, p99 %.1f us, max %.1f us" % (
    "SCHED_FIFO" if l["realtime"] else "SCHED_OTHER", l["period_error_p50_us"], l["period_error_p99_us"], l["max_us"]))
print("wrote " + out)
PY
