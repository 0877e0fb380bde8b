#!/usr/bin/env bash
# The README's first command: set up, build, fly the default scenario and
# print the summary. Options: --scenario NAME --controller LAW --duration S
# --out DIR --inprocess (quadsim only).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
scenario=figure8 controller=stntsmc duration="" out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="$2"; shift 2 ;;
    --controller) controller="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "demo.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
"$root/tools/setup.sh"
"$root/tools/build.sh"
id="$(date +%Y%m%d-%H%M%S)-$scenario-$controller"
out="${out:-$root/runs/$id}"
mkdir -p "$out"
args=(--profile "$root/deploy/profiles/default.yaml" --scenario "$scenario" --controller "$controller" --out "$out")
[ -n "$duration" ] && args+=(--duration "$duration")
"${BUILD_DIR:-$root/build}/quadsim" "${args[@]}"
echo "run folder: $out"
