#!/usr/bin/env bash
# Start every component in the background.
#   deploy/up.sh [--profile FILE] [--out RUN_DIR] [--domain N] [--standby]
#                [--scenario NAME] [--controller LAW] [--duration S] [--set key=value]...
#                [--restart always|on-failure|never]   (every component's supervisor.policy)
#                [--secure [--security-dir DIR]]   DDS-Security (README "Security"); the profile
#                key runtime.security.enabled does the same. Certificates: deploy/security/make_certs.sh,
#                made on first use into DIR (default $QUAD_SECURITY_DIR or runs/security).
# Logs go to RUN_DIR/logs/, pid files to RUN_DIR/pids/; runs/current points at
# the newest run folder (deploy/status.sh and deploy/down.sh default to it).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
bin="${BUILD_DIR:-$root/build}"
profile="$root/deploy/profiles/default.yaml"
out="" domain="${QUAD_DOMAIN_ID:-}" standby=0 sets=() secure=0 security_dir="${QUAD_SECURITY_DIR:-$root/runs/security}" own_dir=0
while [ $# -gt 0 ]; do
  case "$1" in
    --profile) profile="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --standby) standby=1; shift ;;
    --secure) secure=1; shift ;;
    --security-dir) secure=1; security_dir="$2"; own_dir=1; shift 2 ;;
    --scenario) sets+=(--set "scenario.name=$2"); shift 2 ;;
    --controller) sets+=(--set "controller.attitude=$2" --set "controller.position=$2"); shift 2 ;;
    --duration) sets+=(--set "scenario.duration_s=$2"); shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    --restart) for c in plant sensors observer trajectory position attitude recorder probe; do sets+=(--set "supervisor.policy.$c=$2"); done; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "up.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[ -f "$profile" ] || { echo "up.sh: profile '$profile' not found" >&2; exit 2; }
# A standby pair: a restarted controller rejoins beside its live partner, its
# start-up below the flying stack (runtime.standby_pair, README "Supervisor").
[ "$standby" = 1 ] && sets+=(--set runtime.standby_pair=true)
for exe in quad-supervise quad-probe quad-plant quad-sensors quad-observer quad-trajectory quad-position quad-attitude quad-recorder quadctl; do
  [ -x "$bin/$exe" ] || { echo "up.sh: $bin/$exe missing: build first (tools/build.sh)" >&2; exit 2; }
done
domain="${domain:-$(( ($$ % 200) + 20 ))}"
out="${out:-$root/runs/$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$out/logs" "$out/pids"
# Validate the profile once, with a clear message, before starting anything.
"$bin/quadsim" --profile "$profile" "${sets[@]}" --dump-profile > "$out/profile.yaml" 2>"$out/logs/validate.log" || { cat "$out/logs/validate.log" >&2; exit 2; }
# runtime.security.enabled in the profile means --secure.
security_key() { awk -v k="$1" '/^  security:/ {s = 1; next} s && $1 == k ":" {print $2; exit} s && !/^    / {exit}' "$out/profile.yaml" | tr -d '"'; }
[ "$(security_key enabled)" = true ] && secure=1
# A folder named by the profile (runtime.security.dir) is used as made, like --security-dir.
if [ "$own_dir" = 0 ] && [ -n "$(security_key dir)" ]; then security_dir="$(security_key dir)"; own_dir=1; fi
if [ "$secure" = 1 ]; then
  # Certificates for every identity of deploy/security/access.table, made on
  # first use (outside git) and remade when the table changed or they near
  # expiry; a folder given with --security-dir is used as made (its own table),
  # and made only when empty. Each component checks its own files at start-up.
  if [ "$own_dir" = 0 ] || [ ! -f "$security_dir/made_from" ]; then
    "$root/deploy/security/make_certs.sh" --dir "$security_dir" >"$out/logs/make_certs.log" 2>&1 || { cat "$out/logs/make_certs.log" >&2; exit 2; }
  fi
  security_dir="$(cd "$security_dir" && pwd)"
  sets+=(--set runtime.security.enabled=true --set "runtime.security.dir=$security_dir" --set "runtime.security.log_dir=$out/logs")
  "$bin/quadsim" --profile "$profile" "${sets[@]}" --dump-profile > "$out/profile.yaml" 2>"$out/logs/validate.log" || { cat "$out/logs/validate.log" >&2; exit 2; }
  echo "$security_dir" > "$out/security_dir"  # quadctl and deploy/status.sh use it: quadctl --security-dir "$(cat RUN/security_dir)"
