#!/usr/bin/env bash
# Command-line conventions (docs/command-line.md), for every tool and node:
# --help (also after a subcommand) prints the usage on stdout and exits 0,
# --version prints "<tool> <version>" and exits 0, an unknown option exits 2
# with the reason and the usage on stderr. None of these starts a participant.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail=0
bad() { echo "FAIL: $*"; fail=1; }

check() {  # check NAME ARGS... : the conventions for one command line
  local name="$1"; shift
  local bin="$build_dir/$name"
  [ -x "$bin" ] || { bad "$bin not built"; return; }
  "$bin" "$@" --help >"$tmp/out" 2>"$tmp/err"; local rc=$?
  [ "$rc" = 0 ] || bad "$name $* --help exits $rc"
  grep -q '^usage:' "$tmp/out" || bad "$name $* --help prints no usage on stdout"
  "$bin" "$@" --version >"$tmp/out" 2>&1; rc=$?
  [ "$rc" = 0 ] || bad "$name $* --version exits $rc"
  grep -qE "^$name [0-9]+\.[0-9]+\.[0-9]+$" "$tmp/out" || bad "$name --version prints '$(head -c 80 "$tmp/out")'"
  "$bin" "$@" --no-such-option >"$tmp/out" 2>"$tmp/err"; rc=$?
  [ "$rc" = 2 ] || bad "$name $* --no-such-option exits $rc (want 2)"
  grep -q 'no-such-option' "$tmp/err" || bad "$name $*: the error does not name the option"
  grep -q 'usage:' "$tmp/err" || bad "$name $*: no usage with the error"
}

for t in quadsim quad-report quad-supervise bench_pingpong quad-plant quad-sensors quad-estimator quad-observer quad-attitude \
         quad-position quad-trajectory quad-recorder quad-probe quad-link; do
  check "$t"
done
check quadctl
for sub in status "swap attitude" "set position" "promote attitude_b" "inject nan"; do
  # shellcheck disable=SC2086
  check quadctl $sub
done
[ "$fail" = 0 ] && echo "cli: --help 0, --version 0, bad option 2 with the usage, for every tool, node and quadctl subcommand"
exit "$fail"
