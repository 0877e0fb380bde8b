#!/usr/bin/env bash
# One report path for both modes: quadsim writes recording.mcap in the
# recorder's layout, and quad-report computed from it reproduces quadsim's own
# summary numbers (tracking, observer, effort, verdict).
source "$(dirname "$0")/lib.sh"
for scenario in square figure8; do
  "$bin/quadsim" --scenario "$scenario" --duration 25 --out "$run/$scenario" >/dev/null || fail "quadsim $scenario"
  "$bin/quad-report" "$run/$scenario" --out "$run/$scenario/report" >/dev/null || fail "quad-report $scenario"
  [ -s "$run/$scenario/report/report.md" ] && [ -s "$run/$scenario/report/plots/disturbances.png" ] || fail "no report/plots"
  python3 - "$run/$scenario" <<'PY'
import json, sys
d = sys.argv[1]
q = json.load(open(f"{d}/summary.json")); r = json.load(open(f"{d}/report/summary.json"))
assert r["mode"] == "inprocess", r["mode"]
def walk(a, b, path):
    if isinstance(a, dict):
        for k in a: walk(a[k], b[k], path + "." + k)
    else:
        assert abs(a - b) <= 1e-6 * max(abs(a), abs(b)) + 1e-12, f"{path}: quadsim {a} vs report {b}"
for key in ("tracking", "observer", "effort"):
    walk(q[key], r[key], key)
assert q["verdict"] == r["verdict"], (q["verdict"], r["verdict"])
print(f"ok   {q['scenario']}: report reproduces quadsim's summary (rmse {q['tracking']['rmse_m']}, verdict {q['verdict']})")
PY
done
