#!/usr/bin/env bash
# The README's first command: set up, build, fly the default scenario
# (figure8, DO-STNTSMC, practical form, sensor noise on) across all processes
# in real time, stop, print the summary and write runs/<id>/.
#   deploy/demo.sh [--scenario NAME] [--controller LAW] [--duration S] [--out DIR]
#                  [--inprocess]   (quadsim only, no DDS)
#                  [--secure]      DDS-Security (docs/security.md; certificates made on first use)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
scenario=figure8 controller=stntsmc duration=50 out="" inprocess=0 secure=0
parse_options 2,8 "scenario controller duration out inprocess! secure!" "$@"
secure_opt=(); [ "$secure" = 1 ] && secure_opt=(--secure)
"$root/tools/setup.sh"
if [ "$(id -u)" -ne 0 ] && [ "$(ulimit -r)" != unlimited ] && [ "$(ulimit -r)" -lt 99 ]; then
  echo "demo.sh: not root and no rtprio limit of 99: the stack flies without SCHED_FIFO and locked memory" >&2
  echo "         (its timing figures will show it; run as root, or raise rtprio and memlock in limits.conf)" >&2
fi
echo "== build (the first one takes ~5 min on 2 cores; ninja's [n/N] is its progress)"
"$root/tools/build.sh"
bin="${BUILD_DIR:-$root/build}"
out="${out:-$root/runs/$(date +%Y%m%d-%H%M%S)-$scenario-$controller}"
mkdir -p "$out"
profile="$root/deploy/profiles/default.yaml"
sets=(--scenario "$scenario" --controller "$controller" --duration "$duration")

if [ "$inprocess" = 1 ]; then
  "$bin/quadsim" --profile "$profile" "${sets[@]}" --out "$out"
  exit $?
fi

"$bin/quadsim" --profile "$profile" "${sets[@]}" --dump-profile >/dev/null  # clear error on bad input
# The live view on its usual port, or any free one when that is taken (docs/live-view.md).
bridge_port=8765
(exec 3<>/dev/tcp/127.0.0.1/$bridge_port) 2>/dev/null && bridge_port=0
"$root/deploy/up.sh" --profile "$profile" --out "$out" "${sets[@]}" "${secure_opt[@]}" --bridge "$bridge_port"
cleanup() { "$root/deploy/down.sh" "$out" >/dev/null 2>&1 || true; }
trap cleanup EXIT INT TERM
echo "flying $scenario with $controller for $duration s of sim time$([ "$secure" = 1 ] && echo " with DDS-Security") (live status every second):"
if [ -s "$out/bridge_url" ]; then
  read -r url < "$out/bridge_url"; host=${url#http://}
  echo "  watch it live: $url in a browser, or ws://${host%%/*} in the Foxglove app (docs/live-view.md)"
fi
# The watch below starts no process while the stack flies (deploy/lib.sh:
# on this kernel a fork holds the real-time threads of its CPU).
duration_ms=$(awk -v d="$duration" 'BEGIN { printf "%d", d * 1000 }')
deadline=$(( EPOCHSECONDS + duration_ms / 1000 + 30 ))
exec {recorder_log}< "$out/logs/recorder.log"
tail_line=""
while :; do
  pause 1
  tail_follow "$recorder_log" "sim "
  line=${tail_line#*\[info\] }
  [ -n "$line" ] && printf '\r  %s   ' "$line"
  # To the scenario's end: the status snapshot below starts a process (quadctl).
  if status_sim_ms "$line"; then (( REPLY >= duration_ms )) && break; fi
  for f in "$out"/pids/*.pid; do
    read -r pid < "$f" || continue
    alive "$pid" || { echo; echo "demo.sh: $(basename "$f" .pid) died; see $out/logs/" >&2; exit 1; }
  done
  (( EPOCHSECONDS < deadline )) || { echo; echo "demo.sh: the flight did not reach t=$duration s in time" >&2; exit 1; }
done
echo
"$root/deploy/status.sh" "$out" > "$out/logs/status_at_end.txt" 2>&1 || true
trap - EXIT INT TERM
"$root/deploy/down.sh" "$out" >/dev/null
cp "$profile" "$out/profile_source.yaml"
"$bin/quad-report" "$out" >/dev/null || echo "demo.sh: quad-report failed (see above); the recorder's summary.json is kept" >&2
/usr/bin/python3 "$root/tools/print_summary.py" "$out/summary.json"
echo "run folder: $out  (report: $out/report.md, plots: $out/plots/, recording: $out/recording.mcap)"
