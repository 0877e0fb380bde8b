#!/usr/bin/env bash
# Start every component in the background.
#   deploy/up.sh [--profile FILE] [--out RUN_DIR] [--domain N] [--standby]
#                [--scenario NAME] [--controller LAW] [--duration S] [--set key=value]...
#                [--restart always|on-failure|never]   (every component's supervisor.policy)
#                [--secure [--security-dir DIR]]   DDS-Security (docs/security.md); the profile
#                key runtime.security.enabled does the same. Certificates: deploy/security/make_certs.sh,
#                made on first use into DIR (default $QUAD_SECURITY_DIR or runs/security).
#                [--bridge [PORT]]   quad-bridge: the flight live for Foxglove and the built-in page at
#                http://127.0.0.1:PORT/ (default 8765; 0: any free port; docs/live-view.md); a fleet's
#                vehicles one each, on PORT, PORT+1, ...
#                [--vehicles N]   a fleet of N vehicles v1..vN on one domain (a profile's
#                fleet.vehicles: that fleet), each a whole stack with its topics under quad/NAME/,
#                in RUN_DIR/vehicles/NAME/ (docs/fleet.md)
#                [--discovery-server [PORT]]   Fast DDS's discovery server (fast-discovery-server on
#                127.0.0.1:PORT, default 11811 + domain) instead of SIMPLE discovery: every participant
#                a client of it (ROS_DISCOVERY_SERVER); deploy/ctl.sh's quadctl too (docs/fleet.md#discovery)
#                [--no-probe]   no machine-stall probe (a fleet's vehicles after the first share its probe)
#                [--chain-cpu N]   the profile's placement turned round: the 1 kHz chain on CPU N, the rest on
#                another (two stacks on one host, each chain on a CPU of its own; a fleet's vehicles get it in turn)
#                [--netns [--netem "delay 5ms 1ms loss 1%"]]   (root) two hosts, vehicle and
#                ground, in network namespaces joined by a veth pair; each component on the host
#                of the profile's hosts.<component>; the link impaired in each direction
#                (deploy/link.sh changes it in flight; docs/hosts-and-links.md#two-hosts-in-network-namespaces).
# Logs go to RUN_DIR/logs/, pid files to RUN_DIR/pids/; runs/current points at
# the newest run folder (deploy/status.sh and deploy/down.sh default to it).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/deploy/lib.sh"
bin="${BUILD_DIR:-$root/build}"
profile="$root/deploy/profiles/default.yaml"
netns=0 netem="" netem_given=0
bridge_port="" vehicles="" discovery_port="" probe=1 chain_cpu=""
out="" domain="${QUAD_DOMAIN_ID:-}" standby=0 sets=() secure=0 security_dir="${QUAD_SECURITY_DIR:-$root/runs/security}" own_dir=0
while [ $# -gt 0 ]; do
  case "$1" in
    --profile) profile="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --standby) standby=1; shift ;;
    --vehicles) vehicles="$2"; shift 2; [[ "$vehicles" =~ ^[0-9]+$ ]] && [ "$vehicles" -ge 1 ] && [ "$vehicles" -le 16 ] ||
      { echo "up.sh: --vehicles expects a count 1-16" >&2; exit 2; } ;;
    --discovery-server) discovery_port=auto; shift; if [[ "${1:-}" =~ ^[0-9]+$ ]]; then discovery_port="$1"; shift; fi ;;
    --bridge) bridge_port=8765; shift; if [[ "${1:-}" =~ ^[0-9]+$ ]]; then bridge_port="$1"; shift; fi ;;
    --netns) netns=1; shift ;;
    --no-probe) probe=0; shift ;;
    --chain-cpu) chain_cpu="$2"; shift 2 ;;
    --netem) netem="$2"; netem_given=1; shift 2 ;;
    --secure) secure=1; shift ;;
    --security-dir) secure=1; security_dir="$2"; own_dir=1; shift 2 ;;
    --scenario) sets+=(--set "scenario.name=$2"); shift 2 ;;
    --controller) sets+=(--set "controller.attitude=$2" --set "controller.position=$2"); shift 2 ;;
    --duration) sets+=(--set "scenario.duration_s=$2"); shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    --restart) for c in plant sensors estimator observer trajectory position attitude recorder probe bridge vehicle fleet; do sets+=(--set "supervisor.policy.$c=$2"); done; shift 2 ;;
    -h|--help) sed -n '2,26p' "$0"; exit 0 ;;
    *) echo "up.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[ -f "$profile" ] || { echo "up.sh: profile '$profile' not found" >&2; exit 2; }
