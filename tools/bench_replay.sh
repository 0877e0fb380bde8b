#!/usr/bin/env bash
# quad-replay's paced timing at 1 kHz: a figure8 recording of --seconds
# (every topic quadsim records, ~4 300 samples/s) replayed --realtime into a
# recorder, --repeats times, beside the machine's own probe (quad-probe,
# SCHED_FIFO) in the same run: per-sample timing error and the sleeps' own
# lateness p50/p99/max against the probe's wake-up lateness p99, the
# replay's RSS and CPU; then the open-loop re-run's speed (--in-process,
# attitude, ticks/s); then memory on a large recording (--big-seconds of
# figure8, ~0.57 MB/s): RSS of a paced replay as fast as DDS writes
# (--rate 1000, no reader) and of the open-loop re-run. Prints and writes
# --json FILE (default bench_replay.json).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=60 repeats=3 json="bench_replay.json" big_seconds=800
source "$root/deploy/lib.sh"
parse_options 2,11 "seconds repeats json big-seconds" "$@"
[[ "$seconds" =~ ^[1-9][0-9]*$ && "$repeats" =~ ^[1-9][0-9]?$ && "$big_seconds" =~ ^[1-9][0-9]*$ ]] || {
  echo "bench_replay.sh: --seconds, --repeats and --big-seconds expect counts" >&2; exit 2; }
"$root/tools/setup.sh"; "$root/tools/build.sh"
bin="${BUILD_DIR:-$root/build}"
work=$(mktemp -d /tmp/quad_bench_replay.XXXXXX)
pids=()
cleanup() { local p; for p in "${pids[@]}"; do kill "$p" 2>/dev/null; wait "$p" 2>/dev/null; done; rm -rf "$work"; }
trap cleanup EXIT
domain=$(( ($$ % 50) + 150 ))
"$bin/quadsim" --scenario figure8 --duration "$seconds" --out "$work/src" > /dev/null
for r in $(seq 1 "$repeats"); do
  "$bin/quad-probe" --realtime --domain "$domain" --duration $(( seconds + 6 )) > "$work/probe$r.log" 2>&1 & probe=$!; pids+=($probe)
  "$bin/quad-recorder" --no-mcap --domain "$domain" --out "$work/rec$r" > "$work/rec$r.log" 2>&1 & rec=$!; pids+=($rec)
  /usr/bin/time -f "%M %U %S %e" -o "$work/time$r" "$bin/quad-replay" "$work/src/recording.mcap" --domain "$domain" --realtime \
    --wait-match 10 --json "$work/replay$r.json" > "$work/replay$r.log" 2>&1
  kill -INT "$rec"; wait "$rec" 2>/dev/null || true
  kill -INT "$probe"; wait "$probe" 2>/dev/null || true
  pids=()
  echo "repeat $r: $(grep 'timing error' "$work/replay$r.log" | sed 's/^ *//')" >&2
done
t0=$(date +%s.%N)
"$bin/quad-replay" "$work/src/recording.mcap" --in-process --component attitude > "$work/openloop.txt"
t1=$(date +%s.%N)
"$bin/quadsim" --scenario figure8 --duration "$big_seconds" --out "$work/big" > /dev/null
big_mb=$(( $(stat -c %s "$work/big/recording.mcap") / 1048576 ))
echo "a ${big_mb} MB recording: replaying it as fast as DDS writes" >&2
/usr/bin/time -f "%M" -o "$work/big_paced" "$bin/quad-replay" "$work/big/recording.mcap" --domain "$domain" --rate 1000 > /dev/null 2>&1
/usr/bin/time -f "%M" -o "$work/big_open" "$bin/quad-replay" "$work/big/recording.mcap" --in-process --component attitude > /dev/null
rm -rf "$work/big"
python3 - "$json" "$work" "$repeats" "$seconds" "$t0" "$t1" "$big_mb" <<'PY'
import json, re, statistics, sys
out, work, repeats, seconds, t0, t1 = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
big_mb = int(sys.argv[7])
big_rss = {k: float(open(f"{work}/big_{k}").read().split()[-1]) / 1024 for k in ("paced", "open")}
runs = []
for r in range(1, repeats + 1):
    d = json.load(open(f"{work}/replay{r}.json"))
    probe = [float(m.group(1)) for m in re.finditer(r"probe_lateness_cpu\d+: \d+ samples, p50 \d+ us p99 (\d+) us", open(f"{work}/probe{r}.log").read())]
    rss_kb, user, sys_s, wall = (float(x) for x in open(f"{work}/time{r}").read().split()[-4:])
    d.update({"probe_p99_us": max(probe) if probe else None, "rss_mb": rss_kb / 1024, "cpu_percent": 100 * (user + sys_s) / wall})
    runs.append(d)
med = lambda f: statistics.median(f(d) for d in runs)
ticks = int(re.search(r"(\d+) outputs compared", open(f"{work}/openloop.txt").read()).group(1))
res = {"seconds": seconds, "repeats": repeats, "samples": runs[0]["samples"], "topics": runs[0]["topics"], "runs": runs,
       "error_p50_us": med(lambda d: d["error_us"]["p50"]), "error_p99_us": med(lambda d: d["error_us"]["p99"]),
       "error_max_us": med(lambda d: d["error_us"]["max"]), "wake_p99_us": med(lambda d: d["wake_us"]["p99"]),
       "probe_p99_us": med(lambda d: d["probe_p99_us"] or 0), "rss_mb": med(lambda d: d["rss_mb"]),
       "cpu_percent": med(lambda d: d["cpu_percent"]), "open_loop_ticks_per_s": ticks / (t1 - t0),
       "big_recording_mb": big_mb, "big_paced_rss_mb": big_rss["paced"], "big_open_loop_rss_mb": big_rss["open"]}
res["error_p99_over_probe"] = res["error_p99_us"] / max(res["probe_p99_us"], 1)
res["wake_p99_over_probe"] = res["wake_p99_us"] / max(res["probe_p99_us"], 1)
json.dump(res, open(out, "w"), indent=1)
print(f"paced, {res['samples']} samples on {res['topics']} topics over {seconds} s (medians of {repeats}): "
      f"timing error p50 {res['error_p50_us']:.0f} us p99 {res['error_p99_us']:.0f} us max {res['error_max_us']:.0f} us; "
      f"the sleeps' own p99 {res['wake_p99_us']:.0f} us; probe p99 {res['probe_p99_us']:.0f} us "
      f"(ratios {res['error_p99_over_probe']:.2f} / {res['wake_p99_over_probe']:.2f}); RSS {res['rss_mb']:.0f} MB, CPU {res['cpu_percent']:.0f} %")
print(f"open loop (--in-process, attitude): {res['open_loop_ticks_per_s']:.0f} ticks/s")
print(f"a {big_mb} MB recording: RSS {big_rss['paced']:.0f} MB replayed paced, {big_rss['open']:.0f} MB re-run open loop")
print("wrote", out)
PY
