#!/usr/bin/env bash
# quad-replay's paced timing at 1 kHz, on two figure8 recordings of
# --seconds, each replayed --realtime into a recorder --repeats times beside
# the machine's own probe (quad-probe, SCHED_FIFO) in the same run: one flown
# by the stack (deploy/up.sh; each process publishes at its own offset in the
# millisecond, ~5 500 samples/s) and one from quadsim (every topic of a tick
# at the same instant, ~4 300 samples/s: the later ones wait for the earlier
# writes). Per recording: per-sample timing error and the sleeps' own
# lateness p50/p99/max against the probe's wake-up lateness p99, the
# replay's RSS and CPU; then the open-loop re-run's speed (--in-process,
# attitude, ticks/s) and the lockstep's over DDS (a quad-attitude on
# input); then memory on a large recording (--big-seconds of figure8, ~0.57
# MB/s): RSS of a paced replay as fast as DDS writes (--rate 1000, no
# reader) and of the open-loop re-run. Prints and writes --json FILE
# (default bench_replay.json).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=60 repeats=3 json="bench_replay.json" big_seconds=800
source "$root/deploy/lib.sh"
parse_options 2,14 "seconds repeats json big-seconds" "$@"
[[ "$seconds" =~ ^[1-9][0-9]*$ && "$repeats" =~ ^[1-9][0-9]?$ && "$big_seconds" =~ ^[1-9][0-9]*$ ]] || {
  echo "bench_replay.sh: --seconds, --repeats and --big-seconds expect counts" >&2; exit 2; }