if [ -n "$chain_cpu" ]; then
  ncpu=$(nproc)
  [[ "$chain_cpu" =~ ^[0-9]+$ ]] && [ "$chain_cpu" -lt "$ncpu" ] || { echo "up.sh: --chain-cpu expects a CPU of this host, 0-$(( ncpu - 1 ))" >&2; exit 2; }
  sets+=(--set "runtime.cpus=$chain_cpu")
  for c in position trajectory recorder standby; do sets+=(--set "placement.$c=$(( chain_cpu == 0 ? ncpu - 1 : 0 ))"); done
fi
[ -n "$bridge_port" ] && [ "$bridge_port" -gt 65535 ] && { echo "up.sh: --bridge PORT must be in [0, 65535]" >&2; exit 2; }
[ -n "$bridge_port" ] && [ ! -x "$bin/quad-bridge" ] && { echo "up.sh: $bin/quad-bridge missing: build first (tools/build.sh)" >&2; exit 2; }
[ "$netem_given" = 1 ] && [ "$netns" = 0 ] && { echo "up.sh: --netem needs --netns (one host has no link to impair)" >&2; exit 2; }
if [ "$netns" = 1 ]; then
  [ "$(id -u)" = 0 ] || { echo "up.sh: --netns needs root (network namespaces)" >&2; exit 2; }
  [ -x "$bin/quad-link" ] || { echo "up.sh: --netns needs $bin/quad-link (libnetfilter-queue-dev; tools/setup.sh)" >&2; exit 2; }
  command -v iptables >/dev/null || { echo "up.sh: --netns needs iptables (tools/setup.sh)" >&2; exit 2; }
  # The link's syntax is checked before anything starts.
  "$bin/quad-link" --netem "$netem" --check >/dev/null || exit 2
fi
# A standby pair: a restarted controller rejoins beside its live partner, its
# start-up below the flying stack (runtime.standby_pair, docs/fault-tolerance.md#supervisor).
[ "$standby" = 1 ] && sets+=(--set runtime.standby_pair=true)
for exe in quad-supervise quad-fleet quad-probe quad-plant quad-sensors quad-estimator quad-observer quad-trajectory quad-position quad-attitude quad-vehicle quad-recorder quadctl; do
  [ -x "$bin/$exe" ] || { echo "up.sh: $bin/$exe missing: build first (tools/build.sh)" >&2; exit 2; }
done
domain="${domain:-$(( ($$ % 200) + 20 ))}"
out="${out:-$root/runs/$(date +%Y%m%d-%H%M%S)}"
# The discovery server first: every participant started below (a fleet's
# vehicles' too, through the environment) is its client.
if [ -n "$discovery_port" ]; then
  [ "$netns" = 1 ] && { echo "up.sh: --discovery-server with --netns is not built" >&2; exit 2; }
  command -v fast-discovery-server >/dev/null || { echo "up.sh: --discovery-server needs fast-discovery-server (fastdds-tools; tools/setup.sh)" >&2; exit 2; }
  [ "$discovery_port" = auto ] && discovery_port=$(( 11811 + domain ))
  [ "$discovery_port" -ge 1024 ] && [ "$discovery_port" -le 65535 ] || { echo "up.sh: --discovery-server PORT must be in [1024, 65535]" >&2; exit 2; }
  mkdir -p "$out/logs" "$out/pids"
  fast-discovery-server -i 0 -l 127.0.0.1 -p "$discovery_port" > "$out/logs/discovery.log" 2>&1 &
  echo $! > "$out/pids/discovery.pid"
  sleep 0.3
  alive "$(cat "$out/pids/discovery.pid")" || { echo "up.sh: the discovery server did not start:" >&2; tail -3 "$out/logs/discovery.log" >&2; exit 1; }
  echo "127.0.0.1:$discovery_port" > "$out/discovery_server"  # deploy/ctl.sh exports it
  export ROS_DISCOVERY_SERVER="127.0.0.1:$discovery_port"
