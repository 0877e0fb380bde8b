#!/usr/bin/env bash
# quad-replay paced into a fresh quad-recorder: every sample of every selected
# topic arrives once, in order, with the recorded bytes (per-topic payload
# hashes of --list); --rate 2 plays in about half the recording's time;
# --start/--end and --topics select exactly; bad input exits 2; a live
# plant on the domain is refused. The controllers' open-loop and lockstep
# re-runs give the recorded outputs bit for bit, and move with a gain. Runs alone
# (RUN_SERIAL): like the live streams, a best-effort replay loses samples
# when other processes hold every CPU (docs/limitations.md).
source "$(dirname "$0")/lib.sh"
mkdir -p "$run/pids" "$run/logs"
replay="$bin/quad-replay"
"$bin/quadsim" --scenario hover --duration 6 --out "$run/src" > /dev/null || fail "quadsim"
src="$run/src/recording.mcap"

expect_2() {  # expect_2 WHAT PATTERN ARGS...: exit 2 and PATTERN in its message
  local what="$1" pattern="$2" out rc; shift 2
  out=$("$replay" "$@" 2>&1) && rc=0 || rc=$?
  [ "$rc" = 2 ] || fail "$what: exit $rc, expected 2 ($out)"
  grep -q "$pattern" <<<"$out" || fail "$what: no '$pattern' in: $out"
}
expect_2 "a missing file" "cannot open" "$run/none.mcap"
expect_2 "a non-MCAP file" "not an MCAP file" "$run/src/summary.json"
expect_2 "rate 0" "rate must be > 0" "$src" --rate 0
expect_2 "an unknown topic" "unknown topic 'quad/nope'" "$src" --topics quad/nope
expect_2 "start after end" "start is after" "$src" --start 4 --end 2
head -c 2000000 "$src" > "$run/cut.mcap"
cut_list=$("$replay" "$run/cut.mcap" --list 2>&1) || fail "--list of a truncated file: exit $?"
grep -q "truncated" <<<"$cut_list" || fail "a truncated file played without saying so: $cut_list"
# A recording cut short keeps its profile (written first): its chunks re-run open loop.
cut_run=$("$replay" "$run/cut.mcap" --in-process --component attitude 2>&1) || fail "open-loop re-run of a truncated file: exit $? ($cut_run)"
grep -q "truncated" <<<"$cut_run" && grep -q "bit-identical" <<<"$cut_run" || fail "truncated re-run: $cut_run"
echo "ok   bad input: missing, non-MCAP, rate 0, unknown topic, start after end exit 2; a truncated file says so and re-runs to its cut"

