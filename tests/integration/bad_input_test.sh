#!/usr/bin/env bash
# Bad profile / unknown scenario / unknown controller / bad QoS file / bad
# domain: every executable exits 2 with a clear message, never a crash or hang.
source "$(dirname "$0")/lib.sh"
badyaml="$run/bad.yaml"; printf 'gains: [unclosed\n' > "$badyaml"
expect() {  # expected-text command...
  local want="$1"; shift
  set +e; out=$(timeout 20 "$@" 2>&1); rc=$?; set -e
  [ "$rc" -eq 2 ] || fail "'$*' exited $rc (want 2): $out"
  grep -qi -- "$want" <<<"$out" || fail "'$*' said: $out (want '$want')"
  echo "ok   $(basename "$1") ${*:2} -> $want"
}
for exe in quad-plant quad-sensors quad-estimator quad-observer quad-trajectory quad-position quad-attitude quad-recorder; do
  expect "cannot open" "$bin/$exe" --profile /nonexistent/profile.yaml
  expect "malformed" "$bin/$exe" --profile "$badyaml"
  expect "unknown value 'circle'" "$bin/$exe" --set scenario.name=circle
  expect "unknown value 'lqr'" "$bin/$exe" --set controller.attitude=lqr
  expect "not found" "$bin/$exe" --set runtime.qos_file=/nonexistent/qos.xml --duration 1
  expect "participant profile 'nope'" "$bin/$exe" --set runtime.participant_profile=nope --duration 1
  expect "domain" "$bin/$exe" --domain 999
  expect "unknown option" "$bin/$exe" --bogus
done
expect "unknown value 'circle'" "$bin/quadsim" --scenario circle
expect "unknown law 'lqr'" "$bin/quadsim" --controllers stntsmc,lqr
expect "range" "$bin/quadsim" --set gains.attitude.gamma=3
expect "unknown command" "$bin/quadctl" frobnicate
expect "unknown value 'circle'" "$root/deploy/up.sh" --out "$run/x" --scenario circle
expect "estimator.kind is 'none'" "$bin/quad-estimator" --domain "$domain"
expect "estimator.horizon_ms" "$bin/quadsim" --estimator ekf --set estimator.mocap_latency_ms=40
expect "estimator.mocap_dropouts" "$bin/quadsim" --set estimator.mocap_dropouts=soon
expect "unknown option" "$root/deploy/demo.sh" --bogus
