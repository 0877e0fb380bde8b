# Shared set-up for the integration tests: a run folder and a DDS domain of
# this test's own, and a cleanup that stops only the processes it started
# (by pid file) and cleans shared-memory files, even when the test fails.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${BUILD_DIR:-$root/build}"
source "$root/deploy/lib.sh"
run="$(mktemp -d /tmp/quad_it.XXXXXX)"
touch "$run/.started"  # data-sharing segments newer than this are the test's
# Under tests/run.sh's ctest -j2 a SHARED test (CMakeLists.txt) runs beside one
# other on a stack slot of its own (tests/stacks.json): DDS domains apart from
# its neighbour's, and its flight's 1 kHz chain on the other CPU (up.sh "${stack_cpu[@]}").
stack_slot=0
[[ "${CTEST_RESOURCE_GROUP_0_STACK:-}" =~ id:([0-9]+) ]] && stack_slot=${BASH_REMATCH[1]}
domain=$(( 30 + stack_slot * 49 + $$ % 49 ))
stack_cpu=()
[ "$stack_slot" = 1 ] && [ "$(nproc)" -gt 1 ] && stack_cpu=(--chain-cpu 0)
export QUAD_DOMAIN_ID="$domain"
# The machine-judged checks' helper (judge.py) for the tests' Python, and the
# test's name in its WAIVED lines (docs/testing.md#machine-judged-checks).
export PYTHONPATH="$root/tests/integration${PYTHONPATH:+:$PYTHONPATH}"
export QUAD_TEST_NAME="${QUAD_TEST_NAME:-$(basename "$0" .sh)}"
SKIP=77  # ctest's skip code: the test's main claim was waived (judge.py)
# A test that kills a component sets expect_restarts=1; in any other, a
# supervisor restart is a crash the restart would otherwise hide: it fails.
expect_restarts=0
# Every process below pid $1, deepest first (the kernel's children lists).
descendants() {
  local c
  for c in $(cat /proc/"$1"/task/*/children 2>/dev/null); do descendants "$c"; echo "$c"; done
}
# Under ctest (QUAD_TEST_TIMEOUT_S, below the test's TIMEOUT, CMakeLists.txt)
# a test that outlives its time stops itself: ctest's own kill reaches only
# this shell, and the stack, started by up.sh, would fly on beside the next
# test. The watchdog kills what this shell waits for (by pid), so that the
# EXIT trap below runs and down.sh stops the stack by its pid files. It is
# no child of this shell: a test's bare `wait` does not wait for it.
watchdog_pid=""
if [[ "${QUAD_TEST_TIMEOUT_S:-}" =~ ^[0-9]+$ ]]; then
  test_shell=$$
  (
    (
      exec </dev/null >/dev/null 2>&1  # holds none of ctest's pipes
      sleep "$QUAD_TEST_TIMEOUT_S"
      waited_for=$(descendants "$test_shell")  # before the clean-up starts its own
      touch "$run/.timed_out"
      kill -TERM "$test_shell"
      for p in $waited_for; do kill -KILL "$p"; done
    ) &
    echo $! > "$run/.watchdog.pid"
  )
  read -r watchdog_pid < "$run/.watchdog.pid"
  trap 'exit 124' TERM
fi
keep_on_failure() {
  local rc=$?
  if [ -n "$watchdog_pid" ]; then
    if [ -f "$run/.timed_out" ]; then
      for (( i = 0; i < 50; i++ )); do alive "$watchdog_pid" || break; pause 0.1; done  # its kills done
      echo "FAIL: $QUAD_TEST_NAME timed out after $QUAD_TEST_TIMEOUT_S s: what it waited for was killed, its stack is stopped"
      rc=124
    else
      kill $(descendants "$watchdog_pid") "$watchdog_pid" 2>/dev/null || true
    fi
  fi
  # A test's own clean-up beyond its processes (a network namespace, say): cleanup_hook=FUNCTION.
  [ -n "${cleanup_hook:-}" ] && { "$cleanup_hook" 2>/dev/null || true; }
  "$root/deploy/down.sh" "$run" --timeout 3 >/dev/null 2>&1 || true
  if { [ $rc -eq 0 ] || [ $rc -eq $SKIP ]; } && [ "$expect_restarts" = 0 ] && grep -qs '"event": "restart"' "$run/supervisor.jsonl"; then
    echo "FAIL: a component crashed and was restarted by its supervisor:"; grep '"restart"' "$run/supervisor.jsonl"
    rc=1
  fi
  if [ $rc -ne 0 ] && [ $rc -ne $SKIP ]; then
    echo "---- FAILED (rc $rc); last log lines from $run/logs:"
    for f in "$run"/logs/*.log; do [ -f "$f" ] && { echo "== $f"; tail -n 8 "$f"; }; done
  fi
  command -v fastdds >/dev/null 2>&1 && fastdds shm clean >/dev/null 2>&1 || true
  clean_shm_files "$run/.started"
  # KEEP_FAILED=DIR keeps a failed test's run folder there (debugging).
  if [ $rc -ne 0 ] && [ $rc -ne $SKIP ] && [ -n "${KEEP_FAILED:-}" ]; then mkdir -p "$KEEP_FAILED" && cp -r "$run" "$KEEP_FAILED/"; fi
  rm -rf "$run"
  exit $rc
}
trap keep_on_failure EXIT
fail() { echo "FAIL: $*"; exit 1; }
# Fails unless every component of the run is still running ("NAME died[ WHEN]").
# The run folder is $run, or $flight_dir when a test flies several (one folder each).
all_alive() {  # builtins only, like the watch below (deploy/lib.sh)
  local f pid
  for f in "${flight_dir:-$run}"/pids/*.pid; do
    read -r pid < "$f" || continue
    alive "$pid" || { f=${f##*/}; fail "${f%.pid} died${1:+ $1}"; }
  done
}
# Waits (at most 60 s) until the recorder's status line (of ${flight_dir:-$run}) reports sim time
# $1 s, failing as soon as any process of the run has died. A vehicle process's
# recorder logs into vehicle.log under its own name.
wait_flight_end() {  # starts no process while the flight runs (deploy/lib.sh)
  local end_s="$1" i log_fd dir="${flight_dir:-$run}" status="sim "
  ms_of "$end_s"; local end_ms=$REPLY
  if [ -f "$dir/logs/recorder.log" ]; then exec {log_fd}< "$dir/logs/recorder.log"
  else exec {log_fd}< "$dir/logs/vehicle.log"; status="] [recorder] [info] sim "; fi
  tail_line=""
  for (( i = 0; i < 60; i++ )); do
    pause 1
    all_alive
    tail_follow "$log_fd" "$status"
    if status_sim_ms "$tail_line" && (( REPLY >= end_ms )); then exec {log_fd}<&-; return 0; fi
  done
  exec {log_fd}<&-
  return 1
}
source "$root/tools/npm_checks.sh"  # npm_checks: the npm folder of a test's independent clients
