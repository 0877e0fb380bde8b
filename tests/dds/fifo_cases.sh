#!/usr/bin/env bash
# The dds_tests cases tagged [fifo] (priority inheritance, thread roles): they
# need SCHED_FIFO. Where it is refused (no root, no rtprio limit) the entry is
# skipped with that reason (exit 77), never passed with nothing checked.
set -euo pipefail
bin="${BUILD_DIR:?}"
if ! chrt -f 10 true 2>/dev/null; then
  echo "SKIP: SCHED_FIFO refused here (root or an rtprio limit of 50 or more needed): [fifo] cases not run"
  exit 77
fi
exec "$bin/dds_tests" "[fifo]" --warn NoAssertions
