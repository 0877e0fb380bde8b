# What the quadsim tool tests share: the paths, a work folder removed at
# exit, fail(). Sourced: sets -u and pipefail; a test that starts processes
# sets its own EXIT trap (and removes $work there).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${BUILD_DIR:-$root/build}/quadsim"
work=$(mktemp -d /tmp/quad_sim_test.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
