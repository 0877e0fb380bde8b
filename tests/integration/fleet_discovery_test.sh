#!/usr/bin/env bash
# Two vehicles found through Fast DDS's discovery server (deploy/up.sh
# --vehicles 2 --discovery-server, docs/fleet.md#discovery):
#   - the server runs for the fleet, every participant its client: quadctl
#     through deploy/ctl.sh (a client) gets v1's status, quadctl with SIMPLE
#     discovery on the same domain finds nobody;
#   - both vehicles fly (their plants' first command, verdict ok);
#   - --bridge 0: a live view per vehicle, each reading its own vehicle's
#     topics (its /stats.json counts samples; a view on the single vehicle's
#     names would read none in a fleet);
#   - down.sh stops the server with the fleet.
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" --vehicles 2 --discovery-server --bridge 0 --scenario hover --duration 14 --out "$run" --domain "$domain" \
  --set "scenario.window_s=[6,14]" > "$run/up.txt"
for v in v1 v2; do grep -q "^up: $v: live view at http://127.0.0.1:" "$run/up.txt" || fail "up.sh printed no live view of $v: $(cat "$run/up.txt")"; done
grep -q "discovery server 127.0.0.1:" "$run/up.txt" || fail "up.sh named no discovery server: $(cat "$run/up.txt")"
server=$(cat "$run/pids/discovery.pid")
alive "$server" || fail "the discovery server is not running"
flight_dir="$run/vehicles/v2"
sleep 6
"$root/deploy/ctl.sh" "$run/vehicles/v1" status --json --seconds 3 > "$run/status_client.json" 2> "$run/status_client.err" ||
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
wait_flight_end 14
all_alive "(v2)"
"$root/deploy/down.sh" "$run" > "$run/down.txt"
alive "$server" && fail "down.sh left the discovery server running"
"$bin/quad-report" "$run" --no-plots > "$run/report.txt" || { cat "$run/report.txt"; fail "quad-report on the fleet failed"; }
for v in v1 v2; do
  grep -q "first actuator command" "$run/vehicles/$v/logs/plant.log" || fail "$v's plant got no command"
done
python3 - "$run/summary.json" <<'PY' || exit 1
import json, sys
s = json.load(open(sys.argv[1]))
bad = [v["name"] + ": " + v["verdict"] for v in s["vehicles"] if v["verdict"] != "ok"]
if bad or s["fleet"]["samples"] < 300: print("FAIL:", bad, s["fleet"]["samples"]); sys.exit(1)
print(f"ok   both vehicles flew (verdict ok each, {s['fleet']['samples']} fleet samples); down.sh stopped the server")
PY
