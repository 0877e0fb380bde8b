#!/usr/bin/env bash
# quadctl against a running deployment, from where its operator sits.
#   deploy/ctl.sh [RUN_DIR] COMMAND [ARGS...]     e.g. deploy/ctl.sh swap attitude pid
# RUN_DIR defaults to runs/current. The run's domain and, for a --secure run,
# its security directory are passed on; for a --netns run quadctl runs inside
# the ground host's namespace with the ground's QoS file (the operator's tools
# are on the ground, docs/hosts-and-links.md), so it reaches the vehicle
# across the link as the ground's components do.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BUILD_DIR:-$root/build}"
run="$root/runs/current"
if [ $# -gt 0 ] && [ -d "$1" ]; then run="$1"; shift; fi
case "${1:-}" in
  ""|-h|--help) sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; [ $# -gt 0 ]; exit $? ;;
esac
[ -f "$run/domain" ] || { echo "ctl.sh: no run at '$run' (deploy/up.sh --out DIR)" >&2; exit 2; }
args=("$@" --domain "$(cat "$run/domain")")
[ -f "$run/vehicle" ] && args+=(--vehicle "$(cat "$run/vehicle")")
[ -f "$run/../../qos/fleet.xml" ] && args+=(--qos "$run/../../qos/fleet.xml")  # a fleet's vehicle: the fleet's discovery range
[ -f "$run/fleet" ] && { echo "ctl.sh: '$run' is a fleet: name a vehicle's folder ($run/vehicles/NAME)" >&2; exit 2; }
# A run with a discovery server (up.sh --discovery-server): quadctl is its client too.
for ds in "$run/discovery_server" "$run/../../discovery_server"; do
  [ -f "$ds" ] && { export ROS_DISCOVERY_SERVER; ROS_DISCOVERY_SERVER=$(cat "$ds"); break; }
done
[ -f "$run/security_dir" ] && args+=(--security-dir "$(cat "$run/security_dir")")
prefix=()
if [ -f "$run/netns" ]; then
  read -r _ ns_ground _ _ < <(grep '^ground ' "$run/netns") || { echo "ctl.sh: '$run/netns' names no ground host" >&2; exit 2; }
  ip netns list | grep -qE "^$ns_ground( |$)" || { echo "ctl.sh: the ground's namespace $ns_ground is gone (run stopped?)" >&2; exit 1; }
  prefix=(ip netns exec "$ns_ground")
  args+=(--qos "$run/qos/ground.xml")
fi
exec "${prefix[@]}" "$bin/quadctl" "${args[@]}"
