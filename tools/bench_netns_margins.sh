#!/usr/bin/env bash
# The link-margin study's points flown across the netns deployment (docs/hosts-and-links.md#two-hosts-in-network-namespaces; the quadsim study is `quadsim --link-margins`). For each
# point LAW:SPEC (SPEC in netem's syntax, each direction, e.g. "delay 9ms") it
# flies figure8 with the law on vehicle and ground hosts joined by the veth and
# quad-link, and the same point in quadsim (--netem SPEC); prints a table and
# writes JSON (--json FILE, default bench_netns_margins.json): verdict and
# RMSE of both, the setpoints' measured latency across the link, the probe's
# p99 (this VM's state during the flight).
#   sudo tools/bench_netns_margins.sh [--seconds S (40)] [--json F] [--point "LAW:SPEC"]...
# Without --point: stntsmc at 5, 9 and 14 ms one-way (quadsim margin 10 ms), pid at 40 ms (47 ms).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
seconds=40 json="bench_netns_margins.json" points=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --json) json="$2"; shift 2 ;;
    --point) points+=("$2"); shift 2 ;;
    -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench_netns_margins.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[[ "$seconds" =~ ^[1-9][0-9]*$ ]] && [ "$seconds" -ge 20 ] || { echo "bench_netns_margins.sh: --seconds expects an integer >= 20" >&2; exit 2; }
[ "$(id -u)" = 0 ] || { echo "bench_netns_margins.sh: needs root (network namespaces)" >&2; exit 2; }
[ ${#points[@]} -gt 0 ] || points=("stntsmc:delay 5ms" "stntsmc:delay 9ms" "stntsmc:delay 14ms" "pid:delay 40ms")
for pt in "${points[@]}"; do
  law="${pt%%:*}"
  case "$law" in stntsmc|ntsmc|pid) ;; *) echo "bench_netns_margins.sh: point '$pt': law must be stntsmc, ntsmc or pid" >&2; exit 2 ;; esac
  [ "$law" != "$pt" ] || { echo "bench_netns_margins.sh: point '$pt' is not LAW:SPEC" >&2; exit 2; }
done
bin="${BUILD_DIR:-$root/build}"
[ -x "$bin/quad-link" ] || { echo "bench_netns_margins.sh: $bin/quad-link not built (tools/setup.sh, tools/build.sh)" >&2; exit 2; }
work=$(mktemp -d /tmp/quad_margins.XXXXXX)
trap 'for d in "$work"/*/; do "$root/deploy/down.sh" "$d" >/dev/null 2>&1 || true; done' EXIT
profile="$root/deploy/profiles/default.yaml"
i=0
for pt in "${points[@]}"; do
  law="${pt%%:*}" spec="${pt#*:}"
  i=$((i + 1)); out="$work/p$i"
  laws=(--set "controller.attitude=$law" --set "controller.position=$law")
  echo "bench_netns_margins: point $i/${#points[@]}: $law, link \"$spec\" ($seconds s figure8)" >&2
  # The quadsim point first: its verdict is what the flight is compared with.
  "$bin/quadsim" --profile "$profile" --duration "$seconds" --set "scenario.window_s=[10,$seconds]" "${laws[@]}" \
      --netem "$spec" --out "$out/quadsim" --quiet >/dev/null 2>&1 || true
  "$root/deploy/up.sh" --profile "$profile" --out "$out" --duration "$seconds" --set "scenario.window_s=[10,$seconds]" \
      "${laws[@]}" --netns --netem "$spec" >/dev/null
  started=$(date +%s)
  while [ $(( $(date +%s) - started )) -lt $(( seconds + 5 )) ]; do
    sleep 2
    printf '  t+%3ds: %s\n' "$(( $(date +%s) - started ))" "$(tail -c 400 "$out/logs/recorder.log" 2>/dev/null | tr '\r' '\n' | grep -a 'sim ' | tail -1 | sed 's/.*\] //')" >&2
    grep -qa "wrote .*summary.json" "$out/logs/recorder.log" 2>/dev/null && break
  done
  "$root/deploy/down.sh" "$out" >/dev/null
  printf '%s\n%s\n' "$law" "$spec" > "$out/point.txt"
done
python3 - "$work" "$json" "${#points[@]}" <<'PY'
import json, math, os, sys
work, out, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
norm = lambda s: 1e3 * math.sqrt(sum(v * v for v in s["tracking"]["rmse_m"].values()))
rows = []
for i in range(1, n + 1):
    d = f"{work}/p{i}"
    law, spec = open(f"{d}/point.txt").read().splitlines()[:2]
    row = {"law": law, "netem": spec}
    try:
        s = json.load(open(f"{d}/summary.json"))
        sp = s.get("latency_us", {}).get("quad/position/attitude_setpoint", {})
        row.update({"netns_verdict": s["verdict"], "netns_rmse_mm": round(norm(s), 2),
                    "setpoint_latency_p50_us": sp.get("p50"), "setpoint_latency_p99_us": sp.get("p99"),
                    "probe_p99_us": s.get("machine", {}).get("stall_p99_us")})
    except (OSError, KeyError, ValueError) as e:
        row.update({"netns_verdict": "no_summary", "error": str(e)})
    try:
        q = json.load(open(f"{d}/quadsim/summary.json"))
        row.update({"quadsim_verdict": q["verdict"], "quadsim_rmse_mm": round(norm(q), 2)})
    except (OSError, KeyError, ValueError) as e:
        row.update({"quadsim_verdict": "no_summary"})
    row["agree"] = (row.get("netns_verdict") == "ok") == (row.get("quadsim_verdict") == "ok")
    rows.append(row)
json.dump({"scenario": "figure8", "points": rows}, open(out, "w"), indent=2)
print(f"{'law':8} {'link':22} {'quadsim':>24} {'netns':>24} {'setpoint p50/p99 [us]':>22} {'probe p99':>10}  agree")
for r in rows:
    q = f"{r.get('quadsim_verdict')} {r.get('quadsim_rmse_mm', float('nan')):.1f} mm"
    d = f"{r.get('netns_verdict')} {r.get('netns_rmse_mm', float('nan')):.1f} mm"
    lat = f"{r.get('setpoint_latency_p50_us') or 0:.0f} / {r.get('setpoint_latency_p99_us') or 0:.0f}"
    print(f"{r['law']:8} {r['netem']:22} {q:>24} {d:>24} {lat:>22} {r.get('probe_p99_us') or 0:>10.0f}  {'yes' if r['agree'] else 'NO'}")
print(f"wrote {out}")
PY
