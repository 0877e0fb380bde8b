#!/usr/bin/env bash
# quadsim speed benchmark: figure8 (50 s at 1 kHz control and plant), run
# --runs times (default 11) with noise on and off; prints and writes (--json
# FILE, default bench_quadsim.json) the median, min and max real-time factor.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs=11 json="bench_quadsim.json"
source "$root/deploy/lib.sh"
parse_options 2,4 "runs json" "$@"
"$root/tools/setup.sh"; "$root/tools/build.sh" >/dev/null
bin="${BUILD_DIR:-$root/build}/quadsim"
out=$(for noise in on off; do
  for i in $(seq 1 "$runs"); do
    echo "$noise $("$bin" --noise "$noise" --quiet | awk '{print $NF}' | tr -d x)"
  done
done)
python3 - "$json" <<PY
import json, statistics, sys
rows = """$out""".split("\n")
res = {}
for noise in ("on", "off"):
    v = [float(r.split()[1]) for r in rows if r.startswith(noise + " ")]
    res["noise_" + noise] = {"median_x": statistics.median(v), "min_x": min(v), "max_x": max(v), "runs": len(v)}
    print("figure8 50 s, noise %-3s: median %.0fx real time (min %.0fx, max %.0fx, %d runs)" % (noise, statistics.median(v), min(v), max(v), len(v)))
json.dump(res, open(sys.argv[1], "w"), indent=2)
print("wrote " + sys.argv[1])
PY