fi
# A fleet: each vehicle's whole stack started by this script with the
# vehicle's own profile (quadsim --dump-vehicle), on the one domain.
fleet_args=(--profile "$profile" "${sets[@]}")
[ -n "$vehicles" ] && fleet_args+=(--vehicles "$vehicles")
mkdir -p "$out/logs"
names=$("$bin/quadsim" "${fleet_args[@]}" --list-vehicles 2>"$out/logs/validate.log") || { cat "$out/logs/validate.log" >&2; exit 2; }
if [ -n "$names" ]; then
  [ "$netns" = 1 ] && { echo "up.sh: a fleet with --netns is not built (docs/fleet.md#limits)" >&2; exit 2; }
  # SIMPLE discovery on loopback pings every participant id of a range, and a
  # participant above it is met only by those below: the range must hold every
  # vehicle's participants (up to 12 with an estimator and standbys, and
  # quad-fleet's link to it) and the tools (quadctl, quad-bridge), so the fleet gets a QoS file of its own
  # (docs/fleet.md#limits: the pings grow with the square of the vehicles).
  count=$(printf '%s\n' $names | wc -l)
  # --bridge PORT: a live view per vehicle, on PORT, PORT+1, ... (0: each a free port).
  [ -n "$bridge_port" ] && [ "$bridge_port" != 0 ] && [ $(( bridge_port + count - 1 )) -gt 65535 ] &&
    { echo "up.sh: --bridge $bridge_port: the fleet's $count live views need ports up to $(( bridge_port + count - 1 )), above 65535" >&2; exit 2; }
  mkdir -p "$out/qos"
  sed "s#<maxInitialPeersRange>20</maxInitialPeersRange>#<maxInitialPeersRange>$(( 13 * count + 8 ))</maxInitialPeersRange>#" \
    "$root/deploy/qos/quad_qos.xml" > "$out/qos/fleet.xml"
  grep -q "<maxInitialPeersRange>$(( 13 * count + 8 ))<" "$out/qos/fleet.xml" ||
    { echo "up.sh: deploy/qos/quad_qos.xml has no maxInitialPeersRange of 20 to widen for the fleet" >&2; exit 2; }
  fleet_args+=(--set "runtime.qos_file=$out/qos/fleet.xml")
  "$bin/quadsim" "${fleet_args[@]}" --dump-profile > "$out/profile.yaml"
  echo "$domain" > "$out/domain"
  # A secure fleet: one folder with every vehicle's identities (NAME.<row> of
  # the access table, its topics under quad/NAME/), handed to each vehicle as made.
  [ "$(profile_key "$out/profile.yaml" runtime.security.enabled)" = true ] && secure=1
  if [ "$secure" = 1 ]; then
    [ "$own_dir" = 0 ] && [ -n "$(profile_key "$out/profile.yaml" runtime.security.dir)" ] && { security_dir="$(profile_key "$out/profile.yaml" runtime.security.dir)"; own_dir=1; }
    if [ "$own_dir" = 0 ] || [ ! -f "$security_dir/made_from" ]; then
      "$root/deploy/security/make_certs.sh" --dir "$security_dir" --vehicles "$(printf '%s\n' $names | paste -sd,)" \
        >"$out/logs/make_certs.log" 2>&1 || { cat "$out/logs/make_certs.log" >&2; exit 2; }
    fi
    security_dir="$(cd "$security_dir" && pwd)"
    echo "$security_dir" > "$out/security_dir"
  fi
  # The separation failsafe (docs/fleet.md#separation-failsafe), one for a
  # fleet of two or more, under a supervisor, before the vehicles: it knows
  # each from its first sample, and no vehicle sees its participants arrive in flight.
  mkdir -p "$out/pids" "$out/supervisors" "$out/cmd"
  if [ "$count" -ge 2 ]; then
    fleet_cmd=("$bin/quad-supervise" --profile "$out/profile.yaml" --component fleet --name fleet --run-dir "$out" --
               "$bin/quad-fleet" --profile "$out/profile.yaml" --domain "$domain")
    [ "$secure" = 1 ] && fleet_cmd+=(--set runtime.security.enabled=true --set "runtime.security.dir=$security_dir")
    printf '%q ' "${fleet_cmd[@]}" > "$out/cmd/fleet"
    "${fleet_cmd[@]}" > "$out/logs/fleet.log" 2>&1 &
    echo $! > "$out/supervisors/fleet.pid"
  fi
  : > "$out/fleet"
  ncpu=$(nproc) index=0
  for name in $names; do
    mkdir -p "$out/vehicles/$name"
    "$bin/quadsim" "${fleet_args[@]}" --dump-vehicle "$name" > "$out/vehicles/$name/profile_source.yaml"
    echo "$name" >> "$out/fleet"
    vehicle_args=(--profile "$out/vehicles/$name/profile_source.yaml" --out "$out/vehicles/$name" --domain "$domain")
    # The default placement (the 1 kHz chain on the last CPU, the rest on CPU 0)
    # turned round from vehicle to vehicle: the chains spread over the CPUs
    # (docs/fleet.md#one-process-per-vehicle), not every vehicle's on one.
    v="$out/vehicles/$name/profile_source.yaml"
    if [ "$ncpu" -gt 1 ] && [ "$(profile_key "$v" runtime.cpus)" = last ] && [ "$(profile_key "$v" placement.position)" = 0 ] &&
       [ "$(profile_key "$v" placement.trajectory)" = 0 ] && [ "$(profile_key "$v" placement.recorder)" = 0 ]; then
      vehicle_args+=(--chain-cpu $(( ncpu - 1 - index % ncpu )))
    fi
    [ -n "$bridge_port" ] && vehicle_args+=(--bridge $(( bridge_port == 0 ? 0 : bridge_port + index )))
    index=$(( index + 1 ))
    [ "$standby" = 1 ] && vehicle_args+=(--standby)
    [ "$secure" = 1 ] && vehicle_args+=(--security-dir "$security_dir")
    # One probe for the host: the stall log of the domain has one writer per CPU
    # (docs/timing.md#attribution); the first vehicle's stack runs it.
    [ "$name" = "$(printf '%s\n' $names | head -1)" ] || vehicle_args+=(--no-probe)
    "$0" "${vehicle_args[@]}" | sed "s/^up: /up: $name: /" ||
      { echo "up.sh: vehicle $name did not start; stopping the fleet" >&2; "$root/deploy/down.sh" "$out" >/dev/null 2>&1; exit 1; }
  done
  mkdir -p "$root/runs"
  ln -sfn "$out" "$root/runs/current"
  echo "up: a fleet of $(wc -l < "$out/fleet") vehicles on domain $domain${ROS_DISCOVERY_SERVER:+, discovery server $ROS_DISCOVERY_SERVER}, run folder $out"
  exit 0