topics=quad/plant/true_state,quad/sensors/measured_state,quad/observer/disturbance_estimate,quad/trajectory/reference,quad/position/attitude_setpoint,quad/attitude/actuator_cmd
# play ARGS... into a fresh recorder; its recording in $run/dst<N>, the replay's output in $run/play<N>.log.
# The recorder as up.sh runs it, on SCHED_FIFO: at SCHED_OTHER beside a busy
# CPU its receive thread waited 50-70 ms at times and the socket overflowed.
recorder=("$bin/quad-recorder" --set runtime.realtime=true)
add_recorder_priorities recorder --set  # as up.sh starts it
n=0
# The first paced play and the first lockstep look for a live plant (1.5 s,
# and they find none); the later ones skip that look (--force), as the
# refusal has its own case below.
play() {
  n=$((n + 1))
  "${recorder[@]}" --out "$run/dst$n" > "$run/logs/recorder$n.log" 2>&1 &
  echo $! > "$run/pids/recorder.pid"
  local force=(); [ "$n" -gt 1 ] && force=(--force)
  "$replay" "$src" --realtime --wait-match 10 "${force[@]}" "$@" > "$run/play$n.log" 2>&1 || fail "replay $*: exit $? ($(tail -3 "$run/play$n.log"))"
  stop_pids "$run/pids/recorder.pid"
}
stop_pids() { local pid; read -r pid < "$1"; kill -INT "$pid"; wait "$pid" 2>/dev/null || true; rm -f "$1"; }
# What the receiving recorder counted per topic (lost: sequence gaps; missed at start: before it matched).
counted() { python3 -c 'import json, sys
for t, c in json.load(open(sys.argv[1]))["recorder"].items(): print(f"  {t}: {c}")' "$run/dst$n/summary.json"; grep "timing error" "$run/play$n.log"; }
listing() { "$replay" "$@" --list | grep -v quad/health; }

# Every topic at the recorded pace (1 kHz streams: 4 300 samples/s), then
# the 100-200 Hz topics at --rate 2 for the pacing.
play
[ "$(listing "$run/dst$n/recording.mcap")" = "$(listing "$src")" ] || {
  diff <(listing "$src") <(listing "$run/dst$n/recording.mcap") || true; counted; fail "the replayed topics differ from the recording"; }
echo "ok   paced: $(listing "$src" | awk '{ s += $2 } END { print s }') samples on 6 topics arrived once, in order, same bytes"
# The recorder's file holds each topic's batch in turn: the open loop gathers the ticks across them.
"$replay" "$run/dst$n/recording.mcap" --in-process --component attitude > "$run/dst_open.txt" ||
  fail "open loop on the recorder's file: exit $? ($(head -1 "$run/dst_open.txt"))"
grep -q ": 6000 outputs compared, 6000 the same bits" "$run/dst_open.txt" || fail "open loop on the recorder's file: $(head -1 "$run/dst_open.txt")"
grep "timing error" "$run/play$n.log"
slow=(--topics quad/trajectory/reference,quad/position/attitude_setpoint)
play --rate 2 "${slow[@]}"
[ "$(listing "$run/dst$n/recording.mcap")" = "$(listing "$src" "${slow[@]}")" ] || { counted; fail "--rate 2: the replayed topics differ"; }
wall=$(sed -n 's/.*played in \([0-9.]*\) s/\1/p' "$run/play$n.log")
awk -v w="$wall" 'BEGIN { exit !(w > 2.4 && w < 4.5) }' || fail "--rate 2 played 6 s of recording in $wall s (expected about 3)"
echo "ok   --rate 2: 6 s of recording played in $wall s, every sample once"

sel=(--start 2 --end 4 --topics quad/plant/true_state,quad/trajectory/reference)
play --rate 2 "${sel[@]}"
[ "$(listing "$run/dst$n/recording.mcap")" = "$(listing "$src" "${sel[@]}")" ] || {
  diff <(listing "$src" "${sel[@]}") <(listing "$run/dst$n/recording.mcap") || true; counted; fail "--start/--end/--topics did not select exactly"; }
echo "ok   --start 2 --end 4 --topics true_state,reference: exactly those samples arrived"

# quadctl replay while it plays: pause, a rejected rate, resume, seek.
"${recorder[@]}" --out "$run/dst_ctl" > "$run/logs/recorder_ctl.log" 2>&1 &
echo $! > "$run/pids/recorder.pid"
"$replay" "$src" --wait-match 10 --force > "$run/play_ctl.log" 2>&1 &
echo $! > "$run/pids/replay.pid"
for _ in $(seq 1 100); do grep -q "1.0 of" "$run/play_ctl.log" && break; sleep 0.1; done
ctl() { "$bin/quadctl" replay "$@" 2>&1; }
out=$(ctl pause) || fail "quadctl replay pause: $out"
grep -q "accepted: paused" <<<"$out" || fail "quadctl replay pause: $out"
sleep 1
out=$(ctl rate 0) && fail "quadctl replay rate 0 was accepted: $out"
grep -q "REJECTED: rate expects a factor > 0" <<<"$out" || fail "quadctl replay rate 0: $out"
out=$(ctl resume) || fail "quadctl replay resume: $out"
out=$(ctl seek 5) || fail "quadctl replay seek 5: $out"
read -r replay_pid < "$run/pids/replay.pid"
wait "$replay_pid" || fail "the controlled replay: exit $? ($(tail -3 "$run/play_ctl.log"))"
rm -f "$run/pids/replay.pid"
stop_pids "$run/pids/recorder.pid"
after=$(listing "$run/dst_ctl/recording.mcap" --topics quad/plant/true_state --start 5 --end 6 | awk '{ print $2 }')
total=$(listing "$run/dst_ctl/recording.mcap" --topics quad/plant/true_state | awk '{ print $2 }')
[ "$after" = 1000 ] && [ "$total" -lt 6000 ] || fail "after seek 5: $after samples in [5, 6] s (expected 1000), $total in all (expected fewer than 6000)"
echo "ok   quadctl replay: pause, rate 0 rejected, resume, seek 5 (every sample from 5 s on, $((6000 - total)) skipped)"

"$bin/quad-plant" > "$run/logs/plant.log" 2>&1 &
echo $! > "$run/pids/plant.pid"
expect_2 "a live plant" "live plant" "$src"
stop_pids "$run/pids/plant.pid"
echo "ok   a live plant on the domain: refused (exit 2) with the reason"

# The controllers' stages open loop on the recorded inputs (no DDS).
for c in attitude position; do
  "$replay" "$src" --in-process --component "$c" --csv "$run/$c.csv" > "$run/$c.txt" || fail "$c open loop: exit $? ($(tail -2 "$run/$c.txt"))"
  grep -q "bit-identical" "$run/$c.txt" || fail "$c open loop: $(tail -1 "$run/$c.txt")"
  "$replay" "$src" --in-process --component "$c" --csv "$run/$c.again.csv" > /dev/null || fail "$c open loop, again"
  cmp -s "$run/$c.csv" "$run/$c.again.csv" || fail "$c open loop: two runs differ"
  gain=gains.$c.tau1=$([ "$c" = attitude ] && echo 600 || echo 2)
  "$replay" "$src" --in-process --component "$c" --set "$gain" --record "$run/$c.gain.mcap" > "$run/$c.gain.txt" && rc=0 || rc=$?
  [ "$rc" = 1 ] || fail "$c open loop with $gain: exit $rc, expected 1 (differs)"
  # --record: the recorded and the re-run outputs, one sample each per compared tick.
  n=$(sed -n 's/.*: \([0-9]*\) outputs compared.*/\1/p' "$run/$c.gain.txt")
  out_topic=$([ "$c" = attitude ] && echo quad/attitude/actuator_cmd || echo quad/position/attitude_setpoint)
  "$replay" "$run/$c.gain.mcap" --list > "$run/$c.gain.list" || fail "$c --record: its MCAP does not read back"
  for t in "$out_topic" "replay/$out_topic"; do
    grep -qE "^$t +$n samples" "$run/$c.gain.list" || fail "$c --record: no $n samples on $t: $(cat "$run/$c.gain.list")"
  done
  python3 - "$run/$c.gain.txt" <<'PY' || fail "$c open loop with a changed gain: no field moved"
import sys
rows = [l.split() for l in open(sys.argv[1]) if l.startswith("  ") and "[" in l.split()[0]]
assert max(float(r[1]) for r in rows) > 0, rows
PY
  echo "ok   $c open loop: $(sed -n 's/.*: \([0-9]*\) outputs compared.*/\1/p' "$run/$c.txt") outputs the recorded bits, twice the same; $gain moves them (exit 1)"
done
expect_2 "an unknown component" "attitude or position" "$src" --in-process --component yaw

# Lockstep over DDS: a running controller fed one recorded tick at a time.
lockstep() {  # lockstep COMPONENT NAME [node options...]: its output in $run/NAME.txt, its CSV in $run/NAME.csv
  local c="$1" name="$2" rc; shift 2
  "$bin/quad-$c" --profile "$run/src/profile.yaml" --set runtime.lockstep=true "$@" > "$run/logs/${c}_$name.log" 2>&1 &
  echo $! > "$run/pids/$c.pid"
  local force=(); [ "$name" = attitude_ls1 ] || force=(--force)
  "$replay" "$src" --lockstep --component "$c" --csv "$run/$name.csv" "${force[@]}" > "$run/$name.txt" 2>&1 && rc=0 || rc=$?
  stop_pids "$run/pids/$c.pid"
  return $rc
}
for c in attitude position; do
  gain=gains.$c.tau1=$([ "$c" = attitude ] && echo 600 || echo 2)
  lockstep "$c" "${c}_ls1" || fail "$c lockstep: exit $? ($(tail -3 "$run/${c}_ls1.txt"))"
  grep -q "bit-identical" "$run/${c}_ls1.txt" || fail "$c lockstep: $(tail -2 "$run/${c}_ls1.txt")"
  lockstep "$c" "${c}_ls2" || fail "$c lockstep, again: exit $?"
  cmp -s "$run/${c}_ls1.csv" "$run/${c}_ls2.csv" || fail "$c lockstep: two runs differ"
  lockstep "$c" "${c}_ls_gain" --set "$gain" && fail "$c lockstep with $gain gave the recorded bits"
  grep -q "differs from the recording" "$run/${c}_ls_gain.txt" || fail "$c lockstep with $gain: $(tail -2 "$run/${c}_ls_gain.txt")"
  echo "ok   lockstep over DDS: quad-$c reproduces $(sed -n 's/.*: \([0-9]*\) outputs compared.*/\1/p' "$run/${c}_ls1.txt") recorded outputs bit for bit, twice the same ($(grep -o '[0-9]* ticks/s' "$run/${c}_ls1.txt")); with $gain they differ"
done
