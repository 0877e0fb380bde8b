#!/usr/bin/env bash
# One-way layers (docs/architecture.md#layers): every include under
# components/ goes to its own folder or to a layer it may stand on, nothing
# under components/ includes tools/, the cores use no yaml-cpp (only the
# configuration library), and quadsim, quad-report and the core tests link no Fast DDS.
# BUILD_DIR: the build tree whose binaries are checked.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
fail=0
bad() { echo "FAIL: $*"; fail=1; }

# What each folder may include besides itself (a *_node.cpp is its
# component's thin node: it may include anything under components/; a
# node's other parts are named in node_parts).
python3 - "$root/components" <<'PY' || fail=1
import os, re, sys
root = sys.argv[1]
cores = ["plant", "sensors", "estimator", "observer", "attitude", "position", "trajectory"]
may = {
    "common": [],                      # the base: math, parameters, the mixer, the profile
    "cdr": [],                         # CDR bytes <-> IDL types (fastcdr only)
    "mcap": [],                        # the file format
    **{c: ["common"] for c in cores},  # the pure cores stand on common alone, not on each other
    "summary": ["common", "estimator"],
    "msgs": ["common"] + cores,        # the conversions: above every core
    "recorder": ["common", "cdr", "mcap", "msgs", "summary"] + cores,  # the flight collector (the node below)
    "dds": ["common", "cdr"],          # the DDS layer: below every core and the conversions
    "probe": ["common", "dds"],       # the probe's per-CPU measurement runs on the DDS layer's clock and stall log
    "bridge": ["common"],              # the Foxglove protocol's core and the live view (the node below)
    "vehicle": ["common", "dds", "recorder"],  # the table of the nodes (above it), their mains, the recorder beside them
    "fleet": ["common", "dds"],        # quad-fleet: the separation failsafe's node (its core in common)
}
# A node's other files, besides its *_node.cpp, and what they may stand on.
node_parts = {
    "bridge": (("bridge_server.", "bridge_feed.", "bridge_options."), ["common", "cdr", "dds", "recorder"]),
    "recorder": (("record.",), ["common", "cdr", "dds", "mcap", "msgs", "summary"]),
}
include = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')
fdds = re.compile(r'^(fastdds|fastrtps)/|PubSubTypes')
failed = 0
for folder in sorted(os.listdir(root)):
    d = os.path.join(root, folder)
    if not os.path.isdir(d):
        continue
    if folder not in may:
        print(f"FAIL: components/{folder}/ has no place in the layers table (tests/static/layers_test.sh)")
        failed = 1
        continue
    for name in sorted(os.listdir(d)):
        if not name.endswith((".hpp", ".cpp", ".h")) or name.endswith("_node.cpp"):
            continue
        for n, line in enumerate(open(os.path.join(d, name), errors="replace"), 1):
            m = include.match(line)
            if not m:
                continue
            path = m.group(1)
            where = f"components/{folder}/{name}:{n}: {path}"
            if re.match(r"([./]*)(tools/|sim/)", path):
                print(f"FAIL: components include tools: {where}"); failed = 1; continue
            if folder != "dds" and fdds.search(path):
                print(f"FAIL: '{folder}' includes Fast DDS: {where}"); failed = 1; continue
            parts = [p for p in path.split("/") if p not in ("..", ".")]
            if len(parts) < 2 or "/" not in path:
                continue  # its own folder, a system or generated header (quad.h, idl_text.hpp)
            target = parts[0]
            if target == folder or not os.path.isdir(os.path.join(root, target)):
                continue
            allowed = may[folder]
            if folder in node_parts and name.startswith(node_parts[folder][0]):
                allowed = node_parts[folder][1]
            if target not in allowed:
                print(f"FAIL: '{folder}' includes '{target}' (runs back up or across): {where}"); failed = 1
sys.exit(failed)
PY

# The cores and common use no YAML: the configuration library (quad_config) reads the files.
for l in common plant sensors observer attitude position trajectory estimator; do
  a="$build_dir/libquad_$l.a"
  if [ ! -f "$a" ]; then bad "$a not built"; continue; fi
  [ "$(nm -C "$a" | grep -c 'YAML::')" -eq 0 ] || bad "libquad_$l.a uses yaml-cpp (only quad_config may)"
done
[ "$(nm -C "$build_dir/libquad_config.a" | grep -c 'YAML::')" -gt 0 ] || bad "libquad_config.a shows no yaml-cpp: the check is blind"

# Binaries that create no participant link no Fast DDS.
for b in quadsim quad-report core_tests scenario_tests; do
  f="$build_dir/$b"
  if [ ! -x "$f" ]; then bad "$f not built"; continue; fi
  if readelf -d "$f" | grep NEEDED | grep -q 'libfastrtps'; then bad "$b links libfastrtps"; fi
done
# ... and the nodes do (the check above can see a link when there is one).
readelf -d "$build_dir/quad-plant" | grep NEEDED | grep -q libfastrtps || bad "quad-plant shows no libfastrtps: the link check is blind"

[ "$fail" = 0 ] && echo "layers: one way (each folder includes only the layers below it; components -> no tools; cores -> no yaml-cpp; quadsim, quad-report, core tests -> no Fast DDS)"
exit "$fail"
