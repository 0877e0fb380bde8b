#!/usr/bin/env bash
# Two hosts (deploy/up.sh --netns, docs/hosts-and-links.md#two-hosts-in-network-namespaces): vehicle (plant,
# sensors, observer, attitude, probe) and ground (trajectory, position,
# recorder) in network namespaces joined by a veth pair, each direction of the
# link delayed 2 ms by its host's quad-link. A 5 m hover:
#   - each component runs in its host's namespace;
#   - the control traffic crossed the veth (its packet counters, both ways)
#     and saw the link's delay (the attitude's setpoint latency p50 >= 2 ms);
#   - a 1 s cut (deploy/link.sh cut: a DROP rule on each veth) takes the setpoints from the vehicle: the
#     attitude controller flies its level descent; the restore returns it to
#     the setpoints and the vehicle to its hover point;
#   - quadctl runs on the ground (deploy/ctl.sh: inside the ground's namespace)
#     and reaches the vehicle: status lists the vehicle's components, a law
#     swap of the vehicle's attitude controller is acknowledged;
#   - the report groups latency per link: the vehicle-to-ground streams carry
#     the delay, the streams within the vehicle do not;
#   - deploy/down.sh leaves no namespace, veth or process behind.
# Skipped (exit 77) where network namespaces or NFQUEUE are not available.
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin_dir="${BUILD_DIR:-$root/build}"
[ "$(id -u)" = 0 ] || { echo "SKIP: network namespaces need root"; exit 77; }
[ -x "$bin_dir/quad-link" ] || { echo "SKIP: quad-link not built (libnetfilter-queue-dev missing)"; exit 77; }
command -v iptables >/dev/null || { echo "SKIP: no iptables"; exit 77; }
if ! ip netns add "quadcheck$$" 2>/dev/null; then echo "SKIP: network namespaces not permitted here"; exit 77; fi
if ! ip netns exec "quadcheck$$" iptables -A OUTPUT -j NFQUEUE --queue-num 0 --queue-bypass 2>/dev/null; then
  ip netns del "quadcheck$$"; echo "SKIP: the iptables NFQUEUE target is not available"; exit 77
fi
ip netns del "quadcheck$$"
source "$(dirname "$0")/lib.sh"
# The link's 2 ms from the profile's link.delay_ms (the key quadsim's link model reads; --netem would override it).
"$root/deploy/up.sh" "${stack_cpu[@]}" --profile "$root/deploy/profiles/hover.yaml" --out "$run" --domain "$domain" --duration 22 \
    --netns --set link.delay_ms=2
read -r _ ns_v addr_v dev_v < <(grep '^vehicle ' "$run/netns")
read -r _ ns_g addr_g dev_g < <(grep '^ground ' "$run/netns")
sleep 2
for c in plant sensors observer attitude probe; do
  [ "$(ip netns identify "$(cat "$run/pids/$c.pid")")" = "$ns_v" ] || fail "$c is not in the vehicle's namespace"
done
for c in trajectory position recorder; do
  [ "$(ip netns identify "$(cat "$run/pids/$c.pid")")" = "$ns_g" ] || fail "$c is not in the ground's namespace"
