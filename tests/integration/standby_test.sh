#!/usr/bin/env bash
# Hot standby, in one figure8 with a standby attitude controller
# (docs/fault-tolerance.md#hot-standby):
#   - quadctl promote makes the standby the owner on purpose (strength 100 >
#     the active's 10), then hands back with a higher strength: the plant
#     applies the new owner's commands each time (its "owner a -> b" events),
#     quadctl reports the controller's confirmation, no failsafe hold at a
#     promote's hand-over (machine-judged); promoting an unknown instance fails;
#   - kill -9 of the active controller: the flight continues on the standby's
#     commands (the readers' arbiter hands over after the owner's silence)
#     within 50 ms, no failsafe from the kill through the killed controller's
#     restart (machine-judged), no excursion from the hand-over, the killed
#     owner never comes back as owner; the verdict is not diverged.
source "$(dirname "$0")/lib.sh"
expect_restarts=1  # the killed controller comes back (as a standby, strength 0)
"$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 30 --standby
sleep 6
"$bin/quadctl" promote attitude_b --controller attitude --domain "$domain" > "$run/promote1.txt" 2>&1 \
  || { cat "$run/promote1.txt"; fail "quadctl promote attitude_b failed"; }
sleep 3.5
"$bin/quadctl" promote attitude --controller attitude --strength 200 --domain "$domain" > "$run/promote2.txt" 2>&1 \
  || { cat "$run/promote2.txt"; fail "quadctl promote attitude failed"; }
"$bin/quadctl" promote nobody --controller attitude --domain "$domain" --timeout 2 > "$run/promote3.txt" 2>&1 &&
  fail "promoting an unknown instance succeeded"
cat "$run/promote1.txt" "$run/promote2.txt" "$run/promote3.txt"
sleep 1.5
all_alive "before the kill"
kill -KILL "$(cat "$run/pids/attitude.pid")"
sleep 4
for f in "$run"/pids/*.pid; do
  [ "$(basename "$f")" = attitude.pid ] && continue
  alive "$(cat "$f")" || fail "$(basename "$f" .pid) died"
done
"$root/deploy/down.sh" "$run" >/dev/null
"$bin/quad-report" "$run" --out "$run/report" --no-plots >/dev/null || fail "quad-report"
python3 - "$run" <<'PY'
import bisect, csv, json, os, re, sys
from judge import Judge
run = sys.argv[1]
s = json.load(open(f"{run}/summary.json"))
j = Judge(os.environ["QUAD_TEST_NAME"], s)
ev = s.get("events", [])
print("\n".join(ev))
t_of = lambda e: float(re.search(r"t=([0-9.]+)", e).group(1))
to_b_all = [e for e in ev if "owner attitude -> attitude_b" in e]
restart = [e for e in ev if e.startswith("attitude:") and "restart #1 by the supervisor" in e]
if not j.check(bool(to_b_all) and bool(restart), "a hand-over to the standby and the killed controller's restart are events"):
    j.finish()
t_restart = t_of(restart[0])
before = [e for e in to_b_all if t_of(e) < t_restart]
j.check(bool(before), f"a hand-over before the restart at t={t_restart}")
if not before: j.finish()
# The kill is the last hand-over before the supervisor's restart of the killed controller.
last = before[-1]
t_kill = t_of(last)
ms = float(re.search(r"after ([0-9.]+) ms", last).group(1))
# --- the promotes (everything before the kill's hand-over)
to_b = [t_of(e) for e in to_b_all if t_of(e) < t_kill - 0.5]
back = [t_of(e) for e in ev if "owner attitude_b -> attitude " in e + " " and t_of(e) < t_kill]
j.check(bool(to_b), "the plant applied attitude_b's commands after the promote")
j.check(bool(back) and bool(to_b) and max(back) > max(to_b), "the plant handed back to attitude after the second promote")
# A promote's hand-over would leave its gap here: the old owner's last
# command, the arbiter's 3 ms hand-over, the 20 ms command timeout. A
# momentary flap (an owner's silence handed over and straight back within
# 0.5 s) follows a machine gap instead of causing one.
flips = sorted([(x, "b") for x in to_b] + [(x, "a") for x in back])
changes = [x for x, k in flips if not any(k2 != k and 0 < abs(x2 - x) < 0.5 for x2, k2 in flips)]
print(f"promote hand-overs at t = {', '.join(f'{c:.3f}' for c in changes)} ({len(flips) - len(changes)} momentary)")
holds = lambda a, b: [e for e in ev if "failsafe hold" in e and "machine stall" not in e and a <= t_of(e) <= b]
at_promotes = [e for e in holds(0, t_kill - 0.5) if any(abs(t_of(e) - c) < 0.1 for c in changes)]
j.timing(not at_promotes, f"no failsafe hold at a promote's hand-over: {at_promotes}", main=True)
# --- the failover
print(f"failover time {ms:.1f} ms (target 10 ms); verdict {s['verdict']}")
j.check(ms < 50.0, f"failover took {ms} ms (< 50)")
# A hold the plant attributed to a machine stall is the machine's (excluded above).
j.timing(not holds(t_kill - 0.05, t_restart + 0.5), f"no failsafe hold from the kill through the restart: {holds(t_kill - 0.05, t_restart + 0.5)}", main=True)
j.check(not any("owner attitude_b -> attitude" in e and t_kill < t_of(e) < t_restart for e in ev), "the killed owner did not come back")
# Position excursion caused by the hand-over: max error over 2 s after it,
# against the max over the 2 s before it (the figure8 is moving throughout).
d = f"{run}/report/data"
ref = list(csv.DictReader(open(f"{d}/reference.csv"))); rt = [float(r["sim_time"]) for r in ref]
def err(row):
    t = float(row["sim_time"]); i = max(0, bisect.bisect_right(rt, t) - 1); r = ref[i]; dt = t - float(r["sim_time"])
    return sum((float(row[k]) - (float(r[k]) + float(r["v" + k]) * dt)) ** 2 for k in ("x", "y", "z")) ** 0.5
e_before = e_after = 0.0
for row in csv.DictReader(open(f"{d}/true_state.csv")):
    t = float(row["sim_time"])
    if t_kill - 2.0 <= t < t_kill: e_before = max(e_before, err(row))
    elif t_kill <= t < t_kill + 2.0: e_after = max(e_after, err(row))
j.check(e_after - e_before < 0.05, f"failover excursion: max error {1e3*e_before:.1f} mm in the 2 s before, {1e3*e_after:.1f} mm after (< +50 mm)")
j.check(s["verdict"] not in ("diverged", "no_data"), f"verdict {s['verdict']} (not diverged)")
j.finish()
PY
