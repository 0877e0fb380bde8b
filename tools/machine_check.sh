#!/usr/bin/env bash
# The machine's own timing, before anything of ours runs on it: cyclictest
# (a 1 kHz thread per CPU at SCHED_FIFO 99, as the stack's probe) for
# SECONDS (default 10). Prints one line per CPU with the wake-up lateness
# p50/p99/max [us], and writes the same as JSON to --json FILE.
# The test suite prints these beside its own results (docs/testing.md#machine-figures).
set -euo pipefail
seconds=10 json=""
while [ $# -gt 0 ]; do
  case "$1" in
    --json) json="$2"; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; echo "usage: tools/machine_check.sh [SECONDS] [--json FILE]"; exit 0 ;;
    [0-9]*) seconds="$1"; shift ;;
    *) echo "machine_check: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
if ! command -v cyclictest >/dev/null 2>&1; then
  echo "machine: cyclictest not installed (Debian rt-tests): no figures of the machine's own"
  [ -n "$json" ] && echo '{"tool": "none"}' > "$json"
  exit 0
fi
prio=(-p 99)
[ "$(id -u)" = 0 ] || prio=()  # without root: SCHED_OTHER, said below
out=$(cyclictest -q -m -a -t "${prio[@]}" -i 1000 -D "$seconds" -h 20000 2>&1) || {
  echo "machine: cyclictest failed: $out" | tail -3; exit 0; }
policy="SCHED_FIFO 99"; [ ${#prio[@]} -eq 0 ] && policy="SCHED_OTHER (not root)"
awk -v secs="$seconds" -v policy="$policy" -v json="$json" '
  /^[0-9]+[ \t]/ { us = $1 + 0; for (i = 2; i <= NF; i++) { n = NF - 1; h[i - 1, us] = $i + 0; total[i - 1] += $i } next }
  /^# Max Latencies:/ { for (i = 4; i <= NF; i++) mx[i - 3] = $i + 0 }
  /^# Histogram Overflows:/ { for (i = 4; i <= NF; i++) { ov[i - 3] = $i + 0 } }
  END {
    if (json != "") printf "{\"tool\": \"cyclictest\", \"seconds\": %d, \"policy\": \"%s\", \"cpus\": [", secs, policy > json
    for (c = 1; c <= n; c++) {
      all = total[c] + ov[c]; p50 = -1; p99 = -1; acc = 0
      for (us = 0; us < 20000; us++) {
        acc += h[c, us]
        if (p50 < 0 && acc >= 0.50 * all) p50 = us
        if (p99 < 0 && acc >= 0.99 * all) p99 = us
      }
      if (p99 < 0) p99 = mx[c]
      printf "machine: CPU %d: wake-up lateness p50 %d us, p99 %d us, max %d us over %d s (cyclictest, %s)\n", c - 1, p50, p99, mx[c], secs, policy
      if (json != "") printf "%s{\"cpu\": %d, \"p50_us\": %d, \"p99_us\": %d, \"max_us\": %d}", (c > 1 ? ", " : ""), c - 1, p50, p99, mx[c] > json
    }
    if (json != "") print "]}" > json
  }' <<<"$out"
