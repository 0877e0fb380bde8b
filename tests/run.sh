#!/usr/bin/env bash
# The README's test command: set-up, configure, build, run every test.
# Tests run one at a time (they start real processes and measure timing on a
# 2-core machine); each test uses its own DDS domain id.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/tools/setup.sh"
"$root/tools/build.sh"
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure --timeout 600 "$@"
