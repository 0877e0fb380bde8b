#!/usr/bin/env bash
# quadsim's Monte Carlo speed on 1, 2 and every core: --seeds 1..N figure8
# (50 s each) with --jobs J, --repeats times each (interleaved); prints and
# writes (--json FILE, default bench_sweep.json) the median wall time, the
# aggregate speed (simulated seconds per wall second) and the scaling ratios.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seeds=200 repeats=3 json="bench_sweep.json"
while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) seeds="$2"; shift 2 ;;
    --repeats) repeats="$2"; shift 2 ;;
    --json) json="$2"; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "bench_sweep.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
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
python3 - "$json" "$seeds" "$cores" <<PY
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
res["commit"] = subprocess.run(["git", "-C", "$root", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
json.dump(res, open(out, "w"), indent=1)
print("wrote", out)
PY