fi
mkdir -p "$out/logs" "$out/pids"
# Validate the profile once, with a clear message, before starting anything.
"$bin/quadsim" --profile "$profile" "${sets[@]}" --dump-profile > "$out/profile.yaml" 2>"$out/logs/validate.log" || { cat "$out/logs/validate.log" >&2; exit 2; }
# estimator.kind ekf: quad-estimator makes measured_state from the IMU and
# the motion capture (docs/estimation.md); without it the sensors do.
estimated=0
[ "$(profile_key "$out/profile.yaml" estimator.kind)" = ekf ] && estimated=1
# runtime.security.enabled in the profile means --secure.
security_key() { profile_key "$out/profile.yaml" "runtime.security.$1"; }
[ "$(security_key enabled)" = true ] && secure=1
# vehicle.deployment process: every flying component a thread of one process (docs/fleet.md#one-process-per-vehicle).
per_vehicle=0
[ "$(profile_key "$out/profile.yaml" vehicle.deployment)" = process ] && per_vehicle=1
[ "$per_vehicle" = 1 ] && [ "$netns" = 1 ] &&
  { echo "up.sh: vehicle.deployment process with --netns is not built: its components would all be on one host (docs/fleet.md#limits)" >&2; exit 2; }
# A folder named by the profile (runtime.security.dir) is used as made, like --security-dir.
if [ "$own_dir" = 0 ] && [ -n "$(security_key dir)" ]; then security_dir="$(security_key dir)"; own_dir=1; fi
if [ "$secure" = 1 ]; then
  # Certificates for every identity of deploy/security/access.table, made on
  # first use (outside git) and remade when the table changed or they near
  # expiry; a folder given with --security-dir is used as made (its own table),
  # and made only when empty. Each component checks its own files at start-up.
  if [ "$own_dir" = 0 ] || [ ! -f "$security_dir/made_from" ]; then
    named=$(profile_key "$out/profile.yaml" vehicle.name)  # a named vehicle's identities are NAME.<row>
    "$root/deploy/security/make_certs.sh" --dir "$security_dir" ${named:+--vehicles "$named"} >"$out/logs/make_certs.log" 2>&1 ||
      { cat "$out/logs/make_certs.log" >&2; exit 2; }
  fi
  security_dir="$(cd "$security_dir" && pwd)"
  sets+=(--set runtime.security.enabled=true --set "runtime.security.dir=$security_dir" --set "runtime.security.log_dir=$out/logs")
  "$bin/quadsim" --profile "$profile" "${sets[@]}" --dump-profile > "$out/profile.yaml" 2>"$out/logs/validate.log" || { cat "$out/logs/validate.log" >&2; exit 2; }
  echo "$security_dir" > "$out/security_dir"  # quadctl and deploy/status.sh use it: quadctl --security-dir "$(cat RUN/security_dir)"
