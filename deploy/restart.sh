#!/usr/bin/env bash
# Restart one component of a run with the command line up.sh started it with.
#   deploy/restart.sh NAME [RUN_DIR]     (default RUN_DIR: runs/current)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
name="${1:?usage: restart.sh NAME [RUN_DIR]}"
run="${2:-$root/runs/current}"
[ -f "$run/cmd/$name" ] || { echo "restart.sh: no component '$name' in $run" >&2; exit 2; }
if [ -f "$run/pids/$name.pid" ] && alive "$(cat "$run/pids/$name.pid")"; then
  echo "restart.sh: $name is still running (pid $(cat "$run/pids/$name.pid"))" >&2; exit 1
fi
if [ -f "$run/supervisors/$name.pid" ] && alive "$(cat "$run/supervisors/$name.pid")"; then
  echo "restart.sh: $name's supervisor is restarting it (pid $(cat "$run/supervisors/$name.pid"))" >&2; exit 1
fi
# Under its supervisor again (RUN_DIR/cmd/NAME is the supervised command line):
# the supervisor writes pids/NAME.pid for the component itself.
rm -f "$run/pids/$name.pid"
eval "exec $(cat "$run/cmd/$name")" >>"$run/logs/$name.log" 2>&1 &
echo $! > "$run/supervisors/$name.pid"
for i in $(seq 1 100); do [ -f "$run/pids/$name.pid" ] && break; sleep 0.01; done
[ -f "$run/pids/$name.pid" ] || { echo "restart.sh: $name did not start (see $run/logs/$name.log)" >&2; exit 1; }
echo "restarted $name (pid $(cat "$run/pids/$name.pid"))"
