#!/usr/bin/env bash
# The kernel's per-CPU softirq threads (ksoftirqd/N) at a real-time priority
# while a stack runs (docs/realtime.md#scheduling, the ksoftirqd row).
#   deploy/softirq.sh raise RUN_DIR PRIORITY   ksoftirqd of every CPU the run's components
#                                              may use to SCHED_FIFO PRIORITY (0: leave alone)
#   deploy/softirq.sh restore RUN_DIR          the run is gone: once no other running stack
#                                              needs them, each back to its saved policy
#   deploy/softirq.sh status                   each ksoftirqd's policy and the runs holding it
# Why: UDP (loopback, and the veth pair of --netns) is delivered in the NET_RX
# softirq; once the kernel defers that to ksoftirqd/N, a SCHED_OTHER thread,
# every datagram on CPU N waits until the CFS scheduler runs it, and any
# SCHED_OTHER load starves it: measured 14-23 ms waits, the chain-wide
# silences of the loaded figure8 flights. At FIFO it runs below the loops (80)
# and among the DDS receive threads (70) whose packets it delivers.
# Needs root (another user's thread); without it: a note, nothing changed.
# Several stacks at once: the first raise saves the original policy, each
# run registers itself, the last restore puts it back; a run that died
# without down.sh (no live component left) no longer holds it.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
state="${QUAD_SOFTIRQ_STATE:-/run/quad-softirq}"

