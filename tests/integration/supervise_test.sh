#!/usr/bin/env bash
# The deploy supervisor (tools/supervise.cpp, docs/fault-tolerance.md#supervisor).
# 1. quad-supervise alone, on small commands: exit 2 is never restarted;
#    on-failure restarts a failing command with a doubling back-off up to the
#    limit, then gives up; SIGTERM is forwarded and nothing is restarted.
# 2. A 5 m hover under deploy/up.sh with the default policies: kill -9 of the
#    attitude controller and of the sensors are restarted and the vehicle
#    keeps flying (each restart an event in summary.json); a trajectory killed
#    again and again is given up after supervisor.restart_limit, and the
#    position controller holds position without it; the killed plant
#    (policy never) stays down; deploy/down.sh restarts nothing, even under
#    policy always.
source "$(dirname "$0")/lib.sh"
expect_restarts=1
sup="$bin/quad-supervise"
mkdir -p "$run/alone/pids"
"$bin/quadsim" --profile "$root/deploy/profiles/hover.yaml" --set supervisor.backoff_ms=100 \
    --set supervisor.restart_limit=3 --dump-profile > "$run/alone/profile.yaml"
alone=(--profile "$run/alone/profile.yaml" --run-dir "$run/alone")

# exit 2 (bad arguments or profile): given up at once.
set +e
"$sup" "${alone[@]}" --component sensors --name bad_args -- /bin/sh -c 'exit 2' 2>/dev/null; rc=$?
set -e
[ $rc -eq 2 ] || fail "exit 2: supervisor exited $rc"
grep -q '"bad_args", "event": "restart"' "$run/alone/supervisor.jsonl" && fail "exit 2 was restarted"
grep -q '"bad_args", "event": "gave_up"' "$run/alone/supervisor.jsonl" || fail "exit 2: no gave_up event"

# exit 1 under on-failure: 3 restarts (immediate, then 100 ms, 200 ms), then given up.
set +e
"$sup" "${alone[@]}" --component sensors --name failing -- /bin/sh -c 'exit 1' 2>/dev/null; rc=$?
set -e
[ $rc -eq 1 ] || fail "failing: supervisor exited $rc"
python3 - "$run/alone/supervisor.jsonl" <<'PY'
import json, sys
ev = [json.loads(l) for l in open(sys.argv[1]) if '"failing"' in l]
starts = [e["wall_time"] for e in ev if e["event"] in ("start", "restart")]
assert len(starts) == 4, f"expected the start and 3 restarts, got {len(starts)}"
assert ev[-1]["event"] == "gave_up" and "restart_limit" in ev[-1]["detail"], ev[-1]
gaps = [1e3 * (b - a) for a, b in zip(starts, starts[1:])]
print("failing command: restarts after", ", ".join(f"{g:.0f}" for g in gaps), "ms, then given up")
assert gaps[0] < 80, f"the first restart is immediate: {gaps[0]:.0f} ms"
assert 90 <= gaps[1] < 400 and 190 <= gaps[2] < 600, f"back-off 100, 200 ms: {gaps}"
PY

# SIGTERM: forwarded to the child (which exits 143 through its default action), no restart.
"$sup" "${alone[@]}" --component observer --name sleeper -- /bin/sleep 30 2>/dev/null &
sup_pid=$!
for i in $(seq 1 100); do [ -f "$run/alone/pids/sleeper.pid" ] && break; sleep 0.01; done
child=$(cat "$run/alone/pids/sleeper.pid")
kill -TERM "$sup_pid"
set +e
wait "$sup_pid"; rc=$?
set -e
[ $rc -eq 143 ] || fail "SIGTERM: supervisor exited $rc, expected 143"
alive "$child" && fail "SIGTERM was not forwarded to the child"
grep -q '"sleeper", "event": "restart"' "$run/alone/supervisor.jsonl" && fail "SIGTERM: the child was restarted"
echo "ok: quad-supervise alone (exit 2, back-off and limit, SIGTERM)"

# 2. The flight.
"$root/deploy/up.sh" "${stack_cpu[@]}" --profile "$root/deploy/profiles/hover.yaml" --out "$run" --domain "$domain" --duration 28 \
    --set supervisor.restart_limit=2 --set supervisor.policy.observer=always >/dev/null
kill_now() {  # name: kill -9 its current process, wait for the supervisor to note the exit
  local pid="" i
  # Its current process: a restart under load may still be on its way (back-off, start-up).
  for i in $(seq 1 300); do
    pid=$(cat "$run/pids/$1.pid" 2>/dev/null || true)
    [ -n "$pid" ] && alive "$pid" && ! grep -q "\"pid\": $pid, " <(grep '"exit"' "$run/supervisor.jsonl") && break
    sleep 0.01
  done
  alive "$pid" || fail "$1: no running process to kill"
  kill -KILL "$pid" || true
  for i in $(seq 1 100); do grep -q "\"pid\": $pid, \"restarts\": [0-9]*}" <(grep '"exit"' "$run/supervisor.jsonl") && break; sleep 0.01; done
}
sleep 8.5
kill_now attitude
sleep 3.5
kill_now sensors
sleep 3.5
for k in 1 2 3; do  # the limit is 2 restarts: the third kill is given up
  kill_now trajectory
  sleep 0.6
