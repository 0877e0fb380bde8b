#!/usr/bin/env bash
# quadsim --sweep / --sample: a 2-key grid writes exactly points x seeds rows,
# the same bytes on 1 and 2 threads, and a point's means match a separate
# run of that point; a Latin hypercube puts one point in each stratum of
# every key; bad keys, ranges and counts exit 2 naming the key; plot_sweep.py
# draws the grid's heat map.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
base=(--scenario figure8 --duration 14 --seeds 1..2)
grid=(--sweep gains.attitude.tau1=300:700:3 --sweep observer.output_lpf_hz=5,20)
"$bin" "${base[@]}" "${grid[@]}" --jobs 1 --out "$work/j1" > "$work/j1.txt" || fail "grid: exit $?"
"$bin" "${base[@]}" "${grid[@]}" --jobs 2 --out "$work/j2" > /dev/null || fail "grid --jobs 2: exit $?"
cmp "$work/j1/sweep.csv" "$work/j2/sweep.csv" || fail "sweep.csv differs between --jobs 1 and 2"
cmp "$work/j1/sweep_points.csv" "$work/j2/sweep_points.csv" || fail "sweep_points.csv differs between --jobs 1 and 2"
python3 - "$work" "$bin" <<'PY' || exit 1
import csv, json, subprocess, sys
work, bin_ = sys.argv[1], sys.argv[2]
rows = list(csv.DictReader(open(f"{work}/j1/sweep.csv")))
points = list(csv.DictReader(open(f"{work}/j1/sweep_points.csv")))
assert len(rows) == 3 * 2 * 2, f"{len(rows)} rows, expected 12 (3 x 2 points x 2 seeds)"
assert len(points) == 6, f"{len(points)} points, expected 6"
assert sorted({(r["gains.attitude.tau1"], r["observer.output_lpf_hz"]) for r in rows}) == sorted(
    {(t, l) for t in ("300", "500", "700") for l in ("5", "20")}), "not the grid's points"
p = next(x for x in points if x["gains.attitude.tau1"] == "500" and x["observer.output_lpf_hz"] == "20")
subprocess.run([bin_, "--scenario", "figure8", "--duration", "14", "--seeds", "1..2", "--set", "gains.attitude.tau1=500",
                "--set", "observer.output_lpf_hz=20", "--out", f"{work}/alone"], check=True, stdout=subprocess.DEVNULL)
alone = json.load(open(f"{work}/alone/comparison.json"))["results"][0]["mean"]
for axis in "xyz":
    a, b = float(p[f"rmse_{axis}_mean_m"]), alone[f"rmse_{axis}_m"]
    assert abs(a - b) <= 1e-7 * max(abs(b), 1e-12), f"rmse {axis}: sweep {a} against a separate run {b}"
print("ok   grid: 12 rows (3 x 2 points x 2 seeds), the same bytes on 1 and 2 threads, a point's means = a separate run's")
PY
"$bin" --scenario figure8 --duration 12 --seeds 1..1 --sweep gains.attitude.tau1=300:700 --sweep scenario.kmax_trans=0:0.5 \
  --sample 5 --out "$work/lhs" > /dev/null || fail "--sample: exit $?"
python3 - "$work" <<'PY' || exit 1
import csv, sys
rows = list(csv.DictReader(open(f"{sys.argv[1]}/lhs/sweep.csv")))
assert len(rows) == 5, f"{len(rows)} rows, expected 5"
for key, lo, hi in (("gains.attitude.tau1", 300, 700), ("scenario.kmax_trans", 0, 0.5)):
    strata = sorted(int((float(r[key]) - lo) / (hi - lo) * 5) for r in rows)
    assert strata == [0, 1, 2, 3, 4], f"{key}: strata {strata}, expected one point in each"
print("ok   Latin hypercube: 5 points, one in each fifth of both ranges")
PY
expect2() {  # ARGS... ; the message must name $want
  local out rc
  out=$("$bin" --duration 5 "$@" 2>&1); rc=$?
  [ "$rc" = 2 ] && grep -q -- "$want" <<<"$out" || fail "$*: exit $rc, '$(head -1 <<<"$out")' (expected 2 naming $want)"
}
want=gains.attitude.tau9; expect2 --sweep gains.attitude.tau9=1:2:2
want=gains.attitude.tau1; expect2 --sweep gains.attitude.tau1=700:300:3
want=gains.attitude.tau1; expect2 --sweep gains.attitude.tau1=300:700:0
want=gains.attitude.tau1; expect2 --sweep gains.attitude.tau1=-5,10
want=scenario.name; expect2 --sweep scenario.name=1,2
want=--sample; expect2 --sample 4
want=--sample; expect2 --sweep gains.attitude.tau1=1,2 --sample 0
echo "ok   bad keys, empty ranges, n < 1, out-of-range values, a non-numeric key, --sample alone: exit 2 naming it"
if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
  /usr/bin/python3 "$root/tools/plot_sweep.py" "$work/j1" > /dev/null || fail "plot_sweep.py on the grid: exit $?"
  [ -s "$work/j1/plots/sweep_rmse_y_mean_m.png" ] || fail "plot_sweep.py wrote no heat map"
  /usr/bin/python3 "$root/tools/plot_sweep.py" "$work/j1" --metric nope > /dev/null 2>&1; rc=$?
  [ "$rc" = 2 ] || fail "plot_sweep.py with an unknown metric: exit $rc, expected 2"
  echo "ok   plot_sweep.py: a heat map of the grid; an unknown metric exits 2"
else
  echo "WAIVED: sweep_test: plot_sweep.py not run (no matplotlib; tools/setup.sh installs python3-matplotlib)"
  if [ -n "${QUAD_WAIVED_LOG:-}" ]; then echo "WAIVED: sweep_test: plot_sweep.py not run (no matplotlib)" >> "$QUAD_WAIVED_LOG"; fi
fi
