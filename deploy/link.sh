#!/usr/bin/env bash
# Change the vehicle-ground link of a netns run in flight (deploy/up.sh --netns).
#   deploy/link.sh [RUN_DIR] cut                  drop every packet, both directions
#   deploy/link.sh [RUN_DIR] restore              end a cut (the impairment stays)
#   deploy/link.sh [RUN_DIR] set "delay 5ms 1ms loss 1%"   netem's syntax, each direction
# RUN_DIR defaults to runs/current. A cut is an iptables DROP rule on each veth's
# outgoing packets; an impairment goes through each host's quad-link (NFQUEUE).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
bin="${BUILD_DIR:-$root/build}"
run="$root/runs/current"
if [ $# -gt 0 ] && [ -d "$1" ]; then run="$1"; shift; fi
usage() { sed -n '2,7p' "$0" | sed 's/^# //' >&2; exit 2; }
[ $# -ge 1 ] || usage
case "$1" in -h|--help) sed -n '2,7p' "$0" | sed 's/^# //'; exit 0 ;; esac
[ -f "$run/netns" ] || { echo "link.sh: '$run' is not a running netns deployment (deploy/up.sh --netns)" >&2; exit 2; }
# has_rule NS RULE...: the host's OUTPUT chain has that rule.
has_rule() { ip netns exec "$1" iptables -C OUTPUT "${@:2}" 2>/dev/null; }
n=0
case "$1" in
  cut|restore)  # a DROP rule first in each host's OUTPUT (both directions), removed by restore
    while read -r host ns addr dev; do
      if [ "$1" = cut ]; then has_rule "$ns" -o "$dev" -j DROP || ip netns exec "$ns" iptables -I OUTPUT 1 -o "$dev" -j DROP
      else while has_rule "$ns" -o "$dev" -j DROP; do ip netns exec "$ns" iptables -D OUTPUT -o "$dev" -j DROP; done
      fi
      n=$((n + 1))
    done < "$run/netns" ;;
  set)  # each host's quad-link re-reads the spec; its NFQUEUE rule only while there is one
    [ $# -ge 2 ] || usage
    "$bin/quad-link" --netem "$2" --check >/dev/null || exit 2
    printf '%s\n' "$2" > "$run/link/spec.tmp" && mv "$run/link/spec.tmp" "$run/link/spec"
    for f in "$run"/pids/link_*.pid; do [ -f "$f" ] && alive "$(cat "$f")" && kill -HUP "$(cat "$f")"; done
    q=(-o DEV -j NFQUEUE --queue-num 0 --queue-bypass)
    while read -r host ns addr dev; do
      q[1]="$dev"
      if [ -n "$2" ]; then has_rule "$ns" "${q[@]}" || ip netns exec "$ns" iptables -A OUTPUT "${q[@]}"
      else while has_rule "$ns" "${q[@]}"; do ip netns exec "$ns" iptables -D OUTPUT "${q[@]}"; done
      fi
      n=$((n + 1))
    done < "$run/netns" ;;
  *) echo "link.sh: unknown command '$1'" >&2; usage ;;
esac
echo "link: $1${2:+ $2} ($n directions)"