fi
echo "$domain" > "$out/domain"
common=(--profile "$out/profile.yaml" --domain "$domain" --realtime)
mkdir -p "$out/cmd" "$out/supervisors"
# Every component runs under quad-supervise (README "Supervisor"): its restart
# policy is the profile's supervisor.policy.<component>. pids/NAME.pid names
# the component's process (the supervisor rewrites it on a restart),
# supervisors/NAME.pid its supervisor; supervisor.jsonl logs starts, exits
# and restarts.
start() {  # name component executable args...   (deploy/restart.sh NAME replays RUN_DIR/cmd/NAME)
  local name="$1" component="$2"; shift 2
  local cmd=("$bin/quad-supervise" --profile "$out/profile.yaml" --component "$component" --name "$name" --run-dir "$out" -- "$@")
  printf '%q ' "${cmd[@]}" > "$out/cmd/$name"
  "${cmd[@]}" >"$out/logs/$name.log" 2>&1 &
  echo $! > "$out/supervisors/$name.pid"
}
# The recorder is not in the control loop: its threads (6 kHz of raw
# samples by UDP, compression) run below the loop's priority so that they
# never delay it on a shared CPU.
# The machine-stall probe first, above every thread of the stack (README
# "Attribution"); its DDS threads (health only) stay SCHED_OTHER.
start probe probe "$bin/quad-probe" "${common[@]}" --set runtime.rt_priority=99 --set runtime.dds_priority=0
start recorder recorder "$bin/quad-recorder" "${common[@]}" --set runtime.rt_priority=40 --set runtime.dds_priority=30 --out "$out"
start plant plant "$bin/quad-plant" "${common[@]}"
start sensors sensors "$bin/quad-sensors" "${common[@]}"
start observer observer "$bin/quad-observer" "${common[@]}"
start trajectory trajectory "$bin/quad-trajectory" "${common[@]}"
start position position "$bin/quad-position" "${common[@]}" --instance position
start attitude attitude "$bin/quad-attitude" "${common[@]}" --instance attitude
if [ "$standby" = 1 ]; then
  start position_b position "$bin/quad-position" "${common[@]}" --instance position_b --standby
  start attitude_b attitude "$bin/quad-attitude" "${common[@]}" --instance attitude_b --standby
fi
mkdir -p "$root/runs"
ln -sfn "$out" "$root/runs/current"
# Each supervisor writes its component's pid file at once; then every
# component must still be running after 0.5 s (a bad flag or profile exits at
# start-up, with code 2, which no policy restarts).
for f in "$out"/supervisors/*.pid; do
  name=$(basename "$f" .pid)
  for i in $(seq 1 100); do [ -f "$out/pids/$name.pid" ] && break; sleep 0.01; done
done
sleep 0.5
for f in "$out"/supervisors/*.pid; do
  name=$(basename "$f" .pid)
  if [ ! -f "$out/pids/$name.pid" ] || ! alive "$(cat "$out/pids/$name.pid")" || grep -q "\"$name\", \"event\": \"restart\"" "$out/supervisor.jsonl" 2>/dev/null; then
    echo "up.sh: $name exited at start-up:" >&2; tail -5 "$out/logs/$name.log" >&2
    "$root/deploy/down.sh" "$out" >/dev/null 2>&1 || true
    exit 1
  fi
done
echo "up: $(ls "$out"/pids | wc -l) components on domain $domain$([ "$secure" = 1 ] && echo ", DDS-Security ($security_dir)"), run folder $out"
