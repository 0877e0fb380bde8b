#!/usr/bin/env bash
# A loop gives way to its own starved inputs (docs/realtime.md#starved-inputs,
# common/starvation_guard.hpp). figure8 flights of the default profile, each
# with six squeezes of the 1 kHz chain's CPU (tools/squeeze.py: FIFO 99, a
# share of every ms for 40 ms, every 1.2 s from 4 s) that leave the CPU less
# than the chain's loops (FIFO 80) take with their deliveries, so their
# receive threads (FIFO 70) below them starve unless the loops give way.
#   - the guard off (runtime.starved_after_releases=0), the control, first:
#     the plant's commands stop for most of each squeeze, at least two holds
#     in the six, so the squeeze starves and the guard is what carries the
#     chain through it;
#   - the guard on (the default), the same squeezes: the chain keeps flowing
#     through each: at most one failsafe hold in the six, and the chain's
#     loops report that they gave way.
# The share that starves the chain depends on how fast the VM runs at the
# moment: the control flies at 85 % of each ms, again at 89 % if that did not
# starve it, and the guard at the share that did. A control that is not
# starved at either shows nothing about the guard: WAIVED, skipped (77).
source "$(dirname "$0")/lib.sh"
last_cpu=$(( $(nproc) - 1 ))
[ "$last_cpu" -ge 1 ] || { echo "SKIP: one CPU (the chain and the rest share it)"; exit 77; }

# Stop every flight's processes and the squeezer too when the test fails half-way.
squeezer=""
stop_flights() {
  local rc=$?
  [ -n "$squeezer" ] && kill "$squeezer" 2>/dev/null || true
  for d in "$run"/*/; do [ -d "$d/pids" ] && { "$root/deploy/down.sh" "$d" --timeout 3 >/dev/null 2>&1 || true; }; done
  ( exit $rc )
  keep_on_failure
}
trap stop_flights EXIT

# fly NAME [--set k=v ...]: one 20 s flight with the squeezes; prints the
# failsafe holds inside the squeezes' window and the chain's yields.
fly() {
  local name="$1"; shift
  local out="$run/$name"
  "$root/deploy/up.sh" --profile "$root/deploy/profiles/default.yaml" --out "$out" --domain "$domain" --duration 13 "$@" >/dev/null
  local i
  for i in $(seq 1 200); do grep -qa "first actuator command" "$out/logs/plant.log" && break; pause 0.05; done
  grep -qa "first actuator command" "$out/logs/plant.log" || fail "$name: the flight did not start"
  # The squeezer is started before the flight's steady part (it forks nothing later).
  "$root/tools/squeeze.py" --cpu "$last_cpu" --start-in 4 --every 1.2 --length-ms 40 --duty "$duty" --count 6 \
      > "$out/squeezes.txt" 2>&1 &
  squeezer=$!
  flight_dir="$out" wait_flight_end 12.5 || fail "$name: the flight did not reach 12.5 s"
  wait "$squeezer" || fail "$name: the squeezer failed: $(cat "$out/squeezes.txt")"
  squeezer=""
  "$root/deploy/down.sh" "$out" >/dev/null
  [ "$(grep -c '^squeeze' "$out/squeezes.txt")" = 6 ] || fail "$name: not six squeezes: $(cat "$out/squeezes.txt")"
  # Holds from the first squeeze (sim ~4 s after the first command) to the end.
  holds=$({ grep -a "event: t=.* failsafe hold" "$out/logs/plant.log" || true; } | sed -n 's/.*event: t=\([0-9.]*\) .*/\1/p' |
          awk '$1 >= 3.0 && $1 <= 12.0 { n++ } END { print n + 0 }')
  yields=0
  local c v
  for c in plant sensors observer attitude; do
    v=$(sed -n 's/.*yielded to starved inputs \([0-9]*\).*/\1/p' "$out/logs/$c.log" | tail -1)
    [ -n "$v" ] || fail "$name: $c's exit summary has no yield count"
    yields=$(( yields + v ))
  done
  echo "$name: $holds failsafe holds in the six squeezes, the chain's loops gave way $yields times"
}

starved_holds=2  # the control's holds that show the squeeze starves the chain
for duty in 0.85 0.89; do
  fly "control-$duty" --set runtime.starved_after_releases=0
  [ "$holds" -ge "$starved_holds" ] && break
done
control_holds=$holds control_yields=$yields
guard_holds=0 guard_yields=0 summary="$run/control-$duty/summary.json"
if [ "$control_holds" -ge "$starved_holds" ]; then  # else nothing to show: waived below
  fly guard
  guard_holds=$holds guard_yields=$yields summary="$run/guard/summary.json"
fi
echo "squeezes of $duty of each ms"

[ "$control_yields" = 0 ] || fail "the control's loops gave way $control_yields times with the guard off"
python3 - "$summary" "$control_holds" "$starved_holds" "$guard_holds" "$guard_yields" "$duty" <<'PY'
import json, os, sys
from judge import Judge
s = json.load(open(sys.argv[1]))
control_holds, starved_holds, guard_holds, guard_yields = (int(x) for x in sys.argv[2:6])
duty = sys.argv[6]
j = Judge(os.environ["QUAD_TEST_NAME"], s)
if control_holds < starved_holds:
    j.waive("the guard carries a starved chain",
                    f"squeezes of {duty} of each ms did not starve the control: {control_holds} holds")
    j.waived_main = True
    j.finish()
j.check(guard_yields >= 6, f"with the guard the chain's loops gave way {guard_yields} times in six squeezes (>= 6)")
j.timing(guard_holds <= 1, f"with the guard {guard_holds} failsafe holds in six squeezes (<= 1; {control_holds} without)", main=True)
j.finish()
PY
echo "ok: the chain's loops gave way to their starved inputs: $guard_holds holds against $control_holds without"
