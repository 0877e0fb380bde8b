#!/usr/bin/env bash
# One process per vehicle (vehicle.deployment process, docs/fleet.md#one-process-per-vehicle),
# chosen per vehicle: a fleet of v1 in one quad-vehicle process and v2 in a
# process per component flies one hover, found through Fast DDS's discovery
# server (up.sh --discovery-server, docs/fleet.md#discovery), a live view each:
#   - v1 runs as one process (its recorder a thread of it, the probe and its live view beside it), v2 as its components;
#   - the server runs for the fleet, every participant its client: quadctl
#     through deploy/ctl.sh (a client) gets v1's status, quadctl with SIMPLE
#     discovery on the same domain finds nobody; down.sh stops the server;
#   - --bridge 0: a live view per vehicle, each reading its own vehicle's
#     topics (its /stats.json counts samples);
#   - every component of v1 reports its health and timing (summary.json timing),
#     and v1's log names each line's component;
#   - both fly to the end with the same verdict, ok;
#   - v1's process stays under a generous memory bound (each thread's stack
#     is locked whole: runtime.thread_stack_kib);
#   - a deployment that is neither value: up.sh exits 2 before starting anything.
# (Under DDS-Security: integration.fleet_test.)
source "$(dirname "$0")/lib.sh"
refused() {  # up.sh ARGS...: exit 2 with a message naming the deployment, nothing started
  local out rc=0
  out=$("$root/deploy/up.sh" --out "$run/bad" --domain "$domain" "$@" 2>&1) || rc=$?
  [ "$rc" = 2 ] || fail "up.sh $*: exit $rc, expected 2 ($out)"
  grep -q "deployment" <<<"$out" || fail "up.sh $*: no clear message: $out"
  [ -d "$run/bad/pids" ] && [ -n "$(ls "$run/bad/pids")" ] && fail "up.sh $* left a stack behind"
  rm -rf "$run/bad"
}
refused --set vehicle.deployment=threads
refused --set "fleet.vehicles=[{name: a, deployment: one}]"
echo "ok   an unknown deployment exits 2 with the reason"
# The recorder beside the components: a bad key or topic exits 2 before anything starts.
for args in "--record $run/bad --record-set runtime.bogus=1" "--record $run/bad --topics nope" "--no-mcap"; do
  rc=0; msg=$("$bin/quad-vehicle" $args 2>&1) || rc=$?
  [ "$rc" = 2 ] && grep -qE "bogus|nope|need --record" <<<"$msg" || fail "quad-vehicle $args: exit $rc ($msg)"
done
[ -e "$run/bad" ] && fail "quad-vehicle with bad recorder options left $run/bad"
echo "ok   quad-vehicle's recorder options: an unknown key or topic, or one without --record, exits 2 with the reason"
"$root/deploy/up.sh" --scenario hover --duration 18 --out "$run" --domain "$domain" --restart never --discovery-server --bridge 0 \
  --set "fleet.vehicles=[{name: v1, deployment: process}, {name: v2, offset_m: [3, 0]}]" --set "scenario.window_s=[6,18]" \
  > "$run/up.txt"
for v in v1 v2; do grep -q "^up: $v: live view at http://127.0.0.1:" "$run/up.txt" || fail "up.sh printed no live view of $v: $(cat "$run/up.txt")"; done
grep -q "discovery server 127.0.0.1:" "$run/up.txt" || fail "up.sh named no discovery server: $(cat "$run/up.txt")"
server=$(cat "$run/pids/discovery.pid")
alive "$server" || fail "the discovery server is not running"
v1="$run/vehicles/v1" v2="$run/vehicles/v2"
[ "$(cd "$v1/pids" && ls | tr '\n' ' ')" = "bridge.pid probe.pid vehicle.pid " ] || fail "v1's processes: $(ls "$v1/pids")"
for c in plant sensors observer trajectory position attitude; do [ -f "$v2/pids/$c.pid" ] || fail "v2 has no $c process"; done
echo "ok   v1 flies as one quad-vehicle process, v2 as a process per component"
flight_dir="$v1"
sleep 6
rss_kib=$(awk '/^VmRSS:/ {print $2}' "/proc/$(cat "$v1/pids/vehicle.pid")/status")
"$root/deploy/ctl.sh" "$v1" status --json --seconds 3 > "$run/status_client.json" 2> "$run/status_client.err" ||
  fail "quadctl as the server's client got no status of v1: $(cat "$run/status_client.err")"
