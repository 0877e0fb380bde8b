#!/usr/bin/env bash
# quadsim's Monte Carlo speed on 1, 2 and every core: --seeds 1..N figure8
# (50 s each) with --jobs J, --repeats times each (interleaved); prints and
# writes (--json FILE, default bench_sweep.json) the median wall time, the
# aggregate speed (simulated seconds per wall second) and the scaling ratios.
# With python3-distributed, the same 200 runs as a 20-point sweep through
# tools/sweep.py on a local scheduler and two workers (20 shards): Dask's
# overhead per shard beside the local --jobs 2 run of that sweep.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seeds=200 repeats=3 json="bench_sweep.json"
source "$root/deploy/lib.sh"
parse_options 2,8 "seeds repeats json" "$@"
[[ "$seeds" =~ ^[1-9][0-9]*$ && "$repeats" =~ ^[1-9][0-9]?$ ]] || { echo "bench_sweep.sh: --seeds and --repeats expect counts" >&2; exit 2; }
"$root/tools/setup.sh"; "$root/tools/build.sh" >/dev/null
bin="${BUILD_DIR:-$root/build}/quadsim"
cores=$(nproc)
jobs_list=$(printf '%s\n' 1 2 "$cores" | sort -nu | tr '\n' ' ')
rows=""
for r in $(seq 1 "$repeats"); do
  for j in $jobs_list; do
    t0=$(date +%s.%N)
    "$bin" --scenario figure8 --seeds "1..$seeds" --jobs "$j" > /dev/null
    t1=$(date +%s.%N)
    rows+="$j $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f", b - a }')"$'\n'
    echo "repeat $r, --jobs $j: $(tail -1 <<<"${rows%$'\n'}" | cut -d' ' -f2) s" >&2
  done
done
dask_json=""
if /usr/bin/python3 -c "import distributed" 2>/dev/null && [ -x /usr/bin/dask ]; then
  source "$root/tools/dask_local.sh"
  dwork=$(mktemp -d /tmp/quad_bench_dask.XXXXXX)
  trap 'dask_local_stop; rm -rf "$dwork"' EXIT
  sweep=(--scenario figure8 --sweep gains.attitude.tau1=300:700:20 --seeds 1..10)
  if dask_local_start "$dwork" 2; then
    t0=$(date +%s.%N); "$bin" "${sweep[@]}" --jobs 2 --out "$dwork/local" > /dev/null 2>&1; t1=$(date +%s.%N)
    /usr/bin/python3 "$root/tools/sweep.py" --scheduler "$DASK_SCHEDULER" --quadsim "$bin" --shard-points 1 \
      --timing "$dwork/timing.json" --out "$dwork/dask" -- "${sweep[@]}" >&2
    cmp -s "$dwork/local/sweep.csv" "$dwork/dask/sweep.csv" || { echo "bench_sweep.sh: Dask's sweep.csv differs from the local run" >&2; exit 1; }
    dask_json="$dwork/timing.json"
    local_s=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f", b - a }')
  else
    echo "bench_sweep.sh: the local Dask workers did not register; no Dask figures" >&2
  fi
fi
python3 - "$json" "$seeds" "$cores" "$dask_json" "${local_s:-0}" <<PY
import json, statistics, sys, subprocess
out, seeds, cores = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
walls = {}
for line in """$rows""".strip().split("\n"):
    j, t = line.split()
    walls.setdefault(int(j), []).append(float(t))
sim_s = seeds * 50.0
res = {"seeds": seeds, "scenario_s": 50.0, "cores": cores, "jobs": {}}
for j in sorted(walls):
    w = statistics.median(walls[j])
    res["jobs"][str(j)] = {"wall_s_median": w, "wall_s": walls[j], "aggregate_x": sim_s / w}
    print(f"--jobs {j}: {w:.2f} s for {seeds} x 50 s of figure8: {sim_s / w:.0f}x real time in aggregate")
one = res["jobs"]["1"]["wall_s_median"]
for j in sorted(walls):
    if j > 1:
        res["jobs"][str(j)]["scaling"] = one / res["jobs"][str(j)]["wall_s_median"]
        print(f"scaling 1 -> {j} threads: {res['jobs'][str(j)]['scaling']:.2f}x")
if sys.argv[4]:
    d = json.load(open(sys.argv[4]))
    d["local_jobs2_wall_s"] = float(sys.argv[5])
    d["shard_s_median"] = statistics.median(d.pop("shard_s"))
    res["dask"] = d
    print(f"Dask, {d['shards']} shards on {d['workers']} local workers: {d['wall_s']:.2f} s against {d['local_jobs2_wall_s']:.2f} s "
          f"for quadsim --jobs 2; overhead {d['overhead_per_shard_s'] * 1e3:.0f} ms per shard (quadsim {d['shard_s_median'] * 1e3:.0f} ms), "
          f"client connect {d['connect_s']:.2f} s")
res["commit"] = subprocess.run(["git", "-C", "$root", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
json.dump(res, open(out, "w"), indent=1)
print("wrote", out)
PY
