#!/usr/bin/env bash
# quad-bridge, the live view (docs/live-view.md), against a real hover:
#   - its command line: a non-loopback --listen without --token refused at
#     start (exit 2), a bad number refused, a port in use a clear error;
#   - a token: requests and upgrades without it get 401, with it 200; on a
#     non-loopback address (0.0.0.0 inside a network namespace the test makes);
#   - an independent Foxglove client (npm @foxglove/ws-protocol + ws, decoded
#     with @foxglove/omgidl-serialization; check_protocol.mjs): channels and
#     schemas, true_state at the hover height and at most the rate cap, a gain
#     read and set, a law swap by client publishing, bad input, subprotocols;
#   - the page in Debian's Chromium (playwright-core; check_page.mjs): plots
#     update, a gain set and the law swapped with its controls, a screenshot
#     (build/bridge_page.png);
#   - a client that subscribes to everything and reads nothing for 20 s: the
#     bridge's memory stays bounded, the flight holds, the bridge still serves.
source "$(dirname "$0")/../integration/lib.sh"
ns="quadbr$$"
stall_pid=""
# The test's own processes besides the stack's: its network namespace's and the stalled client.
remove_netns() { [ -n "$stall_pid" ] && kill "$stall_pid" 2>/dev/null; ip netns pids "$ns" | xargs -r kill; ip netns del "$ns"; }
cleanup_hook=remove_netns
curl_code() { curl --noproxy '*' -s -o /dev/null -w "%{http_code}" "$@"; }
upgrade_headers=(-H "Connection: Upgrade" -H "Upgrade: websocket" -H "Sec-WebSocket-Version: 13"
                 -H "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==" -H "Sec-WebSocket-Protocol: foxglove.websocket.v1")
wait_url() {  # log -> the bridge's page URL once it serves
  local i; for i in $(seq 1 200); do grep -q "page at " "$1" 2>/dev/null && break; sleep 0.02; done
  grep -o "http://[^ ]*" "$1" | head -1
}

