#!/usr/bin/env bash
# Hot standby: kill -9 the active attitude controller with a standby running.
# The flight continues on the standby's commands (EXCLUSIVE ownership; the
# readers' 3 ms deadline drops the dead owner), the plant never enters its
# failsafe, and the failover time (last command of the dead owner to the first
# applied from the standby) is reported.
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 40 --standby
sleep 14
kill -KILL "$(cat "$run/pids/attitude.pid")"
sleep 4
for f in "$run"/pids/*.pid; do
  [ "$(basename "$f")" = attitude.pid ] && continue
  alive "$(cat "$f")" || fail "$(basename "$f" .pid) died"
done
"$root/deploy/down.sh" "$run" >/dev/null
python3 - "$run" <<'PY'
import json, re, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
ev = s.get("events", [])
print("\n".join(ev))
fo = [e for e in ev if "owner attitude -> attitude_b" in e]
assert fo, "no failover to the standby recorded"
ms = float(re.search(r"after ([0-9.]+) ms", fo[0]).group(1))
print(f"failover time {ms:.1f} ms (target 10 ms); verdict {s['verdict']}; max error {s['tracking']['max_m']}")
assert not any("failsafe" in e for e in ev), "the plant entered its failsafe"
assert ms < 50.0, f"failover took {ms} ms"
assert s["verdict"] != "diverged"
PY
