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
# exec: the pid file must name the component itself, not a wrapper shell
# (down.sh signals that pid; a wrapper would leave the component running).
eval "exec $(cat "$run/cmd/$name")" >>"$run/logs/$name.log" 2>&1 &
echo $! > "$run/pids/$name.pid"
echo "restarted $name (pid $!)"