# 1) the command line
set +e
out=$("$bin/quad-bridge" --listen 0.0.0.0 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "needs --token" <<<"$out" || fail "non-loopback without a token: rc $rc, $out"
out=$("$bin/quad-bridge" --rate-cap 0 2>&1); rc2=$?
set -e
[ $rc2 -eq 2 ] && grep -q "rate-cap" <<<"$out" || fail "--rate-cap 0: rc $rc2, $out"
echo "ok   --listen 0.0.0.0 without --token: exit 2 ($(grep -o 'listening on.*' <<<"${out:-}" | head -1; true)); --rate-cap 0: exit 2"
"$bin/quad-bridge" --domain "$domain" --port 0 --token s3cret --duration 20 > "$run/token.log" 2>&1 &
token_pid=$!
url=$(wait_url "$run/token.log"); base=${url%%\?*}
[ -n "$base" ] || fail "the token bridge printed no URL: $(cat "$run/token.log")"
[ "$(curl_code "$base")" = 401 ] || fail "a request without the token was not refused"
[ "$(curl_code "${upgrade_headers[@]}" "$base")" = 401 ] || fail "an upgrade without the token was not refused"
[ "$(curl_code "$base?token=wrong")" = 401 ] || fail "a wrong token was not refused"
[ "$(curl_code "$base?token=s3cret")" = 200 ] || fail "the token was refused"
[ "$(curl_code -H "Authorization: Bearer s3cret" "${base}stats.json")" = 200 ] || fail "the bearer token was refused"
port=$(sed 's#.*:\([0-9]*\)/.*#\1#' <<<"$base")
set +e
out=$("$bin/quad-bridge" --domain "$domain" --port "$port" --duration 2 2>&1); rc=$?
set -e
[ $rc -eq 1 ] && grep -q "cannot listen on 127.0.0.1:$port" <<<"$out" || fail "a port in use: rc $rc, $out"
kill -TERM "$token_pid"; wait "$token_pid" || fail "the token bridge exited with an error"
echo "ok   token on loopback: 401 without it (request and upgrade) or a wrong one, 200 with ?token= or a bearer header; a port in use: exit 1"
if [ "$(id -u)" = 0 ] && ip netns add "$ns" 2>/dev/null; then
  ip -n "$ns" link set lo up
  ip netns exec "$ns" "$bin/quad-bridge" --listen 0.0.0.0 --port 8765 --token s3cret --domain "$domain" --duration 20 > "$run/netns.log" 2>&1 &
  wait_url "$run/netns.log" >/dev/null
  a=$(ip netns exec "$ns" curl --noproxy '*' -s -o /dev/null -w "%{http_code}" http://127.0.0.1:8765/)
  b=$(ip netns exec "$ns" curl --noproxy '*' -s -o /dev/null -w "%{http_code}" "http://127.0.0.1:8765/?token=s3cret")
  [ "$a" = 401 ] && [ "$b" = 200 ] || fail "0.0.0.0 in a namespace: without the token $a, with it $b"
  ip netns pids "$ns" | xargs -r kill; ip netns del "$ns"
  echo "ok   --listen 0.0.0.0 --token (in a network namespace of its own): 401 without the token, 200 with it"
else
  python3 -c 'import judge; judge.record_waiver("bridge_test", "the token on a non-loopback address (0.0.0.0)", reason="needs root for a network namespace; checked on loopback above")'
fi

# 2) the clients' npm packages, before the flight (no install while it flies)
if ! npm_checks "$root/tests/bridge"; then
  echo "SKIP: npm install failed (npm missing or the registry unreachable; see $npm_dir/npm-install.log):"
  echo "      the Foxglove client, the browser and the stalled-client checks were not run"
  exit 77
fi
command -v "${CHROMIUM:-chromium}" >/dev/null || { echo "SKIP: no Chromium (Debian package chromium; tools/setup.sh installs it): the page was not checked in a browser"; exit 77; }

# 3) a hover with the bridge
"$root/deploy/up.sh" --profile "$root/deploy/profiles/hover.yaml" --out "$run" --domain "$domain" --duration 60 --bridge 0 --restart never
url=$(cat "$run/bridge_url"); ws="ws://${url#http://}"; ws=${ws%/}
bridge_pid=$(cat "$run/pids/bridge.pid")
rss_kb() { awk '/^VmRSS/ {print $2}' "/proc/$bridge_pid/status"; }
node "$npm_dir/stall_client.mjs" "$ws" > "$run/stall.log" 2>&1 &
stall_pid=$!
for i in $(seq 1 100); do grep -q stalled "$run/stall.log" && break; sleep 0.05; done
grep -q stalled "$run/stall.log" || fail "the stalled client did not start: $(cat "$run/stall.log")"
stall_start=$SECONDS
sleep 8  # to 5 m (take-off takes 5 s) and the stalled client's buffers full
rss0=$(rss_kb)
node "$npm_dir/check_protocol.mjs" "$ws" 5.0 50 || fail "the Foxglove client's checks"
node "$npm_dir/check_page.mjs" "$url" "$bin/bridge_page.png" || fail "the page in Chromium"
while (( SECONDS - stall_start < 20 )); do all_alive; sleep 1; done
rss1=$(rss_kb)
alive "$stall_pid" || fail "the stalled client exited: $(cat "$run/stall.log")"
stats=$(curl --noproxy '*' -s "${url%%\?*}stats.json") || fail "the bridge stopped serving with a stalled client"
kill -TERM "$stall_pid"; wait "$stall_pid" 2>/dev/null || true
python3 - "$rss0" "$rss1" "$stats" <<'PY'
import json, sys
rss0, rss1, stats = int(sys.argv[1]), int(sys.argv[2]), json.loads(sys.argv[3])
print(f"     bridge RSS {rss0 / 1024:.1f} -> {rss1 / 1024:.1f} MB over the stall; figures {stats}")
assert rss1 < 200 * 1024, "bridge RSS over 200 MB"
assert rss1 - rss0 < 8 * 1024, f"bridge RSS grew {(rss1 - rss0) / 1024:.1f} MB while a client read nothing"
assert stats["dropped"] > 1000, "the stalled client's samples were not dropped by the cap"
PY
echo "ok   a client that read nothing for 20 s: bridge memory bounded, samples dropped (newest wins), the bridge still serves"
all_alive
"$root/deploy/down.sh" "$run" >/dev/null
grep -q "summary: .* CPU" "$run/logs/bridge.log" || fail "no bridge summary at exit"
echo "     $(grep -o 'summary: .*' "$run/logs/bridge.log")"
python3 - "$run/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print("     flight: verdict", s["verdict"], "rmse", s["tracking"]["rmse_m"])
assert s["verdict"] not in ("diverged", "no_data"), "the flight diverged"
assert max(s["tracking"]["max_m"].values()) < 0.5, "excursion above 0.5 m"
PY
echo "ok   the flight held beside the bridge and its clients"