usage() { sed -n '4,9p' "$0" >&2; exit 2; }
ksoftirqd_pid() { pgrep -x "ksoftirqd/$1" | head -1; }  # cpu -> pid of ksoftirqd/cpu ("" when none)
expand_cpus() {  # "0-2,5" -> "0 1 2 5"
  local part parts out=() i
  IFS=, read -ra parts <<< "$1"
  for part in "${parts[@]}"; do
    if [[ "$part" == *-* ]]; then for i in $(seq "${part%-*}" "${part#*-}"); do out+=("$i"); done
    elif [ -n "$part" ]; then out+=("$part"); fi
  done
  echo "${out[@]}"
}
run_cpus() {  # run dir -> the CPUs its live components may run on (their affinity), ascending
  local f pid list
  for f in "$1"/pids/*.pid; do
    # Not the probe's: it has a thread on every CPU by design and sends only health.
    [ -f "$f" ] && [ "$(basename "$f")" != probe.pid ] || continue
    pid=$(cat "$f"); alive "$pid" || continue
    list=$(awk '/^Cpus_allowed_list:/ {print $2}' "/proc/$pid/status" 2>/dev/null) || continue
    expand_cpus "$list" | tr ' ' '\n'
  done | sort -nu | tr '\n' ' '
}
run_live() {  # run dir: has a live component
  local f
  for f in "$1"/pids/*.pid; do [ -f "$f" ] && alive "$(cat "$f")" && return 0; done
  return 1
}
policy_of() { ps -o cls=,rtprio= -p "$1" 2>/dev/null | awk '{print $1, ($2 == "-" ? 0 : $2)}'; }
set_policy() {  # pid cls prio
  case "$2" in
    FF) chrt -f -p "$3" "$1" ;;
    RR) chrt -r -p "$3" "$1" ;;
    B) chrt -b -p 0 "$1" ;;
    IDL) chrt -i -p 0 "$1" ;;
    *) chrt -o -p 0 "$1" ;;
  esac
}
token_of() { printf '%s' "$1" | md5sum | cut -c1-16; }
prune_users() {  # drops the registrations of runs with no live component
  local u run
  for u in "$state"/users/*; do
    [ -f "$u" ] || continue
    run=$(head -1 "$u")
    run_live "$run" || rm -f "$u"
  done
}
needed_cpus() {  # the CPUs still registered by some run
  awk 'FNR == 2' "$state"/users/* 2>/dev/null | tr ' ' '\n' | sed '/^$/d' | sort -nu | tr '\n' ' '
}
restore_unneeded() {  # puts back every saved CPU no registered run needs
  local needed saved cpu pid cls prio
  needed=" $(needed_cpus) "
  for saved in "$state"/saved/*; do
    [ -f "$saved" ] || continue
    cpu=$(basename "$saved")
    [[ "$needed" == *" $cpu "* ]] && continue
    read -r pid cls prio < "$saved"
    # Only the thread that was saved (a CPU taken offline and back has a new one).
    if [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "ksoftirqd/$cpu" ]; then
      set_policy "$pid" "$cls" "$prio" >/dev/null 2>&1 || echo "softirq: cannot restore ksoftirqd/$cpu to $cls $prio" >&2
    fi
    rm -f "$saved"
  done
}
locked() {  # runs "$@" holding the state lock
  mkdir -p "$state/users" "$state/saved" 2>/dev/null || return 1
  exec 9>"$state/lock" || return 1
  flock -w 10 9 || { echo "softirq: $state/lock held for 10 s" >&2; return 1; }
  "$@"
}

do_raise() {  # run prio
  local run="$1" prio="$2" cpus cpu pid cur raised=()
  prune_users
  cpus=$(run_cpus "$run")
  [ -n "$cpus" ] || { echo "softirq: no live component in $run" >&2; return 1; }
  printf '%s\n%s\n' "$run" "$cpus" > "$state/users/$(token_of "$run")"
  for cpu in $cpus; do
    pid=$(ksoftirqd_pid "$cpu"); [ -n "$pid" ] || continue
    cur=$(policy_of "$pid")
    # Never lowered: a ksoftirqd already at FIFO >= PRIORITY (set by someone else) stays.
    if [ "${cur% *}" = FF ] && [ "${cur#* }" -ge "$prio" ]; then raised+=("$cpu"); continue; fi
    [ -f "$state/saved/$cpu" ] || echo "$pid $cur" > "$state/saved/$cpu"
    if chrt -f -p "$prio" "$pid" 2>/dev/null; then raised+=("$cpu")
    else echo "softirq: cannot set ksoftirqd/$cpu to FIFO $prio" >&2; fi
  done
  restore_unneeded  # CPUs that only runs now gone had raised
  local IFS=,
  echo "ksoftirqd of CPU ${raised[*]} at FIFO $prio"
}
do_restore() {  # run
  rm -f "$state/users/$(token_of "$1")"
  prune_users
  restore_unneeded
}
do_status() {
  local cpu pid u
  for cpu in $(seq 0 $(( $(nproc --all) - 1 ))); do
    pid=$(ksoftirqd_pid "$cpu"); [ -n "$pid" ] && echo "ksoftirqd/$cpu pid $pid: $(policy_of "$pid")"
  done
  for u in "$state"/users/*; do [ -f "$u" ] && echo "held by $(head -1 "$u") (CPUs $(sed -n 2p "$u"))"; done
  return 0
}

case "${1:-}" in
  raise)
    [ $# -eq 3 ] || usage
    [[ "$3" =~ ^[0-9]+$ ]] && [ "$3" -le 99 ] || { echo "softirq: priority '$3' is not 0-99" >&2; exit 2; }
    [ "$3" = 0 ] && exit 0
    run="$(cd "$2" 2>/dev/null && pwd -P)" || { echo "softirq: no run folder '$2'" >&2; exit 2; }
    if [ "$(id -u)" != 0 ]; then echo "softirq: note: not root, ksoftirqd left at its policy (docs/realtime.md#scheduling)" >&2; exit 0; fi
    locked do_raise "$run" "$3" ;;
  restore)
    [ $# -eq 2 ] || usage
    [ -d "$state" ] || exit 0
    run="$(cd "$2" 2>/dev/null && pwd -P)" || run="$2"
    locked do_restore "$run" ;;
  status) do_status ;;
  *) usage ;;
esac
