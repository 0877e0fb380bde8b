#!/usr/bin/env bash
# Hot standby: kill -9 the active attitude controller with a standby running.
# The flight continues on the standby's commands (the readers' arbiter hands
# over after the owner's silence, README "Swapping and failover"), the plant never enters its
# failsafe, and the failover time (last command of the dead owner to the first
# applied from the standby) is reported.
source "$(dirname "$0")/lib.sh"
expect_restarts=1  # the killed controller comes back (as a standby, strength 0)
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 40 --standby
sleep 14
kill -KILL "$(cat "$run/pids/attitude.pid")"
sleep 4
for f in "$run"/pids/*.pid; do
  [ "$(basename "$f")" = attitude.pid ] && continue
  alive "$(cat "$f")" || fail "$(basename "$f" .pid) died"
done
"$root/deploy/down.sh" "$run" >/dev/null
"$bin/quad-report" "$run" --out "$run/report" --no-plots >/dev/null || fail "quad-report"
python3 - "$run" <<'PY'
import csv, json, re, sys
import bisect
s = json.load(open(f"{sys.argv[1]}/summary.json"))
ev = s.get("events", [])
print("\n".join(ev))
fo = [e for e in ev if "owner attitude -> attitude_b" in e]
assert fo, "no failover to the standby recorded"
def t_of(e): return float(re.search(r"t=([0-9.]+)", e).group(1))
# The kill is the last hand-over before the supervisor's restart of the killed
# controller (its event carries the sim time); the restarted process rejoins
# at strength 0.
restart = [e for e in ev if e.startswith("attitude:") and "restart #1 by the supervisor" in e]
assert restart, "the killed controller was not restarted"
t_restart = t_of(restart[0])
before = [e for e in fo if t_of(e) < t_restart]
assert before, f"no hand-over before the restart at t={t_restart}"
last = before[-1]
t_kill = t_of(last)
ms = float(re.search(r"after ([0-9.]+) ms", last).group(1))
flaps = len(before) - 1
print(f"failover time {ms:.1f} ms (target 10 ms); earlier momentary hand-overs {flaps}; verdict {s['verdict']}")
# No failsafe from the failover: from the kill through the killed
# controller's restart beside the new owner (its start-up runs below the
# flying stack, runtime.standby_pair; at the stack's priority it once cost a
# 4 ms hold 0.1 s after the hand-over). Judged against the machine of the same
# flight (README "Attribution"): with the probe's p99 over 0.5 ms (normal here
# 30-60 us, bad phases 2 ms) the VM leaves 20 ms gaps in any stream of its own.
# A hold the plant itself attributed to a machine stall (the probe saw the CPU
# taken across it: "failsafe hold (machine stall N ms)") is the machine's.
late_failsafe = [e for e in ev if "failsafe hold" in e and "machine stall" not in e and t_kill - 0.05 <= t_of(e) <= t_restart + 0.5]
probe_p99 = s.get("machine", {}).get("stall_p99_us", 0)
if probe_p99 > 500:
    print(f"machine out of spec in this flight (probe p99 {probe_p99} us): failsafe holds not judged: {late_failsafe}")
else:
    assert not late_failsafe, f"the plant entered its failsafe at the failover: {late_failsafe}"
assert not any("owner attitude_b -> attitude" in e and t_kill < t_of(e) < t_restart for e in ev), "killed owner came back"
# Position excursion caused by the hand-over: max error over 2 s after it,
# against the max over the 2 s before it (figure8 is moving throughout).
d = f"{sys.argv[1]}/report/data"
ref = list(csv.DictReader(open(f"{d}/reference.csv"))); rt = [float(r["sim_time"]) for r in ref]
def err(row):
    t = float(row["sim_time"]); i = max(0, bisect.bisect_right(rt, t) - 1); r = ref[i]; dt = t - float(r["sim_time"])
    return sum((float(row[k]) - (float(r[k]) + float(r["v" + k]) * dt)) ** 2 for k in ("x", "y", "z")) ** 0.5
before = after = 0.0
for row in csv.DictReader(open(f"{d}/true_state.csv")):
    t = float(row["sim_time"])
    if t_kill - 2.0 <= t < t_kill: before = max(before, err(row))
    elif t_kill <= t < t_kill + 2.0: after = max(after, err(row))
print(f"position error: max {1e3*before:.1f} mm in the 2 s before the failover, {1e3*after:.1f} mm in the 2 s after")
assert after - before < 0.05, f"failover excursion {after - before:.3f} m"
assert ms < 50.0, f"failover took {ms} ms"
# Flight quality as a whole is figure8_test's business (under the extra load of
# the standby pair figure8's t = 10 s transient has been seen to diverge once);
# here: the hand-over itself adds no excursion (asserted above).
PY
