#!/usr/bin/env bash
# Stop the components of a run cleanly: SIGTERM, then SIGKILL after a timeout.
#   deploy/down.sh [RUN_DIR] [--timeout S]     (default: runs/current, 5 s)
# The recorder stops first: its summary then holds the components' figures of
# the flight itself, not of the shutdown (deadlines fire as upstream processes go).
# A vehicle process, whose recorder is a thread of it, stops with the recorders.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
run="" timeout=5
while [ $# -gt 0 ]; do
  case "$1" in
    --timeout) timeout="$2"; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) run="$1"; shift ;;
  esac
done
run="${run:-$root/runs/current}"
stop_group() {  # pid files...
  local pids=() f pid
  for f in "$@"; do
    [ -f "$f" ] || continue
    read -r pid < "$f" || continue
    if alive "$pid"; then kill -TERM "$pid" 2>/dev/null && pids+=("$pid"); fi
  done
  # The rest of the stack may still fly (the recorder stops first): builtins
  # only while waiting (deploy/lib.sh).
  now_us; local deadline_us=$(( REPLY + timeout * 1000000 ))
  for pid in "${pids[@]}"; do
    while alive "$pid" && now_us && (( REPLY < deadline_us )); do pause 0.05; done
    if alive "$pid"; then echo "down.sh: pid $pid ignored SIGTERM, sending SIGKILL" >&2; kill -KILL "$pid" 2>/dev/null; fi
  done
  for f in "$@"; do [ -f "$f" ] && rm -f "$f"; done
}
shopt -s nullglob
if [ -f "$run/fleet" ]; then  # a fleet (up.sh --vehicles): every vehicle's stack
  # Every recorder first, while the whole fleet still flies: each summary then
  # holds its vehicle's flight, and no recorder sees the others' participants
  # leave (docs/fleet.md#limits).
  # The separation failsafe is not restarted from now on, and stops last: it
  # watches the fleet until every vehicle has stopped.
  [ -f "$run/supervisors/fleet.pid" ] && { pid=$(cat "$run/supervisors/fleet.pid"); alive "$pid" && kill -USR1 "$pid" 2>/dev/null; }
  recorders=()
  while read -r name; do
    v="$run/vehicles/$name"
    [ -f "$v/supervisors/recorder.pid" ] && { pid=$(cat "$v/supervisors/recorder.pid"); alive "$pid" && kill -USR1 "$pid" 2>/dev/null; }
    [ -f "$v/supervisors/vehicle.pid" ] && { pid=$(cat "$v/supervisors/vehicle.pid"); alive "$pid" && kill -USR1 "$pid" 2>/dev/null; }
    recorders+=("$v/pids/recorder.pid" "$v/pids/vehicle.pid")
  done < "$run/fleet"
  stop_group "${recorders[@]}"
  rc=0
  while read -r name; do
    [ -d "$run/vehicles/$name/pids" ] && { "$0" "$run/vehicles/$name" --timeout "$timeout" | sed "s/^down: /down: $name: /" || rc=1; }
  done < "$run/fleet"
  stop_group "$run/pids/fleet.pid" "$run/supervisors/fleet.pid"
  stop_group "$run/pids/discovery.pid"  # up.sh --discovery-server: after every participant
  echo "down: the fleet stopped ($run)"
  exit $rc
fi
[ -d "$run/pids" ] || { echo "down.sh: no pid files in '$run'" >&2; exit 1; }
# The supervisors first: no restarts from now on (SIGUSR1), then the components.
for f in "$run"/supervisors/*.pid; do
  pid=$(cat "$f"); alive "$pid" && kill -USR1 "$pid" 2>/dev/null
done
others=()
for f in "$run"/pids/*.pid; do case "$(basename "$f")" in recorder.pid|vehicle.pid|discovery.pid) ;; *) others+=("$f") ;; esac; done
stop_group "$run/pids/recorder.pid" "$run/pids/vehicle.pid"
stop_group "${others[@]}"
# Each supervisor exits with its component. One still alive had a child that
# started as down.sh began: SIGTERM to the supervisor forwards it to that child.
for f in "$run"/supervisors/*.pid; do
  pid=$(cat "$f")
  for i in $(seq 1 40); do alive "$pid" || break; sleep 0.05; done
  if alive "$pid"; then
    kill -TERM "$pid" 2>/dev/null
    for i in $(seq 1 $(( timeout * 20 ))); do alive "$pid" || break; sleep 0.05; done
    if alive "$pid"; then
      echo "down.sh: supervisor $pid ignored SIGTERM, sending SIGKILL to it and its component" >&2
      child="$run/pids/$(basename "$f")"
      [ -f "$child" ] && kill -KILL "$(cat "$child")" 2>/dev/null
      kill -KILL "$pid" 2>/dev/null
    fi
  fi
  rm -f "$f" "$run/pids/$(basename "$f")"
done
stop_group "$run/pids/discovery.pid"  # up.sh --discovery-server: after every participant
# The netns deployment's hosts (up.sh --netns): removing a namespace removes
# its end of the veth pair (and so the pair) and its iptables rules.
if [ -f "$run/netns" ]; then
  while read -r host ns addr dev; do
    ip netns del "$ns" 2>/dev/null || true
    ip link del "$dev" 2>/dev/null || true  # an end that never moved into its namespace
  done < "$run/netns"
  rm -f "$run/netns"
fi
# ksoftirqd back to its policy once no other running stack needs it (up.sh raised it).
"$root/deploy/softirq.sh" restore "$run" || true
command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1 || true
clean_shm_files "$run/domain"  # up.sh wrote it before starting anything
rm -f "/dev/shm/quad_stalls.$(cat "$run/domain" 2>/dev/null)"  # the probe's, if it was killed
echo "down: stopped ($run)"
