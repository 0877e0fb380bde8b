#!/usr/bin/env bash
# Latency benchmark (issue: DDS runtime layer). In one invocation:
#  (a) raw Fast DDS ping-pong between two processes, (b) the same through our
#  runtime wrappers, ~200-byte sample at 1 kHz for --seconds each (default 10),
#  (c) a periodic 1 kHz loop alone (SCHED_FIFO when permitted).
# (a)-(c) run pinned to one CPU (--cpus, default the last one: what the
# stack's runtime.cpus=last option does), and (a)-(b) again unpinned, as the
# default profiles run the stack (JSON key "unpinned"; --cpus none: unpinned only).
# Prints a table and writes JSON (--json FILE, default bench_latency.json).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=10 json="bench_latency.json" cpus=last
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --json) json="$2"; shift 2 ;;
    --cpus) cpus="$2"; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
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
[ "$cpus" = last ] && cpus=$(( $(nproc) - 1 ))
pingpong() {  # pingpong MODE TAG [taskset prefix...]
  local mode=$1 tag=$2; shift 2
  "$@" "$bin" --role pong --mode "$mode" --domain "$domain" --seconds "$seconds" --realtime > "$tmp/pong_$tag.log" 2>&1 &
  pids+=($!)
  "$@" "$bin" --role ping --mode "$mode" --domain "$domain" --seconds "$seconds" --realtime --json "$tmp/$tag.json"
  wait "${pids[-1]}" 2>/dev/null || true
  domain=$((domain + 1))
}
if [ "$cpus" != none ]; then
  pingpong raw raw taskset -c "$cpus"
  pingpong runtime runtime taskset -c "$cpus"
  pingpong raw raw_unpinned
  pingpong runtime runtime_unpinned
  taskset -c "$cpus" "$bin" --loop --seconds "$seconds" --realtime --json "$tmp/loop.json"
else
  pingpong raw raw; pingpong runtime runtime
  cp "$tmp/raw.json" "$tmp/raw_unpinned.json"; cp "$tmp/runtime.json" "$tmp/runtime_unpinned.json"
  "$bin" --loop --seconds "$seconds" --realtime --json "$tmp/loop.json"
fi
python3 - "$tmp" "$json" "$cpus" <<'PY'
import json, sys
tmp, out, cpus = sys.argv[1], sys.argv[2], sys.argv[3]
raw = json.load(open(f"{tmp}/raw.json")); rt = json.load(open(f"{tmp}/runtime.json")); loop = json.load(open(f"{tmp}/loop.json"))
uraw = json.load(open(f"{tmp}/raw_unpinned.json")); urt = json.load(open(f"{tmp}/runtime_unpinned.json"))
res = {"raw": {k: raw[k] for k in ("p50_us", "p99_us", "max_us", "count")},
       "runtime": {k: rt[k] for k in ("p50_us", "p99_us", "max_us", "count")},
       "ratio_p50": rt["p50_us"] / raw["p50_us"] if raw["p50_us"] else None,
       "ratio_p99": rt["p99_us"] / raw["p99_us"] if raw["p99_us"] else None,
       "loop": {k: loop[k] for k in ("period_error_p50_us", "period_error_p99_us", "max_us")}}
res["loop"]["realtime"] = loop.get("realtime")
res["cpus"] = cpus
keys = ("p50_us", "p99_us", "max_us", "count")
res["unpinned"] = {"raw": {k: uraw[k] for k in keys}, "runtime": {k: urt[k] for k in keys},
                   "ratio_p50": urt["p50_us"] / uraw["p50_us"] if uraw["p50_us"] else None,
                   "ratio_p99": urt["p99_us"] / uraw["p99_us"] if uraw["p99_us"] else None}
json.dump(res, open(out, "w"), indent=2)
print("one-way latency, 200 B at 1 kHz (round trip / 2), both processes on CPU %s:" % cpus)
print("%-10s %9s %9s %9s %8s" % ("", "p50_us", "p99_us", "max_us", "count"))
for name in ("raw", "runtime"):
    r = res[name]; print("%-10s %9.1f %9.1f %9.1f %8d" % (name, r["p50_us"], r["p99_us"], r["max_us"], r["count"]))
print("ratio runtime/raw: p50 %.2f, p99 %.2f" % (res["ratio_p50"], res["ratio_p99"]))
u = res["unpinned"]
print("unpinned:  raw p50 %.1f p99 %.1f us, runtime p50 %.1f p99 %.1f us, ratio p50 %.2f, p99 %.2f" % (
    u["raw"]["p50_us"], u["raw"]["p99_us"], u["runtime"]["p50_us"], u["runtime"]["p99_us"], u["ratio_p50"], u["ratio_p99"]))
l = res["loop"]
print("1 kHz loop alone (%s, CPU %s): period error p50 %.1f us, p99 %.1f us, max %.1f us" % (
    "SCHED_FIFO" if l["realtime"] else "SCHED_OTHER", cpus, l["period_error_p50_us"], l["period_error_p99_us"], l["max_us"]))
print("wrote " + out)
PY