fi
echo "$domain" > "$out/domain"
vehicle_name=$(profile_key "$out/profile.yaml" vehicle.name)
[ -n "$vehicle_name" ] && echo "$vehicle_name" > "$out/vehicle"  # deploy/ctl.sh passes it to quadctl
# The link's impairment from the profile (link.delay_ms, jitter_ms,
# loss_percent, the keys quadsim's link model reads) unless --netem gave one.
link_key() { profile_key "$out/profile.yaml" "link.$1"; }
profile_netem=$(awk -v d="$(link_key delay_ms)" -v j="$(link_key jitter_ms)" -v l="$(link_key loss_percent)" 'BEGIN {
  s = ""; if (d + 0 > 0 || j + 0 > 0) s = "delay " d "ms" (j + 0 > 0 ? " " j "ms" : ""); if (l + 0 > 0) s = s (s == "" ? "" : " ") "loss " l "%"; print s }')
if [ "$netem_given" = 0 ] && [ -n "$profile_netem" ]; then
  if [ "$netns" = 1 ]; then
    netem="$profile_netem"
    "$bin/quad-link" --netem "$netem" --check >/dev/null || exit 2
  else
    echo "up.sh: note: the profile's link (\"$profile_netem\") is a vehicle-ground link; on one host there is none (it applies with --netns, and in quadsim)" >&2
  fi