grep -q '"plant"' "$run/status_client.json" || fail "v1's status names no plant: $(head -c 300 "$run/status_client.json")"
rc=0
env -u ROS_DISCOVERY_SERVER "$bin/quadctl" status --vehicle v1 --domain "$domain" --qos "$run/qos/fleet.xml" --json --seconds 3 \
  > "$run/status_simple.json" 2>&1 || rc=$?
[ "$rc" != 0 ] || fail "quadctl with SIMPLE discovery found v1's components: they are not (only) the server's clients"
echo "ok   discovery through the server: ctl.sh's quadctl (a client) reads v1's status, a SIMPLE quadctl finds nobody (exit $rc)"
views=""
for v in v1 v2; do
  url=$(cat "$run/vehicles/$v/bridge_url")
  received=$(python3 -c "import json,sys,urllib.request; print(json.load(urllib.request.urlopen(sys.argv[1] + 'stats.json', timeout=5))['received'])" "$url") ||
    fail "$v's live view at $url did not answer"
  [ "$received" -gt 1000 ] || fail "$v's live view has read $received samples of its vehicle's topics"
  views+="$v $received, "
done
echo "ok   a live view per vehicle, each reading its vehicle's topics (samples read: ${views%, })"
wait_flight_end 18
all_alive "(v1's vehicle process)"
flight_dir="$v2" all_alive "(v2)"
"$root/deploy/down.sh" "$run" > "$run/down.txt"
alive "$server" && fail "down.sh left the discovery server running"
"$bin/quad-report" "$run" --no-plots > "$run/report.txt" || { cat "$run/report.txt"; fail "quad-report on the fleet failed"; }
# 6 components' threads with 8 MiB stacks locked were 160 MB; with 512 KiB about 40.
[ "$rss_kib" -lt 100000 ] || fail "v1's vehicle process holds $rss_kib KiB, expected under 100 MB"
echo "ok   v1's vehicle process: $(( rss_kib / 1024 )) MB resident (bound 100 MB)"
for c in plant sensors observer trajectory position attitude; do
  grep -q "\] \[$c\] \[info\] timing: " "$v1/logs/vehicle.log" || fail "v1's log has no timing summary line of [$c]"
done
echo "ok   v1's log: each component's timing summary under its own name"
python3 - "$run" <<'PY' || exit 1
import json, sys
run = sys.argv[1]
def load(p): return json.load(open(f"{run}/{p}"))
v1, v2 = load("vehicles/v1/summary.json"), load("vehicles/v2/summary.json")
def fail(m): print("FAIL:", m); sys.exit(1)
components = ("plant", "sensors", "observer", "trajectory", "position", "attitude")
missing = [c for c in components if c not in v1.get("timing", {})]
if missing: fail(f"v1: no health of {missing} reached its recorder")
low = {c: v1["timing"][c]["rate_hz"] for c in components if v1["timing"][c]["rate_hz"] < 0.9 * {"position": 200, "trajectory": 100}.get(c, 1000)}
if low: fail(f"v1: loops below their rates: {low}")
print("ok   v1: all six components report their loops at their rates (" +
      ", ".join(f"{c} {v1['timing'][c]['rate_hz']:.0f} Hz" for c in components) + ")")
if v1["verdict"] != v2["verdict"] or v1["verdict"] != "ok":
    fail(f"verdicts: v1 {v1['verdict']}, v2 {v2['verdict']}")
print(f"ok   the same verdict, ok: v1 RMSE {v1['tracking']['rmse_m']} m, v2 {v2['tracking']['rmse_m']} m")
PY
