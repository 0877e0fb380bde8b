#!/usr/bin/env bash
# Every single fault of a real process, flown once (docs/testing.md#the-tests),
# two cases at a time in stacks of their own: kill -9 of each component at a
# random moment of a steady hover (the estimator in a hover flown on it; the
# attitude controller with a standby pair is standby_test's), the recorder
# and then the plant in one flight (neither's death changes what
# the other's shows), and bad actuator commands (NaN, then out of range)
# from a second, stronger writer. Asserts per fault, from the recording's true_state:
#   - no other process died (nor exited with the library-fault code);
#   - no non-finite state; tilt < 45 deg throughout (machine-judged);
#   - the vehicle either keeps flying (back within 0.3 m of its hover point;
#     without a trajectory: holding still) or lands within 2 m of where the
#     fault happened at < 0.5 m/s;
#   - the recording is readable (quad-report reads it);
#   - injections: every quadctl inject reached the plant's reader, and the
#     plant rejected both kinds, counted in summary.json.
# The supervisors restart nothing here (--restart never): this is what the
# failsafe and the controllers' own degradation do alone; supervise_test has
# the restarts. The same losses in a figure8 are quadsim scenario tests
# (tests/unit/scenario_test.cpp). The hover is at 3 m, reached in 3 s, and the
# failsafe descends at 1 m/s to 0.5 m, so a landing fits a 12 s flight.
# The cases fly in the order given, two at once (inject's quadctl runs take
# seconds: they run in the background, so that its partner's faults come on time).
# KILL_MATRIX="sensors plant_recorder" chooses the cases (default: all of them).
source "$(dirname "$0")/lib.sh"
cases="${KILL_MATRIX:-sensors estimator observer trajectory position attitude plant_recorder inject}"
height_m=3
flight_end_s=12  # after the flight's start (sim 0), when a flight is stopped
# The two stacks of a round: domains 100 above the tests' own (lib.sh: 30-127), one per slot.
case_domain=($(( domain + 100 )) $(( domain + 101 )))
summary="$run/matrix.txt"
: > "$summary"
# Stop every case's processes too when the test fails half-way.
stop_cases() {
  local rc=$?
  for d in "$run"/*/; do [ -d "$d/pids" ] && { "$root/deploy/down.sh" "$d" --timeout 3 >/dev/null 2>&1 || true; }; done
  ( exit $rc )
  keep_on_failure
}
trap stop_cases EXIT
# Sleeps until $1 ms after the flight's start mark ($t0_ns).
sleep_to_ms() {
  local now_ns left_ms
  now_ns=$(date +%s%N)
  left_ms=$(( $1 - (now_ns - t0_ns) / 1000000 ))
  (( left_ms > 0 )) && sleep "$(printf '%d.%03d' $((left_ms / 1000)) $((left_ms % 1000)))"
  return 0
}
# quadctl inject KIND: must reach the plant's reader (a failed injection proves nothing).
inject() {
  "$bin/quadctl" inject "$1" --domain "$dom" --seconds 1 >"$out/inject_$1.txt" 2>&1 ||
    { cat "$out/inject_$1.txt"; fail "inject: quadctl inject $1 failed"; }
  grep -qE "injected [0-9]+ $1 actuator_cmd samples .* to [1-9]" "$out/inject_$1.txt" ||
    { cat "$out/inject_$1.txt"; fail "inject: quadctl inject $1 reached no reader"; }
}
# The checks of one case, its stack stopped: no restart, no library fault,
# a readable recording, and the verdict from its true_state.
check_case() {
  local c="$1" out="$run/$1"
  if grep -q '"event": "restart"' "$out/supervisor.jsonl"; then
    grep '"restart"' "$out/supervisor.jsonl"; fail "$c: a process was restarted"
  fi
  for f in "$out"/logs/*.log; do
    grep -q "fatal: uncaught exception" "$f" && fail "$c: $(basename "$f" .log) hit a library fault"
  done
  if [ "$c" = plant_recorder ]; then
    # No summary or index from a killed recorder: the file must still read up to its last chunk.
    "$bin/quad-report" "$out/recording.mcap" --csv "$out/csv" --no-plots >"$out/report.txt" 2>&1 ||
      { cat "$out/report.txt"; fail "$c: the killed recorder's file is not readable"; }
  else
    "$bin/quad-report" "$out" --csv "$out/csv" --no-plots >"$out/report.txt" 2>&1 ||
      { cat "$out/report.txt"; fail "$c: quad-report cannot read the recording"; }
  fi
  python3 - "$out" "$c" "${fault_ns_of[$c]}" "$height_m" >"$out/verdict.txt" <<'PY' || { cat "$out/verdict.txt"; fail "$c: see above"; }
import csv, json, math, os, sys
from judge import Judge
out, case, fault_epoch, height = sys.argv[1], sys.argv[2], int(sys.argv[3]) * 1e-9, float(sys.argv[4])
# The fault's moment in sim time: its wall time of day against the plant's
# last status line before it (its log stamp and sim time; the plant's clock
# pauses for stalls, so the sim time at the fault is at most this).
import re
from logstamp import epoch_s
marks = [(epoch_s(l), float(re.search(r"\] sim ([0-9.]+) s,", l)[1])) for l in open(f"{out}/logs/plant.log", errors="replace")
         if re.search(r"\] sim [0-9.]+ s,", l)]
earlier = [mk for mk in marks if mk[0] <= fault_epoch]
assert earlier, f"{case}: no status line of the plant before the fault"
fault_sim = earlier[-1][1] + fault_epoch - earlier[-1][0]
rows = [r for r in csv.DictReader(open(f"{out}/csv/true_state.csv"))]
assert rows, f"{case}: no true_state in the recording"
t = [float(r["sim_time"]) for r in rows]
p = [(float(r["x"]), float(r["y"]), float(r["z"])) for r in rows]
v = [float(r["vz"]) for r in rows]
tilt = [math.degrees(math.acos(max(-1.0, min(1.0, math.cos(float(r["phi"])) * math.cos(float(r["theta"])))))) for r in rows]
fs = [int(r["failsafe"]) for r in rows]
summary = json.load(open(f"{out}/summary.json")) if os.path.exists(f"{out}/summary.json") else {}
j = Judge(f"{os.environ['QUAD_TEST_NAME']} {case}", summary)
bad = [i for i, r in enumerate(rows) if not all(math.isfinite(float(r[k])) for k in ("x", "y", "z", "phi", "theta", "psi"))]
j.check(not bad, "finite state" + (f" (non-finite at t={t[bad[0]]:.3f})" if bad else ""))
# The kill's moment in sim time: the victim's last sample in the recording
# (sensors: the observer's last estimate, it runs on each measurement).
victim_topic = {"sensors": ("disturbance_estimate", None), "estimator": ("disturbance_estimate", None),
                "observer": ("disturbance_estimate", None),
                "trajectory": ("reference", None), "position": ("attitude_setpoint", "position"),
                "attitude": ("actuator_cmd", "attitude")}.get(case)
t_kill = None
if victim_topic:
    topic, instance = victim_topic
    tk = [float(r["sim_time"]) for r in csv.DictReader(open(f"{out}/csv/{topic}.csv"))
          if instance is None or r.get("instance", instance) == instance]
    if tk and tk[-1] < t[-1] - 1.0: t_kill = tk[-1]
# The fault's moment: the first failsafe entry within 0.5 s of the kill, else
# the kill; without a victim's topic (inject) the
# first entry after the fault's wall time (sim time runs with wall time,
# behind it by the start-up and the stalls the plant's clock pauses for),
# else that moment. A machine stall's own hold before the fault is not it.
t_from, t_to = (t_kill - 0.05, t_kill + 0.5) if t_kill is not None else (fault_sim - 1.0, math.inf)
t_fault = next((t[i] for i in range(len(t)) if fs[i] != 0 and t_from <= t[i] <= t_to),
               t_kill if t_kill is not None else fault_sim - 0.5)
i_fault = min(range(len(t)), key=lambda i: abs(t[i] - t_fault))
# Clusters of 20-40 ms machine stalls can drive the 1 kHz attitude loop into
# a pitch oscillation by themselves: the tilt is machine-judged; falling,
# drifting away, a non-finite state are not.
j.timing(max(tilt) < 45.0, f"tilt max {max(tilt):.1f} deg < 45")
end = p[-1]
hover = (0.0, 0.0, height)
vx, vy = float(rows[-1]["vx"]), float(rows[-1]["vy"])
holding = case == "trajectory" and math.hypot(vx, vy) < 0.2 and abs(v[-1]) < 0.2 and end[2] > 1.0
kept_flying = (math.dist(end, hover) < 0.3 or holding) and t[-1] > t_fault + 5.0
landed = [i for i in range(i_fault, len(p)) if p[i][2] <= 1e-6]
if case == "plant_recorder":
    outcome = f"recording readable up to t={t[-1]:.2f}, the plant killed after it"
    j.check(t[-1] >= fault_sim - 2.0, f"the recording reaches the recorder's kill at about t={fault_sim:.2f} (ends t={t[-1]:.2f})")
elif kept_flying:
    outcome = f"kept flying, end {end[0]:.2f},{end[1]:.2f},{end[2]:.2f}"
elif landed:
    i = landed[0]
    drift = math.dist(p[i][:2], p[i_fault][:2])
    speed = abs(v[i - 1])
    outcome = f"landed at t={t[i]:.2f} {drift:.2f} m from the fault at {speed:.2f} m/s"
    j.check(drift < 2.0, f"landed {drift:.2f} m from the fault (< 2)")
    j.check(speed < 0.5, f"touch-down {speed:.2f} m/s (< 0.5)")
else:
    outcome = f"neither flying on nor landed: end {end}"
    j.check(False, outcome)
levels = [t[i] - t_fault for i in range(i_fault, len(t)) if tilt[i] < 2.0]
print(f"{case:18s} fault t={t_fault:6.2f}  tilt max {max(tilt[i_fault:] or [0]):5.1f} deg  {outcome}"
      + ("" if not levels else f"  level after {levels[0]*1e3:.0f} ms"))
if case == "inject":
    n = summary["rejected"]["plant"]["quad/attitude/actuator_cmd"]
    ev = summary.get("events", [])
    j.check(n > 1000, f"plant rejected {n} injected actuator_cmd samples (> 1000 of ~2000)")
    for reason in ("non-finite", "out of range"):
        j.check(any(f"rejected actuator_cmd from 'inject': {reason}" in e for e in ev), f"a '{reason}' rejection event")
j.finish()
PY
  grep -v '^ok   ' "$out/verdict.txt" | tee -a "$summary"
}
# Two cases fly at once, each a stack of its own on a domain of its own (the
# second's 1 kHz chain on the other CPU, as up.sh turns a fleet's second
# vehicle): two independent faults in one flight's time. Both stacks start
# together; the faults run in time order; each case's moments count from its
# own start.
start_case() {  # case slot: its stack started, then its start mark in $run/CASE/t0_ns
  local c="$1" k="$2" extra=()
  [ "$c" = estimator ] && extra+=(--set estimator.kind=ekf)  # flies on it (docs/estimation.md)
  [ "$k" = 1 ] && extra+=(--chain-cpu 0)
  "$root/deploy/up.sh" --profile "$root/deploy/profiles/hover.yaml" --out "$run/$c" --domain "${case_domain[$k]}" --duration 15 \
      --set scenario.takeoff_height_m=$height_m --set scenario.takeoff_time_s=3 \
      --set failsafe.descent_rate_m_s=1.0 --set failsafe.land_height_m=0.5 --restart never "${extra[@]}" >/dev/null || return 1
  # The mark is the flight's start, sim 0: the plant's log stamp of its first command.
  local i line now_ns now_tod
  for i in $(seq 1 100); do line=$(grep -am1 "first actuator command" "$run/$c/logs/plant.log") && break; sleep 0.05; done
  [ -n "$line" ] || { echo "$c: the flight did not start"; return 1; }
  now_ns=$(date +%s%N) now_tod=$(date +%H:%M:%S.%N)
  local since_ms  # from that stamp to now, across midnight too (logstamp.py's rule; awk: no Python start in the flight)
  since_ms=$(awk -v now="$now_tod" -v line="$line" 'function ms(t, p) { split(t, p, ":"); return (p[1] * 3600 + p[2] * 60 + p[3]) * 1000 }
    BEGIN { sub(/^\[/, "", line); sub(/\].*/, "", line); printf "%d\n", (ms(now) - ms(line) + 86400000) % 86400000 }')
  echo $(( now_ns - since_ms * 1000000 )) > "$run/$c/t0_ns"
}
faults_of() {  # case: its faults, "OFFSET_MS ACTION" after its planned moment
  case "$1" in
    inject) echo "0 inject" ;;
    plant_recorder) echo "0 kill recorder"; echo "1000 kill plant" ;;
    *) echo "0 kill $1" ;;
  esac
}
declare -A t0_of at_of fault_ns_of
set -- $cases
while [ $# -gt 0 ]; do
  round=("$1") starting=() injecting=(); shift
  [ $# -gt 0 ] && { round+=("$1"); shift; }
  for k in "${!round[@]}"; do start_case "${round[$k]}" "$k" & starting+=($!); done
  for k in "${!round[@]}"; do
    wait "${starting[$k]}" || fail "${round[$k]}: its stack did not start"
    read -r t0_of[$k] < "$run/${round[$k]}/t0_ns"
    at_of[$k]=$(( 4000 + RANDOM % 1000 ))  # a random moment of the steady hover (at 3 m from 3 s)
  done
  plan=$(for k in "${!round[@]}"; do  # "WHEN_NS SLOT ACTION", in time order
    faults_of "${round[$k]}" | while read -r offset action; do echo "$(( t0_of[$k] + (at_of[$k] + offset) * 1000000 )) $k $action"; done
  done | sort -n)
  while read -r when_ns k action; do
    c="${round[$k]}" out="$run/${round[$k]}" dom=${case_domain[$k]} t0_ns=${t0_of[$k]}
    sleep_to_ms $(( (when_ns - t0_ns) / 1000000 ))
    now_ns=$(date +%s%N)
    [ -n "${fault_ns_of[$c]:-}" ] || fault_ns_of[$c]=$now_ns  # the fault's moment as it came
    echo "$c: $action at +$(( (now_ns - t0_ns) / 1000000 )) ms (planned +$(( (when_ns - t0_ns) / 1000000 )))" >> "$out/kill.txt"
    case "$action" in
      inject) { inject nan && inject range; } & injecting+=($!) ;;
      kill\ *) v=${action#kill }
        echo "$(date +%s.%N) kill -KILL $(cat "$out/pids/$v.pid") ($v)" >> "$out/kill.txt"
        kill -KILL "$(cat "$out/pids/$v.pid")" ;;
    esac
  done <<<"$plan"
  for p in "${injecting[@]}"; do wait "$p" || fail "inject: see above"; done
  # The rest of each flight, then every process but the victims must still be alive.
  for k in "${!round[@]}"; do
    c="${round[$k]}" out="$run/${round[$k]}" t0_ns=${t0_of[$k]}
    sleep_to_ms $(( flight_end_s * 1000 ))
    victims=" $(faults_of "$c" | awk '$2 == "kill" {printf "%s ", $3}')"
    for f in "$out"/pids/*.pid; do
      name=$(basename "$f" .pid)
      [[ "$victims" == *" $name "* ]] && continue
      alive "$(cat "$f")" || { tail -5 "$out/logs/$name.log"; fail "$c: $name died after the fault"; }
    done
  done
  # Both stacks stop together: neither recorder's summary holds the other's shutdown.
  stopping=()
  for c in "${round[@]}"; do "$root/deploy/down.sh" "$run/$c" >/dev/null 2>&1 & stopping+=($!); done
  wait "${stopping[@]}"
  for c in "${round[@]}"; do check_case "$c"; done
  # This round's processes are gone: free their shared-memory files before the next.
  command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1 || true
done
echo "kill matrix:"
cat "$summary"