fi
common=(--profile "$out/profile.yaml" --domain "$domain" --realtime)
# Hosts (--netns): a namespace per host, a veth pair between them, addresses
# 10.201.<domain>.1 (vehicle) and .2 (ground). Each host's participants use
# UDP on its own address only, with both hosts as initial peers (its QoS file
# RUN_DIR/qos/<host>.xml: deploy/qos/quad_qos.xml with the addresses put in).
# The packets leaving each veth go through NFQUEUE to that host's quad-link.
host_prefix=()  # the command prefix that runs a component on its host
host_qos=()
if [ "$netns" = 1 ]; then
  mkdir -p "$out/qos" "$out/link"
  printf '%s\n' "$netem" > "$out/link/spec"
  hosts_key() { profile_key "$out/profile.yaml" "hosts.$1"; }
  : > "$out/netns"
  declare -A ns_of addr_of
  for h in vehicle ground; do
    ns_of[$h]="quad${domain}_$h"
    [ $h = vehicle ] && addr_of[$h]="10.201.$domain.1" || addr_of[$h]="10.201.$domain.2"
    echo "$h ${ns_of[$h]} ${addr_of[$h]} q${domain}${h:0:1}" >> "$out/netns"  # down.sh removes these
  done
  fail_netns() { echo "up.sh: $1" >&2; "$root/deploy/down.sh" "$out" >/dev/null 2>&1 || true; exit 1; }
  for h in vehicle ground; do
    ip netns add "${ns_of[$h]}" 2>"$out/logs/netns.log" || fail_netns "cannot create network namespace ${ns_of[$h]}: $(cat "$out/logs/netns.log")"
    ip -n "${ns_of[$h]}" link set lo up
  done
  ip link add "q${domain}v" type veth peer name "q${domain}g" || fail_netns "cannot create the veth pair"
  for h in vehicle ground; do
    dev="q${domain}${h:0:1}"
    ip link set "$dev" netns "${ns_of[$h]}"
    ip -n "${ns_of[$h]}" addr add "${addr_of[$h]}/24" dev "$dev"
    ip -n "${ns_of[$h]}" link set "$dev" up
    # Through the link emulator only while the link is impaired (deploy/link.sh
    # adds and removes the rule): an unimpaired link costs nothing.
    if [ -n "$netem" ]; then
      ip netns exec "${ns_of[$h]}" iptables -A OUTPUT -o "$dev" -j NFQUEUE --queue-num 0 --queue-bypass ||
        fail_netns "iptables NFQUEUE refused in ${ns_of[$h]}"
    fi
    [ $h = vehicle ] && peer="${addr_of[ground]}" || peer="${addr_of[vehicle]}"
    sed -e "s#127\.0\.0\.1#${addr_of[$h]}#g" \
        -e "s#<initialPeersList>#<initialPeersList><locator><udpv4><address>$peer</address></udpv4></locator>#" \
        "$root/deploy/qos/quad_qos.xml" > "$out/qos/$h.xml"
    # One direction of the link each: this host's outgoing packets.
    # FIFO 90: the wire is not one of the hosts' threads (above the stack, below the probe).
    ip netns exec "${ns_of[$h]}" "$bin/quad-link" --queue 0 --priority 90 --name "$h->$([ $h = vehicle ] && echo ground || echo vehicle)" \
        --spec-file "$out/link/spec" --stats "$out/link/$h.json" --seed "$domain" \
        >"$out/logs/link_$h.log" 2>&1 &
    echo $! > "$out/pids/link_$h.pid"
  done
  host_for() { local h; h=$(hosts_key "$1"); echo "${h:-vehicle}"; }
  # summary.json "deployment" (the recorder adds this file at its exit).
  {
    printf '{"hosts": {"vehicle": {"namespace": "%s", "address": "%s"}, "ground": {"namespace": "%s", "address": "%s"}},\n' \
      "${ns_of[vehicle]}" "${addr_of[vehicle]}" "${ns_of[ground]}" "${addr_of[ground]}"
    printf '   "placement": {'
    sep=""
    for c in plant sensors $([ "$estimated" = 1 ] && echo estimator) observer attitude probe trajectory position recorder; do printf '%s"%s": "%s"' "$sep" "$c" "$(host_for $c)"; sep=", "; done
    printf '},\n   "transport": "UDPv4 only: between hosts over the veth pair, within a host on its own address (no shared memory)",\n'
    printf '   "link": {"netem": "%s", "emulator": "quad-link (iptables NFQUEUE on each veth, one direction each)"}}\n' "$netem"
  } > "$out/deployment.json"
fi
on_host() {  # component: the prefix and QoS flag that put it on its host (nothing without --netns)
  host_prefix=() host_qos=()
  [ "$netns" = 1 ] || return 0
  local h; h=$(host_for "$1")
  host_prefix=(ip netns exec "${ns_of[$h]}")
  host_qos=(--set "runtime.qos_file=$out/qos/$h.xml")
}
mkdir -p "$out/cmd" "$out/supervisors"
# Every component runs under quad-supervise (docs/fault-tolerance.md#supervisor): its restart
# policy is the profile's supervisor.policy.<component>. pids/NAME.pid names
# the component's process (the supervisor rewrites it on a restart),
# supervisors/NAME.pid its supervisor; supervisor.jsonl logs starts, exits
# and restarts.
start() {  # name component executable args...   (deploy/restart.sh NAME replays RUN_DIR/cmd/NAME)
  local name="$1" component="$2"; shift 2
  on_host "$component"
  local cmd=("${host_prefix[@]}" "$bin/quad-supervise" --profile "$out/profile.yaml" --component "$component" --name "$name" --run-dir "$out" -- "$@" "${host_qos[@]}")
  printf '%q ' "${cmd[@]}" > "$out/cmd/$name"
  "${cmd[@]}" >"$out/logs/$name.log" 2>&1 &
  echo $! > "$out/supervisors/$name.pid"
}
# The machine-stall probe first, above every thread of the stack (docs/timing.md#attribution); its DDS threads (health only) stay SCHED_OTHER.
[ "$probe" = 1 ] && start probe probe "$bin/quad-probe" "${common[@]}" --set runtime.rt_priority=99 --set runtime.dds_priority=0
start_recorder() {
  local record=(--out "$out"); add_recorder_priorities record --set
  start recorder recorder "$bin/quad-recorder" "${common[@]}" "${record[@]}"
}
if [ "$per_vehicle" = 1 ]; then
  # The recorder as a thread of the vehicle process: the samples reach it
  # in-process, not as a datagram each (docs/fleet.md#one-process-per-vehicle).
  # Not under DDS-Security, where a process runs at one priority (docs/security.md).
  record=()
  if [ "$secure" = 1 ]; then start_recorder
  else record=(--record "$out"); add_recorder_priorities record --record-set; fi
  start vehicle vehicle "$bin/quad-vehicle" "${common[@]}" "${record[@]}"