done
echo "ok: vehicle components in $ns_v ($addr_v), ground components in $ns_g ($addr_g)"
"$root/deploy/ctl.sh" "$run" status --seconds 1.5 --json > "$run/ctl_status.json" || fail "quadctl status from the ground failed"
python3 - "$run/ctl_status.json" <<'PY'
import json, sys
seen = {c["instance"] for c in json.load(open(sys.argv[1]))["components"]}
missing = {"plant", "sensors", "attitude", "observer"} - seen
assert not missing, f"quadctl on the ground did not hear the vehicle's {missing} (heard {sorted(seen)})"
print(f"ok: quadctl status from the ground heard {sorted(seen)}")
PY
"$root/deploy/ctl.sh" "$run" swap attitude ntsmc --timeout 5 > "$run/ctl_swap.txt" 2>&1 || fail "quadctl swap from the ground: $(cat "$run/ctl_swap.txt")"
grep -q accepted "$run/ctl_swap.txt" || fail "the swap from the ground was not confirmed: $(cat "$run/ctl_swap.txt")"
echo "ok: swap from the ground: $(tail -1 "$run/ctl_swap.txt")"
sleep 5
"$root/deploy/link.sh" "$run" cut
sleep 1
"$root/deploy/link.sh" "$run" restore
wait_flight_end 21
counters() { ip -n "$1" -s -j link show dev "$2" | python3 -c 'import json,sys; s=json.load(sys.stdin)[0]["stats64"]; print(s["tx"]["packets"], s["rx"]["packets"])'; }
read -r v_tx v_rx < <(counters "$ns_v" "$dev_v")
read -r g_tx g_rx < <(counters "$ns_g" "$dev_g")
echo "veth packets: vehicle tx $v_tx rx $v_rx, ground tx $g_tx rx $g_rx"
all_alive "at the end of the flight"
"$root/deploy/down.sh" "$run" >/dev/null
ip netns list | grep -qE "^($ns_v|$ns_g)( |$)" && fail "a namespace was left behind: $(ip netns list)"
ip link show "$dev_v" >/dev/null 2>&1 && fail "veth $dev_v left behind"
for f in "$run"/supervisors/*.pid "$run"/pids/*.pid; do [ -f "$f" ] && alive "$(cat "$f")" && fail "$(basename "$f") still running"; done
echo "ok: down.sh removed both namespaces and the veth pair"
"$bin/quad-report" "$run" --csv "$run/csv" --no-plots >/dev/null || fail "quad-report failed"
python3 - "$run" "$v_tx" "$v_rx" "$g_tx" "$g_rx" "$root/tools" <<'PY'
import csv, json, math, os, re, sys
run = sys.argv[1]
v_tx, v_rx, g_tx, g_rx = (int(x) for x in sys.argv[2:6])
sys.path.insert(0, sys.argv[6])
from report_links import link_latency
# 30 s of 1 kHz topics to the ground (position, trajectory, recorder) and 200 Hz setpoints back.
assert v_tx > 30000 and g_rx > 30000, f"vehicle -> ground: tx {v_tx}, rx {g_rx} packets"
assert g_tx > 3000 and v_rx > 3000, f"ground -> vehicle: tx {g_tx}, rx {v_rx} packets"
links = {h: json.load(open(f"{run}/link/{h}.json")) for h in ("vehicle", "ground")}
for h, l in links.items():
    print(f"quad-link {l['name']}: {l['packets']} packets held for the delay, {l['verdict_calls']} verdict calls, "
          f"release late mean {l['release_late_mean_us']:.0f} us, max {l['release_late_max_us']:.0f} us")
    assert l["packets"] > 3000 and l["dropped"] == 0, f"{h}: the link saw {l}"
s = json.load(open(f"{run}/summary.json"))
sp = s["latency_us"]["quad/position/attitude_setpoint"]
print(f"attitude_setpoint across the link: latency p50 {sp['p50']:.0f} us, p99 {sp['p99']:.0f} us (delay 2000 us)")
assert 1900 <= sp["p50"] < 4000, f"the setpoints did not see the link's 2 ms: {sp}"
assert s["deployment"]["link"]["netem"] == "delay 2ms", f"the profile's link.delay_ms did not reach the link: {s['deployment']['link']}"
by_link = {}
for link, topic, reader, st in link_latency(s):
    by_link.setdefault(link, []).append((topic, reader, st["p50"]))
for link, rows in sorted(by_link.items()):
    print(f"link {link}: {len(rows)} streams, p50 {min(r[2] for r in rows):.0f}-{max(r[2] for r in rows):.0f} us")
for link in ("vehicle -> ground", "ground -> vehicle", "within vehicle"):
    assert by_link.get(link), f"no {link} streams in the report's grouping: {sorted(by_link)} (keys {sorted(s)}, deployment {s.get('deployment')})"
crossing = by_link["vehicle -> ground"] + by_link["ground -> vehicle"]
assert all(p50 >= 1900 for _, _, p50 in crossing), f"a cross-link stream without the delay: {crossing}"
assert all(p50 < 1900 for _, _, p50 in by_link["within vehicle"]), f"a stream within the vehicle saw the delay: {by_link['within vehicle']}"
ev = s.get("events", [])
t = lambda e: float(re.search(r"t=([0-9.]+)", e).group(1))
level = [t(e) for e in ev if e.startswith("attitude:") and "flying level descent" in e]
back = [t(e) for e in ev if e.startswith("attitude:") and "flying setpoint" in e]
assert level, f"the cut did not take the setpoints from the vehicle: {ev}"
assert back and max(back) > level[0], f"no return to the setpoints after the restore: {ev}"
print(f"cut: level descent at t={level[0]:.2f}, setpoints again at t={max(back):.2f}")
rows = list(csv.DictReader(open(f"{run}/csv/true_state.csv")))
end = rows[-1]
d = math.dist((float(end["x"]), float(end["y"]), float(end["z"])), (0, 0, 5))
tilt = max(math.degrees(math.acos(math.cos(float(r["phi"])) * math.cos(float(r["theta"])))) for r in rows)
print(f"end of flight {1e3 * d:.0f} mm from the hover point, tilt max {tilt:.1f} deg, verdict {s['verdict']}")
assert d < 0.3, f"the vehicle did not return to its hover point: {d:.2f} m"
from judge import Judge
j = Judge(os.environ["QUAD_TEST_NAME"], s)
j.timing(tilt < 30, f"tilt {tilt:.1f} deg < 30")
print("ok: across the link, cut and restored")
j.finish()
PY
