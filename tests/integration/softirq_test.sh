#!/usr/bin/env bash
# deploy/softirq.sh without DDS: stand-in runs (sleeping processes in
# RUN/pids as components' pids) raise ksoftirqd of exactly the CPUs their
# processes may use (not the probe's, on every CPU by design); a second run
# holds them while the first restores; a run that died without down.sh no
# longer holds them; the last restore puts back each thread's original
# policy. The real threads (root; skipped without).
source "$(dirname "$0")/lib.sh"
[ "$(id -u)" = 0 ] || { echo "SKIP: needs root (ksoftirqd belongs to the kernel)"; exit 77; }
softirq="$root/deploy/softirq.sh"
ncpu=$(nproc --all); last=$(( ncpu - 1 ))
# The kernel's state read here, not through `softirq.sh status` (the script under test).
pol() { ps -o cls=,rtprio= -p "$(pgrep -x "ksoftirqd/$1" | head -1)" | awk '{print $1 "/" $2}'; }
declare -A before
for c in $(seq 0 $last); do before[$c]=$(pol "$c"); done
# Another stack holding them makes "restored" untestable here.
"$softirq" status | grep -q '^held by' && { echo "SKIP: a running stack holds ksoftirqd: $("$softirq" status | grep '^held by')"; exit 77; }
sleepers=()
stop_sleepers() { local rc=$?; for p in "${sleepers[@]}"; do kill "$p" 2>/dev/null || true; done; "$softirq" restore "$run/a" >/dev/null 2>&1 || true; "$softirq" restore "$run/b" >/dev/null 2>&1 || true; ( exit $rc ); keep_on_failure; }
trap stop_sleepers EXIT
mkdir -p "$run/a/pids" "$run/b/pids"
taskset -c "$last" sleep 600 & sleepers+=($!); echo $! > "$run/a/pids/plant.pid"
# Run a's probe spans every CPU (as quad-probe does); it does not count.
sleep 600 & sleepers+=($!); echo $! > "$run/a/pids/probe.pid"
sleep 600 & sleepers+=($!); echo $! > "$run/b/pids/plant.pid"  # sleepers[2]

"$softirq" raise "$run/a" 120 >/dev/null 2>&1 && fail "priority 120 accepted"
[ "$(pol "$last")" = "${before[$last]}" ] || fail "a refused priority changed ksoftirqd/$last"
out=$("$softirq" raise "$run/a" 71) || fail "raise a: $out"
echo "run a (CPU $last): $out"
[ "$(pol "$last")" = "FF/71" ] || fail "ksoftirqd/$last is $(pol "$last") after raise, not FF/71"
for c in $(seq 0 $(( last - 1 ))); do [ "$(pol "$c")" = "${before[$c]}" ] || fail "ksoftirqd/$c ($(pol "$c")) changed: no component of run a may use CPU $c"; done
out=$("$softirq" raise "$run/b" 71) || fail "raise b: $out"
echo "run b (every CPU): $out"
for c in $(seq 0 $last); do [ "$(pol "$c")" = "FF/71" ] || fail "ksoftirqd/$c is $(pol "$c") with run b up"; done
"$softirq" restore "$run/a"
for c in $(seq 0 $last); do [ "$(pol "$c")" = "FF/71" ] || fail "ksoftirqd/$c restored ($(pol "$c")) while run b still runs"; done
# Run b dies without down.sh: the next restore (of any run) no longer counts it.
kill "${sleepers[2]}"; wait "${sleepers[2]}" 2>/dev/null || true
"$softirq" restore "$run/a"
for c in $(seq 0 $last); do [ "$(pol "$c")" = "${before[$c]}" ] || fail "ksoftirqd/$c is $(pol "$c") after the last run went, not ${before[$c]}"; done
"$softirq" status | grep -q '^held by' && fail "a registration survived: $("$softirq" status)"
echo "restored: $(for c in $(seq 0 $last); do printf 'ksoftirqd/%s %s ' "$c" "$(pol "$c")"; done)"
echo "PASS"
