#!/usr/bin/env bash
# List the running components with their rates, timing and deadline counts.
#   deploy/status.sh [RUN_DIR]      (default: runs/current)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
run="${1:-$root/runs/current}"
if [ -f "$run/fleet" ]; then  # a fleet: each vehicle's stack in turn
  if [ -f "$run/pids/fleet.pid" ]; then  # the separation failsafe (docs/fleet.md#separation-failsafe)
    pid=$(cat "$run/pids/fleet.pid")
    if alive "$pid"; then printf '%-12s pid %-7s running  cpu %5s%%\n' fleet "$pid" "$(ps -o %cpu= -p "$pid" | tr -d ' ')"
    else printf '%-12s pid %-7s EXITED\n' fleet "$pid"; fi
    grep -E "separation|hold" "$run/logs/fleet.log" 2>/dev/null | tail -5 || true
  fi
  while read -r name; do echo "== vehicle $name"; "$0" "$run/vehicles/$name" || true; done < "$run/fleet"
  exit 0
fi
[ -f "$run/domain" ] || { echo "status.sh: no run at '$run'" >&2; exit 1; }
for f in "$run"/pids/*.pid; do
  [ -f "$f" ] || continue
  pid=$(cat "$f"); name=$(basename "$f" .pid)
  if alive "$pid"; then
    printf '%-12s pid %-7s running  cpu %5s%%  rss %6s kB\n' "$name" "$pid" "$(ps -o %cpu= -p "$pid" | tr -d ' ')" "$(ps -o rss= -p "$pid" | tr -d ' ')"
  else
    printf '%-12s pid %-7s EXITED\n' "$name" "$pid"
  fi
done
if [ -s "$run/supervisor.jsonl" ]; then
  # Restarts and give-ups by the supervisors (docs/fault-tolerance.md#supervisor).
  python3 - "$run/supervisor.jsonl" <<'PY'
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
for e in lines:
    if e["event"] in ("restart", "gave_up"):
        print(f"{e['component']:<12} {e['event']:<8} {e['detail']}")
PY
fi
# quadctl where the operator sits: the run's domain and security, the ground's namespace for a netns run.
exec "$root/deploy/ctl.sh" "$run" status
