#!/usr/bin/env bash
# deploy/lib.sh's watch helpers, which the scripts call while a stack flies:
# what each returns, and that none of them starts a process (strace: no clone,
# fork or exec), since on this kernel a fork holds the real-time threads of
# its CPU (docs/realtime.md#scheduling).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
source "$root/deploy/lib.sh"
tmp="$(mktemp -d)"
zombie_parent=""
trap '[ -n "$zombie_parent" ] && kill "$zombie_parent" 2>/dev/null; rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }

# alive: this shell yes; a pid that is gone no; a zombie no, though kill -0 reaches it.
alive $$ || bad "alive: this shell is not alive"
sleep 0.01 & gone=$!; wait "$gone"
alive "$gone" && bad "alive: exited pid $gone is alive"
( sleep 0.05 & exec sleep 30 ) & zombie_parent=$!  # the inner sleep: a child its parent never reaps
zombie=""
for _ in $(seq 50); do
  zombie=$(cat "/proc/$zombie_parent/task/$zombie_parent/children" 2>/dev/null | tr -d ' ')
  [ -n "$zombie" ] && [ "$(awk '{print $3}' "/proc/$zombie/stat" 2>/dev/null)" = Z ] && break
  sleep 0.05
done
if [ -n "$zombie" ] && kill -0 "$zombie" 2>/dev/null; then
  alive "$zombie" && bad "alive: zombie $zombie is alive"
else
  bad "no zombie to test against"
fi

# pause: sleeps about as long as asked.
now_us; t0=$REPLY; pause 0.3; now_us
elapsed_ms=$(( (REPLY - t0) / 1000 ))
{ [ "$elapsed_ms" -ge 280 ] && [ "$elapsed_ms" -lt 2000 ]; } || bad "pause 0.3 took $elapsed_ms ms"

# ms_of: seconds with or without decimals.
for case in "12.345 12345" "7 7000" "0.05 50" "3.1 3100" "50.0004 50000"; do
  ms_of "${case% *}"; [ "$REPLY" = "${case#* }" ] || bad "ms_of ${case% *} = $REPLY, want ${case#* }"
done

# status_sim_ms: a recorder status line's sim time; none in another line.
status_sim_ms "[12:00:00.000] [recorder] [info] sim  12.34 s | pos error 1.0 mm" && [ "$REPLY" = 12340 ] ||
    bad "status_sim_ms: '$REPLY', want 12340"
status_sim_ms "[recorder] [info] waiting for the simulation" && bad "status_sim_ms found a sim time in a line without one"

# tail_follow: only what came since, the last whole line that matches; a line
# still being written waits for its end.
log="$tmp/log"; : > "$log"; exec {log_fd}< "$log"
tail_line=""
printf 'x sim 1\nother\nx sim 2 par' >> "$log"; tail_follow "$log_fd" "sim "
[ "$tail_line" = "x sim 1" ] || bad "tail_follow: '$tail_line', want 'x sim 1'"
tail_follow "$log_fd" "sim "; [ "$tail_line" = "x sim 1" ] || bad "tail_follow without news changed to '$tail_line'"
printf 'tial\nnothing\n' >> "$log"; tail_follow "$log_fd" "sim "
[ "$tail_line" = "x sim 2 partial" ] || bad "tail_follow across a partial line: '$tail_line'"

# None of them starts a process (after pause's one-time pipe).
# parse_options: values, flags, repeated values, --help, unknown and missing.
opts() { bash -c 'source "$1/deploy/lib.sh"; shift; seconds=5 big_seconds=0 force=0 point=()
  parse_options 2,3 "seconds big-seconds force! point+" "$@"
  echo "$seconds $big_seconds $force ${#point[@]} ${point[*]}"' opts_test "$root" "$@" 2>&1; }
[ "$(opts --seconds 9 --big-seconds 4 --force --point a --point "b c")" = "9 4 1 2 a b c" ] ||
  bad "parse_options: got '$(opts --seconds 9 --big-seconds 4 --force --point a --point "b c")'"
[ "$(opts)" = "5 0 0 0 " ] || bad "parse_options: defaults changed: '$(opts)'"
out=$(opts --bogus); rc=$?
[ "$rc" = 2 ] && [[ $out == *"unknown option '--bogus'"* ]] || bad "parse_options --bogus: rc $rc, '$out'"
out=$(opts --seconds); rc=$?
[ "$rc" = 2 ] && [[ $out == *"--seconds expects a value"* ]] || bad "parse_options --seconds (no value): rc $rc, '$out'"
out=$(opts --force 1); rc=$?
[ "$rc" = 2 ] && [[ $out == *"unknown option '1'"* ]] || bad "parse_options: a flag took a value: rc $rc, '$out'"

if command -v strace >/dev/null; then
  marker="$tmp/marker"
  strace -f -qq -e trace=clone,clone3,fork,vfork,execve,openat -o "$tmp/strace" bash -c '
    source "$1/deploy/lib.sh"; pause 0.01; : > "$2"
    alive $$; alive 1; pause 0.05; ms_of 1.5; now_us; exec {fd}< "$3"; tail_line=""; tail_follow "$fd" "sim "; status_sim_ms "x sim 1.5 s" || true
    : > "$2.end"' _ "$root" "$marker" "$log"
  started=$(awk -v m="\"$marker\"" '/openat\(/ && index($0, m) { on = 1; next } on && /(clone|fork|execve)\(/ { n++ } END { print n + 0 }' "$tmp/strace")
  grep -q "marker.end" "$tmp/strace" || bad "strace saw no end of the traced helpers"
  [ "$started" = 0 ] || { bad "the helpers started $started processes:"; grep -E "clone|fork|execve" "$tmp/strace" | tail -5; }
else
  echo "note: no strace; the no-process check skipped"
fi

[ "$fail" = 0 ] && echo "deploy lib helpers: ok"
exit "$fail"
