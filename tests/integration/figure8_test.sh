#!/usr/bin/env bash
# figure8 (shortened to 18 s, it includes the t = 10 s velocity jump) across all
# processes in real time, against quadsim on the same profile: no process
# crashes, and the distributed tracking RMSE is within a factor 3 of quadsim's
# (the distributed penalty, docs/results/). It flies unpinned (runtime.cpus=none:
# the scheduler's choice); the other flights use the profiles' placement.
source "$(dirname "$0")/lib.sh"
fly_and_check() {
  "$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 18 \
      --set runtime.cpus=none --set placement.position=none --set placement.trajectory=none --set placement.recorder=none
  wait_flight_end 18.5
  "$root/deploy/down.sh" "$run" >/dev/null
  "$bin/quad-report" "$run" --out "$run/report" >/dev/null || fail "quad-report failed"
  [ -s "$run/report/report.md" ] && [ -s "$run/report/plots/path_xy.png" ] || fail "no report or plots"
  "$bin/quadsim" --profile "$root/deploy/profiles/default.yaml" --duration 18 --out "$run/inprocess" >/dev/null
  check_rc=0
  python3 - "$run" <<'PY' || check_rc=$?
import json, math, sys
run = sys.argv[1]
d = json.load(open(f"{run}/summary.json")); q = json.load(open(f"{run}/inprocess/summary.json"))
norm = lambda s: math.sqrt(sum(v * v for v in s["tracking"]["rmse_m"].values()))
penalty = norm(d) / norm(q)
print(f"distributed RMSE {1e3*norm(d):.2f} mm, quadsim {1e3*norm(q):.2f} mm, penalty {penalty:.2f}, verdicts {d['verdict']} / {q['verdict']}")
if d["verdict"] == "no_data":
    print("no state in the window"); sys.exit(1)
if d["verdict"] == "diverged":
    print("distributed flight diverged"); sys.exit(3)
assert penalty < 3.0, f"distributed penalty {penalty:.2f} >= 3"
# The report, computed afterwards from recording.mcap (samples ordered by
# sim_time), agrees with the recorder's live figures (arrival order) to within
# 15 % or 0.2 mm: the alignment of the 100 Hz reference differs slightly.
rep = json.load(open(f"{run}/report/summary.json"))
for k in ("x", "y", "z"):
    a, b = d["tracking"]["rmse_m"][k], rep["tracking"]["rmse_m"][k]
    assert abs(a - b) <= 0.15 * max(a, b) + 2e-4, f"report rmse {k} {b} vs recorder {a}"
print("ok: quad-report from recording.mcap agrees with the recorder's live RMSE:", rep["tracking"]["rmse_m"], d["tracking"]["rmse_m"])
PY
  return "$check_rc"
}
rc=0
fly_and_check || rc=$?
[ "$rc" -eq 0 ] || fail "figure8 check failed (rc $rc)"
