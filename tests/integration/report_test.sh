#!/usr/bin/env bash
# One report path for both modes: quadsim writes recording.mcap in the
# recorder's layout, and quad-report computed from it reproduces quadsim's own
# summary numbers (tracking, observer, effort, verdict).
source "$(dirname "$0")/lib.sh"
for scenario in square figure8; do
  "$bin/quadsim" --scenario "$scenario" --duration 15 --out "$run/$scenario" >/dev/null || fail "quadsim $scenario"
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
# The recording now carries what true_state carries (one conversion layer):
# acceleration and the failsafe mode, as the plant publishes them.
python3 - "$run/figure8/report/data/true_state.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert rows and all(r["failsafe"] == "0" for r in rows), "failsafe column missing or not normal"
print(f"ok   quadsim's recording: {len(rows)} true_state rows with the failsafe mode")
PY
# No data is its own verdict: a recording cut before its first chunk has no
# readable message; quad-report says so and exits 1 (not "diverged").
python3 - "$run/figure8/recording.mcap" "$run/empty.mcap" <<'PY'
import struct, sys
b = open(sys.argv[1], "rb").read()
i = 8
while b[i] != 0x06:                  # walk the records to the first chunk
    i += 9 + struct.unpack_from("<Q", b, i + 1)[0]
open(sys.argv[2], "wb").write(b[:i])
PY
set +e; out=$("$bin/quad-report" "$run/empty.mcap" --out "$run/empty" --no-plots 2>&1); rc=$?; set -e
[ "$rc" = 1 ] && grep -q "no readable messages" <<<"$out" || fail "empty recording: rc $rc, $out"
python3 -c 'import json,sys; v=json.load(open(sys.argv[1]))["verdict"]; assert v == "no_data", v' "$run/empty/summary.json" ||
  fail "empty recording: verdict is not no_data"
echo "ok   empty recording -> exit 1, verdict no_data"
