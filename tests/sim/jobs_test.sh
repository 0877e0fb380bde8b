#!/usr/bin/env bash
# quadsim --jobs: a Monte Carlo over 20 seeds (two laws) gives byte-identical
# output and comparison.json on 1, 2 and 3 threads (3: more than the cores);
# a bad thread count exits 2 naming the option; Ctrl-C ends a long batch with
# the runs done printed and exit 130.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
for j in 1 2 3; do
  mkdir -p "$work/j$j"
  (cd "$work/j$j" && "$bin" --scenario figure8 --duration 14 --controllers stntsmc,pid --seeds 1..20 --jobs "$j" --out out \
     > stdout.txt 2> stderr.txt) || fail "--jobs $j: exit $? ($(cat "$work/j$j/stderr.txt"))"
done
for j in 2 3; do
  cmp "$work/j1/stdout.txt" "$work/j$j/stdout.txt" || fail "--jobs $j prints other figures than --jobs 1"
  cmp "$work/j1/out/comparison.json" "$work/j$j/out/comparison.json" || fail "--jobs $j writes another comparison.json"
done
grep -q "okx20" "$work/j1/stdout.txt" || fail "not 20 runs per law: $(cat "$work/j1/stdout.txt")"
echo "ok   --jobs 1, 2, 3: the same output and comparison.json, byte for byte (20 seeds x 2 laws)"
for bad in 0 -1 x ""; do
  out=$("$bin" --seeds 1..2 --jobs "$bad" 2>&1); rc=$?
  [ "$rc" = 2 ] && grep -q -- "--jobs expects" <<<"$out" || fail "--jobs '$bad': exit $rc, $(head -1 <<<"$out")"
done
echo "ok   a bad --jobs exits 2 naming the option"
"$bin" --scenario figure8 --seeds 1..2000 --jobs 2 > "$work/int.txt" 2> "$work/int.err" &
pid=$!
for _ in $(seq 1 100); do grep -q "runs/s" "$work/int.err" 2>/dev/null && break; sleep 0.1; done
kill -INT "$pid"
wait "$pid"; rc=$?
[ "$rc" = 130 ] || fail "Ctrl-C: exit $rc, expected 130"
grep -q "interrupted: [0-9]* of 2000 runs done" "$work/int.txt" || fail "Ctrl-C: no account of the runs done: $(cat "$work/int.txt")"
grep -q "mean" "$work/int.txt" || fail "Ctrl-C: the runs done were not reduced"
echo "ok   Ctrl-C: progress seen ($(tail -1 "$work/int.err")), stopped with $(grep -o 'interrupted: [0-9]* of 2000' "$work/int.txt"), exit 130"
# A fleet (quadsim --vehicles): the same rows, fleet line and files for any thread count.
for j in 1 2; do
  mkdir -p "$work/f$j"
  (cd "$work/f$j" && "$bin" --vehicles 5 --duration 14 --jobs "$j" --out out > stdout.txt 2> stderr.txt) ||
    fail "--vehicles 5 --jobs $j: exit $? ($(cat "$work/f$j/stderr.txt"))"
  grep -v "^  speed" "$work/f$j/stdout.txt" > "$work/f$j/table.txt"  # the wall time differs
done
cmp "$work/f1/table.txt" "$work/f2/table.txt" || fail "--vehicles 5: --jobs 2 prints another fleet than --jobs 1"
cmp "$work/f1/out/summary.json" "$work/f2/out/summary.json" || fail "--vehicles 5: --jobs 2 writes another summary.json"
for v in v1 v2 v3 v4 v5; do
  cmp "$work/f1/out/vehicles/$v/summary.json" "$work/f2/out/vehicles/$v/summary.json" || fail "vehicle $v: another summary.json on 2 threads"
done
python3 - "$work/f1/out/summary.json" <<'PY' || exit 1
import json, sys
s = json.load(open(sys.argv[1]))
f = s["fleet"]
assert f["vehicles"] == 5 and [v["seed"] for v in s["vehicles"]] == [1, 2, 3, 4, 5], s["vehicles"]
assert 2.5 < f["min_separation_m"] < 3.5, f  # the grid's 3 m, less the tracking errors
assert f["formation_error_max_m"] < 0.05 and not f["separation_events"] and s["verdict"] == "ok", f
PY
echo "ok   --vehicles 5 on 1 and 2 threads: the same table, fleet summary and vehicles' summaries, byte for byte"
# The separation failsafe in quadsim: take-off paths that cross, held as
# quad-fleet holds them (the same on 1 and 3 threads), or only reported.
crossing=(--scenario hover --duration 10 --set fleet.min_separation_m=5
          --set "fleet.vehicles=[{name: v1, start_m: [6, 0], offset_m: [0, 0]}, {name: v2, start_m: [0, 0], offset_m: [6, 0]}, {name: v3, start_m: [0, 12], offset_m: [0, 12]}]")
for run in hold:1 hold:3 report:1; do
  mkdir -p "$work/x_${run%%:*}${run#*:}"
  "$bin" "${crossing[@]}" --set "fleet.separation_action=${run%%:*}" --jobs "${run#*:}" --out "$work/x_${run%%:*}${run#*:}/out" \
    > "$work/x_${run%%:*}${run#*:}/stdout.txt" 2>&1
  rc=$?; [ "$rc" = 1 ] || fail "the crossing fleet ($run): exit $rc, expected 1 (verdict separation): $(cat "$work/x_${run%%:*}${run#*:}/stdout.txt")"
done
cmp "$work/x_hold1/out/summary.json" "$work/x_hold3/out/summary.json" || fail "the held fleet: another summary.json on 3 threads"
python3 - "$work" <<'PY' || exit 1
import json, sys
w = sys.argv[1]
held, free = (json.load(open(f"{w}/x_{k}/out/summary.json")) for k in ("hold1", "report1"))
events = json.load(open(f"{w}/x_hold1/out/vehicles/v1/summary.json")).get("events", [])
assert held["verdict"] == "separation" and held["fleet"]["min_separation_m"] > 4.0, held["fleet"]
assert held["fleet"]["held"] == ["v1", "v2"] and free["fleet"]["held"] == [], (held["fleet"]["held"], free["fleet"]["held"])
assert free["fleet"]["min_separation_m"] < 0.5, free["fleet"]
assert any("holding at" in e for e in events), events
assert not any("holding at" in e for e in json.load(open(f"{w}/x_hold1/out/vehicles/v3/summary.json")).get("events", []))
print(f"ok   the separation failsafe in quadsim: crossing paths held {held['fleet']['min_separation_m']:.3f} m apart "
      f"(bound 5 m; reported only: {free['fleet']['min_separation_m']:.3f} m), v3 far away not held, the same on 3 threads")
PY
grep -q "failsafe    hold: 2 vehicles held" "$work/x_hold1/stdout.txt" || fail "quadsim printed no failsafe line: $(cat "$work/x_hold1/stdout.txt")"
out=$("$bin" --vehicles 3 --set fleet.spacing_m=0.5 2>&1); rc=$?
[ "$rc" = 2 ] && grep -q "start 0.5 m apart" <<<"$out" || fail "a fleet closer than its bound: exit $rc, $out"
echo "ok   a grid closer than fleet.min_separation_m exits 2 naming the two vehicles"
