#!/usr/bin/env bash
# tests/integration/lib.sh's watchdog (QUAD_TEST_TIMEOUT_S): a test that
# outlives its time kills what it waits for, a command substitution's
# process included, and exits 124 through its clean-up; a test that ends in
# time leaves no watchdog behind, and a bare `wait` does not wait for it.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
tmp="$(mktemp -d)"
trap 'for f in "$tmp"/*.pid; do [ -f "$f" ] && kill "$(cat "$f")" 2>/dev/null; done; rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }
source "$root/deploy/lib.sh"  # alive: a zombie is gone
gone() { local i; for (( i = 0; i < 50; i++ )); do alive "$1" || return 0; sleep 0.02; done; return 1; }

cat > "$tmp/hung.sh" <<SH
source "$root/tests/integration/lib.sh"
out=\$(echo \$BASHPID > "$tmp/hung.pid"; exec sleep 37)
echo "not reached"
SH
start=$(date +%s%N)
out=$(QUAD_TEST_TIMEOUT_S=1 QUAD_TEST_NAME=hung bash "$tmp/hung.sh" 2>&1); rc=$?
took_ms=$(( ($(date +%s%N) - start) / 1000000 ))
[ "$rc" = 124 ] || bad "a hung test exited $rc, expected 124: $out"
grep -q "FAIL: hung timed out after 1 s" <<<"$out" || bad "a hung test's output names no timeout: $out"
grep -q "not reached" <<<"$out" && bad "the hung test went on after its timeout"
(( took_ms < 10000 )) || bad "the hung test took $took_ms ms to stop"
if [ -s "$tmp/hung.pid" ]; then gone "$(cat "$tmp/hung.pid")" || bad "the hung command substitution's process still runs"
else bad "the hung test recorded no pid"; fi
echo "ok   a hung test stops after its time: exit $rc in $took_ms ms, its waited-for process killed"

cat > "$tmp/quick.sh" <<SH
source "$root/tests/integration/lib.sh"
echo "\$watchdog_pid" > "$tmp/watchdog.pid"
cat /proc/\$watchdog_pid/task/*/children > "$tmp/watchdog_sleep.pid"
SH
out=$(QUAD_TEST_TIMEOUT_S=60 bash "$tmp/quick.sh" 2>&1); rc=$?
[ "$rc" = 0 ] || bad "a quick test exited $rc: $out"
for f in watchdog watchdog_sleep; do
  pid=$(tr -d ' \n' < "$tmp/$f.pid")
  [ -n "$pid" ] || { bad "no $f pid recorded"; continue; }
  gone "$pid" || bad "the $f ($pid) outlived a test that ended in time"
done
echo "ok   a test that ends in time leaves neither its watchdog nor the watchdog's sleep"

cat > "$tmp/bare_wait.sh" <<SH
source "$root/tests/integration/lib.sh"
sleep 0.2 &
wait  # its own jobs only: the watchdog is none of them
SH
start=$(date +%s%N)
out=$(QUAD_TEST_TIMEOUT_S=30 bash "$tmp/bare_wait.sh" 2>&1); rc=$?
took_ms=$(( ($(date +%s%N) - start) / 1000000 ))
{ [ "$rc" = 0 ] && (( took_ms < 10000 )); } || bad "a test's bare wait: exit $rc after $took_ms ms (waited for the watchdog?): $out"
echo "ok   a test's bare wait does not wait for the watchdog ($took_ms ms)"
exit $fail