else
  start_recorder
  start plant plant "$bin/quad-plant" "${common[@]}"
  start sensors sensors "$bin/quad-sensors" "${common[@]}"
  [ "$estimated" = 1 ] && start estimator estimator "$bin/quad-estimator" "${common[@]}"
  start observer observer "$bin/quad-observer" "${common[@]}"
  start trajectory trajectory "$bin/quad-trajectory" "${common[@]}"
  start position position "$bin/quad-position" "${common[@]}" --instance position
  start attitude attitude "$bin/quad-attitude" "${common[@]}" --instance attitude
fi
# The live view (docs/live-view.md): every thread at SCHED_OTHER, below the whole stack; on the ground host.
if [ -n "$bridge_port" ]; then
  bridge_secure=()
  [ "$secure" = 1 ] && bridge_secure=(--security-dir "$security_dir")
  start bridge bridge "$bin/quad-bridge" --profile "$out/profile.yaml" --domain "$domain" --port "$bridge_port" "${bridge_secure[@]}"
fi
if [ "$standby" = 1 ]; then
  start position_b position "$bin/quad-position" "${common[@]}" --instance position_b --standby
  start attitude_b attitude "$bin/quad-attitude" "${common[@]}" --instance attitude_b --standby
fi
mkdir -p "$root/runs"
ln -sfn "$out" "$root/runs/current"
# Each supervisor writes its component's pid file at once; then every
# component must still be running after 0.5 s (a bad flag or profile exits at
# start-up, with code 2, which no policy restarts).
for f in "$out"/supervisors/*.pid; do
  name=$(basename "$f" .pid)
  for i in $(seq 1 100); do [ -f "$out/pids/$name.pid" ] && break; sleep 0.01; done
done
sleep 0.5
for f in "$out"/supervisors/*.pid; do
  name=$(basename "$f" .pid)
  if [ ! -f "$out/pids/$name.pid" ] || ! alive "$(cat "$out/pids/$name.pid")" || grep -q "\"$name\", \"event\": \"restart\"" "$out/supervisor.jsonl" 2>/dev/null; then
    echo "up.sh: $name exited at start-up:" >&2; tail -5 "$out/logs/$name.log" >&2
    "$root/deploy/down.sh" "$out" >/dev/null 2>&1 || true
    exit 1
  fi
done
# The kernel's softirq threads of the stack's CPUs to FIFO (runtime.softirq_priority,
# docs/realtime.md#scheduling): UDP is delivered there; down.sh puts them back.
if [ -n "$bridge_port" ]; then
  for i in $(seq 1 100); do grep -q "page at " "$out/logs/bridge.log" 2>/dev/null && break; sleep 0.02; done
  grep -o "http://[^ ]*" "$out/logs/bridge.log" | head -1 > "$out/bridge_url"
fi
softirq_priority=$(profile_key "$out/profile.yaml" runtime.softirq_priority)
softirq=$("$root/deploy/softirq.sh" raise "$out" "${softirq_priority:-0}" 2>&1) || echo "up.sh: $softirq" >&2
echo "up: $(ls "$out"/pids | wc -l) components on domain $domain$([ "$secure" = 1 ] && echo ", DDS-Security ($security_dir)")${softirq:+, $softirq}, run folder $out"
if [ -s "$out/bridge_url" ]; then
  url=$(cat "$out/bridge_url"); ws=${url#http://}
  echo "up: live view at $url (in the Foxglove app: open a connection to ws://${ws%%/*})"
fi
