#!/usr/bin/env bash
# The README's test command: set-up, configure, build, the machine's own
# timing, then every test (docs/testing.md). The real-process flights run one
# at a time (they measure timing on a 2-core machine), the rest two at once;
# each test uses DDS domain ids of its own. Ends with the machine's figures, every check
# that was waived because the machine was out of spec, and their count.
# Extra arguments go to ctest (e.g. -R kill_matrix, -L fast).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
started=$(date +%s)
"$root/tools/setup.sh"
if [ "$(id -u)" -ne 0 ]; then
  echo "tests: not root: the flights run without SCHED_FIFO, the placement and priority checks fail, and the" >&2
  echo "       namespace, softirq and [fifo] tests skip; run as root (docs/testing.md lists what needs it)" >&2
fi
echo "== build ($build)"
"$root/tools/build.sh"
mkdir -p "$build/Testing"
echo "== the machine's own timing (10 s, nothing of ours running)"
machine=$("$root/tools/machine_check.sh" 10 --json "$build/Testing/machine.json")
echo "$machine"
export QUAD_WAIVED_LOG="$build/Testing/waived.log"
: > "$QUAD_WAIVED_LOG"
cd "$build"
tests_started=$(date +%s)
set +e
# Two at a time on two CPUs: the real-time flights alone, the tests that judge
# no timing two at once, each on a stack slot of its own (CMakeLists.txt SHARED).
jobs=1; [ "$(nproc)" -gt 1 ] && jobs=2
ctest --output-on-failure --timeout 600 -j "$jobs" --resource-spec-file "$root/tests/stacks.json" "$@"
rc=$?
set -e
ended=$(date +%s)
echo "== summary"
echo "$machine"
waived=$(grep -c '^WAIVED:' "$QUAD_WAIVED_LOG" || true)
[ "$waived" -gt 0 ] && grep '^WAIVED:' "$QUAD_WAIVED_LOG"
echo "$waived checks waived (each with its reason above: docs/testing.md#machine-judged-checks)"
echo "tests $(( ended - tests_started )) s, in all $(( ended - started )) s; ctest exit $rc"
exit $rc