"$root/tools/setup.sh"; "$root/tools/build.sh"
bin="${BUILD_DIR:-$root/build}"
work=$(mktemp -d /tmp/quad_bench_replay.XXXXXX)
pids=()
cleanup() {
  local p; for p in "${pids[@]}"; do kill "$p" 2>/dev/null; wait "$p" 2>/dev/null; done
  [ -d "$work/flown/pids" ] && "$root/deploy/down.sh" "$work/flown" > /dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT
domain=$(( ($$ % 50) + 150 ))
"$bin/quadsim" --scenario figure8 --duration "$seconds" --out "$work/src" > /dev/null
echo "flying figure8 for $seconds s to record it" >&2
flown="$work/flown"
"$root/deploy/up.sh" --out "$flown" --duration "$seconds" > "$work/up.log" 2>&1 || { cat "$work/up.log" >&2; exit 1; }
exec {log_fd}< "$flown/logs/recorder.log"
ms_of "$seconds"; end_ms=$REPLY; tail_line=""
for (( i = 0; i < seconds + 60; i++ )); do
  pause 1; tail_follow "$log_fd" "sim "
  status_sim_ms "$tail_line" && (( REPLY >= end_ms )) && break
done
exec {log_fd}<&-
"$root/deploy/down.sh" "$flown" > /dev/null
for r in $(seq 1 "$repeats"); do
  for src in flown quadsim; do
    file="$work/src/recording.mcap"; [ "$src" = flown ] && file="$flown/recording.mcap"
    "$bin/quad-probe" --realtime --domain "$domain" --duration $(( seconds + 6 )) > "$work/probe_$src$r.log" 2>&1 & probe=$!; pids+=($probe)
    "$bin/quad-recorder" --no-mcap --domain "$domain" --out "$work/rec_$src$r" > "$work/rec_$src$r.log" 2>&1 & rec=$!; pids+=($rec)
    /usr/bin/time -f "%M %U %S %e" -o "$work/time_$src$r" "$bin/quad-replay" "$file" --domain "$domain" --realtime --end "$seconds" \
      --wait-match 10 --json "$work/replay_$src$r.json" > "$work/replay_$src$r.log" 2>&1
    kill -INT "$rec"; wait "$rec" 2>/dev/null || true
    kill -INT "$probe"; wait "$probe" 2>/dev/null || true
    pids=()
    echo "repeat $r, $src recording: $(grep 'timing error' "$work/replay_$src$r.log" | sed 's/^ *//')" >&2
  done
done
t0=$(date +%s.%N)
"$bin/quad-replay" "$work/src/recording.mcap" --in-process --component attitude > "$work/openloop.txt"
t1=$(date +%s.%N)
# Lockstep over DDS: a quad-attitude on input, fed one recorded tick at a time.
"$bin/quad-attitude" --profile "$work/src/profile.yaml" --set runtime.lockstep=true --domain "$domain" > "$work/attitude.log" 2>&1 &
att=$!; pids+=($att)
"$bin/quad-replay" "$work/src/recording.mcap" --lockstep --component attitude --domain "$domain" > "$work/lockstep.txt" 2>&1 ||
  { echo "bench_replay.sh: lockstep: $(tail -3 "$work/lockstep.txt")" >&2; exit 1; }
kill -INT "$att"; wait "$att" 2>/dev/null || true
pids=()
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
def paced(src):
    runs = []
    for r in range(1, repeats + 1):
        d = json.load(open(f"{work}/replay_{src}{r}.json"))
        probe = [float(m.group(1)) for m in re.finditer(r"probe_lateness_cpu\d+: \d+ samples, p50 \d+ us p99 (\d+) us", open(f"{work}/probe_{src}{r}.log").read())]
        rss_kb, user, sys_s, wall = (float(x) for x in open(f"{work}/time_{src}{r}").read().split()[-4:])
        d.update({"probe_p99_us": max(probe) if probe else None, "rss_mb": rss_kb / 1024, "cpu_percent": 100 * (user + sys_s) / wall})
        runs.append(d)
    med = lambda f: statistics.median(f(d) for d in runs)
    res = {"samples": runs[0]["samples"], "topics": runs[0]["topics"], "runs": runs,
           "error_p50_us": med(lambda d: d["error_us"]["p50"]), "error_p99_us": med(lambda d: d["error_us"]["p99"]),
           "error_max_us": med(lambda d: d["error_us"]["max"]), "wake_p99_us": med(lambda d: d["wake_us"]["p99"]),
           "probe_p99_us": med(lambda d: d["probe_p99_us"] or 0), "rss_mb": med(lambda d: d["rss_mb"]),
           "cpu_percent": med(lambda d: d["cpu_percent"])}
    res["error_p99_over_probe"] = res["error_p99_us"] / max(res["probe_p99_us"], 1)
    res["wake_p99_over_probe"] = res["wake_p99_us"] / max(res["probe_p99_us"], 1)
    return res
ticks = int(re.search(r"(\d+) outputs compared", open(f"{work}/openloop.txt").read()).group(1))
lockstep_ticks_per_s = float(re.search(r"([0-9.]+) ticks/s", open(f"{work}/lockstep.txt").read()).group(1))
res = {"seconds": seconds, "repeats": repeats, **paced("quadsim"), "flown": paced("flown"),
       "open_loop_ticks_per_s": ticks / (t1 - t0), "lockstep_ticks_per_s": lockstep_ticks_per_s,
       "big_recording_mb": big_mb, "big_paced_rss_mb": big_rss["paced"], "big_open_loop_rss_mb": big_rss["open"]}
json.dump(res, open(out, "w"), indent=1)
for name, x in (("flown", res["flown"]), ("quadsim", res)):
    print(f"paced, the {name} recording, {x['samples']} samples on {x['topics']} topics over {seconds} s (medians of {repeats}): "
          f"timing error p50 {x['error_p50_us']:.0f} us p99 {x['error_p99_us']:.0f} us max {x['error_max_us']:.0f} us; "
          f"the sleeps' own p99 {x['wake_p99_us']:.0f} us; probe p99 {x['probe_p99_us']:.0f} us "
          f"(ratios {x['error_p99_over_probe']:.2f} / {x['wake_p99_over_probe']:.2f}); RSS {x['rss_mb']:.0f} MB, CPU {x['cpu_percent']:.0f} %")
print(f"open loop (--in-process, attitude): {res['open_loop_ticks_per_s']:.0f} ticks/s; lockstep over DDS: {lockstep_ticks_per_s:.0f} ticks/s")
print(f"a {big_mb} MB recording: RSS {big_rss['paced']:.0f} MB replayed paced, {big_rss['open']:.0f} MB re-run open loop")
print("wrote", out)
PY