done
sleep 3
kill_now plant
sleep 1
for f in "$run"/pids/*.pid; do
  name=$(basename "$f" .pid)
  case "$name" in plant|trajectory) continue ;; esac
  alive "$(cat "$f")" || fail "$name is not running"
done
"$root/deploy/down.sh" "$run" >/dev/null
"$bin/quad-report" "$run" --csv "$run/csv" --no-plots >/dev/null || fail "quad-report failed"
python3 - "$run" <<'PY'
import csv, json, math, re, sys
run = sys.argv[1]
ev = [json.loads(l) for l in open(f"{run}/supervisor.jsonl") if l.strip()]
def events(name, kind): return [e for e in ev if e["component"] == name and e["event"] == kind]
for name in ("attitude", "sensors"):
    # One restart per kill: no process shares memory with another through
    # Fast DDS any more, so the new one cannot meet a lock the killed one left
    # (docs/fault-tolerance.md#crash-containment).
    n = len(events(name, "restart"))
    exits = [e["detail"] for e in events(name, "exit")]
    print(f"{name}: {n} restart(s); exits: {exits}")
    assert n == 1, f"{name}: {n} restarts"
assert len(events("trajectory", "restart")) == 2, f"trajectory restarts: {len(events('trajectory', 'restart'))}"
assert events("trajectory", "gave_up"), "trajectory: not given up after the limit"
assert not events("plant", "restart"), "the plant (policy never) was restarted"
for name in ("position", "recorder", "plant"):
    assert not events(name, "restart"), f"{name} restarted"
# down.sh under policy always: the observer's last event is its exit.
obs = [e for e in ev if e["component"] == "observer"]
assert obs[-1]["event"] == "exit" and not events("observer", "restart"), f"observer at down: {obs[-2:]}"
spawn_ms = [1e3 * (r["wall_time"] - x["wall_time"]) for x, r in zip(
    [e for e in ev if e["event"] == "exit" and e["component"] in ("attitude", "sensors")],
    [e for e in ev if e["event"] == "restart" and e["component"] in ("attitude", "sensors")])]
s = json.load(open(f"{run}/summary.json"))
summary_events = s.get("events", [])
for name in ("attitude", "sensors"):
    assert any(e.startswith(name + ":") and "restart #1 by the supervisor (killed by signal 9" in e for e in summary_events), \
        f"no restart event of {name} in summary.json: {summary_events}"
# Where each restart's time went (the restarted node's own event): the
# participant, then discovery until every input had a sample.
for name in ("attitude", "sensors"):
    st = [e for e in summary_events if e.startswith(name + ":") and "restarted: participant" in e]
    assert st, f"{name}: no start-up timing event: {summary_events}"
    part, live = (float(x) for x in re.search(r"participant ([0-9.]+) ms, inputs complete ([0-9.]+) ms", st[0]).groups())
    print(f"{name} restart: participant {part:.1f} ms, inputs complete {live:.1f} ms after the process started")
    assert 0 < part <= live < 1000, f"{name}: start-up timing {part} / {live} ms"
# Outages from the plant's failsafe events: hold (20 ms after the last command) -> normal.
# Each kill's outage is the last hold before that component's restart event
# (a machine stall can put holds of its own anywhere, the take-off included).
t_of = lambda e: float(re.search(r"t=([0-9.]+)", e)[1])
fs = [(t_of(e), e) for e in summary_events if e.startswith("plant:") and "failsafe" in e]
outages, kills = [], []
for name in ("attitude", "sensors"):
    t_back = min(t_of(e) for e in summary_events if e.startswith(name + ":") and "restart #1 by the supervisor" in e)
    holds = [i for i, (t0, e0) in enumerate(fs) if "failsafe hold" in e0 and t0 <= t_back]
    assert holds, f"{name}: no failsafe hold before its restart at t={t_back}: {fs}"
    t0 = fs[holds[-1]][0]
    back = next((t1 for t1, e1 in fs[holds[-1] + 1:] if "failsafe normal" in e1), None)
    assert back is not None, f"{name}: the plant never flew normal again after t={t0}"
    outages.append(1e3 * (back - t0) + 20.0)
    kills.append(t0 - 0.02)
print("supervisor spawn after the exit [ms]:", ", ".join(f"{m:.1f}" for m in spawn_ms))
print("command outages, kill to flying again [ms]: attitude {:.0f}, sensors {:.0f}".format(*outages))
assert max(outages) < 1000, f"restart to flying took {max(outages):.0f} ms"
# Kept flying through both restarts and without the trajectory: near (0,0,5)
# from the first kill (the hover is reached by then) until the plant's kill.
rows = list(csv.DictReader(open(f"{run}/csv/true_state.csv")))
t_restart = kills[0] - 0.5
worst = max(math.dist((float(r["x"]), float(r["y"]), float(r["z"])), (0, 0, 5)) for r in rows
            if float(r["sim_time"]) > t_restart)
tilt = max(math.degrees(math.acos(math.cos(float(r["phi"])) * math.cos(float(r["theta"])))) for r in rows
           if float(r["sim_time"]) > t_restart)
print(f"after the faults: max distance from the hover point {1e3 * worst:.0f} mm, tilt max {tilt:.1f} deg")
assert worst < 0.3, f"the vehicle moved {worst:.2f} m from the hover point"
assert tilt < 30, f"tilt {tilt:.1f} deg"
print("ok: restarts, give-up, never, down without restarts")
PY
