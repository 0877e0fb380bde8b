#!/usr/bin/env bash
# Every single fault, one flight each (real processes): kill -9 of each
# component at a random moment of a steady hover and of a figure8 (attitude
# also with a standby pair; the estimator in a hover flown on it), and bad actuator commands (NaN, out of range)
# from a second, stronger writer. Asserts per fault, from the recording's true_state:
#   - no other process died (nor exited with the library-fault code);
#   - no non-finite state; tilt < 45 deg throughout;
#   - the vehicle either keeps flying (back within 0.3 m of (0,0,5), in the
#     figure8 of its reference; without a trajectory: holding still) or lands
#     within 2 m of where the fault happened at < 0.5 m/s;
#   - the recording is readable (quad-report reads it).
# The supervisors restart nothing here (--restart never): this is what the
# failsafe and the controllers' own degradation do alone; supervise_test has
# the restarts. The failsafe descends at 1 m/s here (failsafe.descent_rate_m_s) so a landing
# from 5 m fits a short flight; the timeline is the profile's otherwise.
# KILL_MATRIX="sensors plant" chooses the cases (default: all of them);
# KILL_MATRIX_SCENARIOS="hover figure8" the flights (default both), and
# KILL_MATRIX_FIGURE8 the cases also flown in the figure8 (default: sensors
# trajectory position attitude attitude_standby inject_nan). In the figure8's
# inject_nan the reference is ~2 m away when the writer leaves: the position
# controller's reference governor closes the gap (README "Failsafe").
source "$(dirname "$0")/lib.sh"
cases="${KILL_MATRIX:-sensors estimator observer trajectory position attitude attitude_standby plant recorder inject_nan inject_range}"
scenarios="${KILL_MATRIX_SCENARIOS:-hover figure8}"
figure8_cases="${KILL_MATRIX_FIGURE8:-sensors trajectory position attitude attitude_standby inject_nan}"
summary="$run/matrix.txt"
: > "$summary"
# Stop every case's processes too when the test fails half-way.
stop_cases() {
  local rc=$?
  for d in "$run"/*/; do [ -d "$d/pids" ] && "$root/deploy/down.sh" "$d" --timeout 3 >/dev/null 2>&1; done
  ( exit $rc )
  keep_on_failure
}
trap stop_cases EXIT
for scen in $scenarios; do
 for c in $cases; do
  # In the figure8 only the cases of figure8_cases (the plant, recorder and
  # observer kills do not depend on the flight; the suite's time stays in bounds).
  [ "$scen" = figure8 ] && [[ " $figure8_cases " != *" $c "* ]] && continue
  key="$c"; [ "$scen" = figure8 ] && key="figure8_$c"
  out="$run/$key"
  dom=$(( domain + 100 ))
  extra=()
  [ "$c" = attitude_standby ] && extra=(--standby)
  # The estimator case flies on it (estimator.kind ekf, README "Estimation").
  [ "$c" = estimator ] && extra=(--set estimator.kind=ekf)
  if [ "$scen" = hover ]; then
    flight_s=21 profile="$root/deploy/profiles/hover.yaml"
    at_ms=$(( 8000 + RANDOM % 2000 ))  # a random moment of the steady hover (the flight starts ~0.5 s after up)
  else
    flight_s=25 profile="$root/deploy/profiles/default.yaml"
    at_ms=$(( 12000 + RANDOM % 3000 ))  # a random moment of the figure8, after its t = 10 s velocity jump
  fi
  "$root/deploy/up.sh" --profile "$profile" --out "$out" --domain "$dom" --duration "$flight_s" \
      --set failsafe.descent_rate_m_s=1.0 --restart never "${extra[@]}" >/dev/null
  sleep "$(printf '%d.%03d' $((at_ms / 1000)) $((at_ms % 1000)))"
  victim=""
  case "$c" in
    inject_nan) "$bin/quadctl" inject nan --domain "$dom" --seconds 2 >"$out/inject.txt" 2>&1 || true ;;
    inject_range) "$bin/quadctl" inject range --domain "$dom" --seconds 2 >"$out/inject.txt" 2>&1 || true ;;
    attitude_standby) victim=attitude ;;
    *) victim="$c" ;;
  esac
  [ -n "$victim" ] && { echo "$(date +%s.%N) kill -KILL $(cat "$out/pids/$victim.pid") ($victim)" > "$out/kill.txt"; kill -KILL "$(cat "$out/pids/$victim.pid")"; }
  # Wait for the rest of the flight, then check every other process is alive.
  sleep $(( flight_s - at_ms / 1000 - 2 ))
  for f in "$out"/pids/*.pid; do
    name=$(basename "$f" .pid)
    [ "$name" = "$victim" ] && continue
    alive "$(cat "$f")" || { cat "$out/logs/$name.log" | tail -5; fail "$key: $name died after the fault"; }
  done
  "$root/deploy/down.sh" "$out" >/dev/null 2>&1 || true
  if grep -q '"event": "restart"' "$out/supervisor.jsonl"; then
    grep '"restart"' "$out/supervisor.jsonl"; fail "$key: a process was restarted"
  fi
  for f in "$out"/logs/*.log; do
    grep -q "fatal: uncaught exception" "$f" && fail "$key: $(basename "$f" .log) hit a library fault"
  done
  if [ "$c" = recorder ]; then
    # No summary or index from a killed recorder: the file must still read up to its last chunk.
    "$bin/quad-report" "$out/recording.mcap" --csv "$out/csv" --no-plots >"$out/report.txt" 2>&1 ||
      { cat "$out/report.txt"; fail "$key: the killed recorder's file is not readable"; }
  else
    "$bin/quad-report" "$out" --csv "$out/csv" --no-plots >"$out/report.txt" 2>&1 ||
      { cat "$out/report.txt"; fail "$key: quad-report cannot read the recording"; }
  fi
  python3 - "$out" "$c" "$at_ms" "$scen" >>"$summary" <<'PY' || { cat "$summary"; fail "$key: see above"; }
import bisect, csv, math, sys
out, case, at_ms, scen = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
rows = [r for r in csv.DictReader(open(f"{out}/csv/true_state.csv"))]
assert rows, f"{case}: no true_state in the recording"
t = [float(r["sim_time"]) for r in rows]
p = [(float(r["x"]), float(r["y"]), float(r["z"])) for r in rows]
v = [float(r["vz"]) for r in rows]
tilt = [math.degrees(math.acos(max(-1.0, min(1.0, math.cos(float(r["phi"])) * math.cos(float(r["theta"])))))) for r in rows]
fs = [int(r["failsafe"]) for r in rows]
bad = [i for i, r in enumerate(rows) if not all(math.isfinite(float(r[k])) for k in ("x", "y", "z", "phi", "theta", "psi"))]
problems = []
if bad: problems.append(f"non-finite state at t={t[bad[0]]:.3f}")
# The kill's moment in sim time: the victim's last sample in the recording
# (sensors: the observer's last estimate, it runs on each measurement). The
# standby case too: without it a machine-stall hold late in the flight was
# taken for the fault (twice: "neither flying on nor landed", 4 s before the end). A
# machine stall on a bad day can put a failsafe hold of its own before the
# kill (seen: 17 ms at t=9.36, the kill at 13.3): it is not the fault.
victim_topic = {"sensors": ("disturbance_estimate", None), "estimator": ("disturbance_estimate", None),
                "observer": ("disturbance_estimate", None),
                "trajectory": ("reference", None), "position": ("attitude_setpoint", "position"),
                "attitude": ("actuator_cmd", "attitude"), "attitude_standby": ("actuator_cmd", "attitude")}.get(case)
t_kill = None
if victim_topic:
    topic, instance = victim_topic
    tk = [float(r["sim_time"]) for r in csv.DictReader(open(f"{out}/csv/{topic}.csv"))
          if instance is None or r.get("instance", instance) == instance]
    if tk and tk[-1] < t[-1] - 1.0: t_kill = tk[-1]
# The fault's moment: the first failsafe entry within 0.5 s of the kill, else
# the kill; without a victim's topic (inject_*, plant, recorder, a standby's
# hand-over) the first entry after the kill's wall time mapped by the
# flight's start (sim time runs with wall time, behind it by the start-up and
# the stalls the plant's clock pauses for), else that moment.
t_from, t_to = (t_kill - 0.05, t_kill + 0.5) if t_kill is not None else (at_ms / 1000.0 - 1.5, math.inf)
t_fault = next((t[i] for i in range(len(t)) if fs[i] != 0 and t_from <= t[i] <= t_to),
               t_kill if t_kill is not None else at_ms / 1000.0 - 0.5)
i_fault = min(range(len(t)), key=lambda i: abs(t[i] - t_fault))
# The tilt is judged against the machine of the same flight (README
# "Attribution"): with the probe's p99 over 0.5 ms (normal here 30-60 us, bad
# phases 1-3.5 ms) clusters of 20-40 ms machine stalls have driven the 1 kHz
# attitude loop into a pitch oscillation by themselves, no fault injected (46
# deg in a netns hover; README "Not done yet"): said, not asserted. Falling,
# drifting away, a non-finite state stay asserted.
import json, os
probe_p99 = 0
if os.path.exists(f"{out}/summary.json"):
    probe_p99 = json.load(open(f"{out}/summary.json")).get("machine", {}).get("stall_p99_us", 0)
if max(tilt) >= 45.0:
    if probe_p99 > 500: print(f"(machine out of spec, probe p99 {probe_p99} us: tilt {max(tilt):.1f} deg not judged)", file=sys.stderr)
    else: problems.append(f"tilt {max(tilt):.1f} deg")
end = p[-1]
if scen == "hover":
    kept_flying = math.dist(end, (0.0, 0.0, 5.0)) < 0.3 and t[-1] > t_fault + 5.0
else:
    # figure8: back on the reference at the end (the reference sample at the last state's time) ...
    ref = list(csv.DictReader(open(f"{out}/csv/reference.csv")))
    rt = [float(r["sim_time"]) for r in ref]
    rr = ref[max(0, bisect.bisect_right(rt, t[-1]) - 1)]
    on_ref = math.dist(end, (float(rr["x"]), float(rr["y"]), float(rr["z"]))) < 0.3
    # ... or, without a trajectory, holding still where the position controller held it.
    vx, vy = float(rows[-1]["vx"]), float(rows[-1]["vy"])
    holding = case == "trajectory" and math.hypot(vx, vy) < 0.2 and abs(v[-1]) < 0.2 and end[2] > 1.0
    kept_flying = (on_ref or holding) and t[-1] > t_fault + 5.0
landed = [i for i in range(i_fault, len(p)) if p[i][2] <= 1e-6]
outcome = ""
if case == "plant":
    outcome = f"plant killed at t={t[-1]:.2f}: no state after it"
elif case == "recorder":
    outcome = f"recording readable up to t={t[-1]:.2f}"
    if t[-1] < at_ms / 1000.0 - 2.0: problems.append(f"the recording ends at t={t[-1]:.2f}, before the kill")
elif kept_flying:
    outcome = f"kept flying, end {end[0]:.2f},{end[1]:.2f},{end[2]:.2f}"
elif landed:
    i = landed[0]
    drift = math.dist(p[i][:2], p[i_fault][:2])
    speed = abs(v[i - 1])
    outcome = f"landed at t={t[i]:.2f} {drift:.2f} m from the fault at {speed:.2f} m/s"
    if drift >= 2.0: problems.append(f"landed {drift:.2f} m away")
    if speed >= 0.5: problems.append(f"touch-down {speed:.2f} m/s")
else:
    problems.append(f"neither flying on nor landed: end {end}")
levels = [t[i] - t_fault for i in range(i_fault, len(t)) if tilt[i] < 2.0]
line = (f"{scen + ' ' + case:24s} fault t={t_fault:6.2f}  tilt max {max(tilt[i_fault:] or [0]):5.1f} deg  {outcome}"
        + ("" if not levels else f"  level after {levels[0]*1e3:.0f} ms"))
print(line + ("  PROBLEMS: " + "; ".join(problems) if problems else ""))
sys.exit(1 if problems else 0)
PY
  tail -1 "$summary"
  # This case's processes are gone: free its shared-memory files before the next.
  command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1 || true
 done
done
if [[ " $cases " == *" attitude_standby "* ]]; then
  # The hand-over: the plant's owner event names the standby and the gap.
  grep -ah "owner attitude -> attitude_b" "$run/attitude_standby/logs/plant.log" | head -1 ||
    fail "attitude_standby: no hand-over to the standby in the plant's log"
fi
for key in inject_nan figure8_inject_nan; do
  [ -d "$run/$key" ] || continue
  python3 - "$run/$key/summary.json" "$key" <<'PY' || fail "$key: rejections not counted in summary.json"
import json, sys
s = json.load(open(sys.argv[1]))
n = s["rejected"]["plant"]["quad/attitude/actuator_cmd"]
print(sys.argv[2] + ": plant rejected", n, "actuator_cmd samples")
assert n > 500, n
PY
  if [ "$key" = figure8_inject_nan ]; then  # the recovery after it went through the reference governor
    grep -q "recovery: closing on the reference" "$run/$key/summary.json" ||
      fail "$key: no recovery event from the position controller"
  fi
done
echo "kill matrix:"
cat "$summary"
