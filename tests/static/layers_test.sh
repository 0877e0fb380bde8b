#!/usr/bin/env bash
# One-way layers (docs/architecture.md#where-each-concept-lives): nothing under
# components/ includes tools/; no core includes the DDS layer or Fast DDS;
# quadsim, quad-report and the core tests link no Fast DDS.
# BUILD_DIR: the build tree whose binaries are checked.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
fail=0
bad() { echo "FAIL: $*"; fail=1; }

# Includes from components/ into tools/ (any spelling of the path).
while IFS= read -r hit; do bad "components include tools: $hit"; done < <(
  grep -rnE '^\s*#\s*include\s*[<"]([./]*tools/|sim/)' "$root/components" --include='*.hpp' --include='*.cpp' --include='*.h')

# The pure cores and the shared libraries: no DDS layer, no Fast DDS API
# (a component's *_node.cpp is its thin DDS node, not its core).
cores=(common plant sensors observer attitude position trajectory mcap summary msgs)
for c in "${cores[@]}"; do
  while IFS= read -r hit; do bad "core '$c' includes the DDS layer: $hit"; done < <(
    grep -rnE '^\s*#\s*include\s*[<"]([./]*dds/|fastdds/|fastrtps/|quadPubSubTypes)' "$root/components/$c" \
      --include='*.hpp' --include='*.cpp' --include='*.h' --exclude='*_node.cpp')
done
# The recorder's collector (shared with quad-report) is not the recorder node.
while IFS= read -r hit; do bad "flight collector includes the DDS layer: $hit"; done < <(
  grep -nE '^\s*#\s*include\s*[<"]([./]*dds/|fastdds/|fastrtps/|quadPubSubTypes)' \
    "$root/components/recorder/flight_collector.hpp" "$root/components/recorder/flight_collector.cpp")

# Binaries that create no participant link no Fast DDS.
for b in quadsim quad-report core_tests scenario_tests; do
  f="$build_dir/$b"
  if [ ! -x "$f" ]; then bad "$f not built"; continue; fi
  if readelf -d "$f" | grep NEEDED | grep -q 'libfastrtps'; then bad "$b links libfastrtps"; fi
done
# ... and the nodes do (the check above can see a link when there is one).
readelf -d "$build_dir/quad-plant" | grep NEEDED | grep -q libfastrtps || bad "quad-plant shows no libfastrtps: the link check is blind"

[ "$fail" = 0 ] && echo "layers: one way (components -> no tools; cores -> no DDS; quadsim, quad-report, core tests -> no Fast DDS)"
exit "$fail"
