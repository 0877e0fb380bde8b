#!/usr/bin/env bash
# Swap stntsmc -> ntsmc -> pid -> stntsmc during one flight (figure8): each
# swap confirmed on quad/control/status, recorded as an event, no divergence;
# a gain set in flight and a swap with a gain in one request are applied (the
# law and the gains both); an unknown law, a NaN gain and a component that
# does not exist are rejected with a reason and change nothing.
source "$(dirname "$0")/lib.sh"
"$root/deploy/up.sh" "${stack_cpu[@]}" --profile "$root/deploy/profiles/default.yaml" --out "$run" --domain "$domain" --duration 30
sleep 7
ctl() { local cmd="$1"; shift; "$bin/quadctl" "$cmd" --domain "$domain" "$@"; }
for law in ntsmc pid stntsmc; do
  out=$(ctl swap attitude "$law" --timeout 5) || fail "attitude swap to $law: $out"
  echo "$out"; grep -q "accepted" <<<"$out" || fail "attitude swap to $law not confirmed"
  out=$(ctl swap position "$law" --timeout 5) || fail "position swap to $law: $out"
  echo "$out"
  sleep 1
done
out=$(ctl set attitude tau1=450 --timeout 5) || fail "a gain in flight: $out"
echo "$out"; grep -q "accepted.*gains updated" <<<"$out" || fail "gain not confirmed: $out"
out=$(ctl swap attitude ntsmc --set tau1=500 --timeout 5) || fail "swap with a gain: $out"
echo "$out"; grep -q "accepted.*switching to ntsmc, gains updated" <<<"$out" || fail "swap with a gain not confirmed: $out"
sleep 1
grep -E "^attitude .*ntsmc \(practical\)" <<<"$(ctl status)" >/dev/null || fail "the swap with a gain did not switch the law"
out=$(ctl swap attitude stntsmc --timeout 5) || fail "back to stntsmc: $out"
sleep 1
set +e
out=$(ctl swap attitude lqr --timeout 5); rc=$?
set -e
[ $rc -ne 0 ] && grep -q "REJECTED.*unknown attitude law 'lqr'" <<<"$out" || fail "unknown law not rejected: $out"
echo "$out"
set +e
out=$(ctl set attitude tau1=nan --timeout 5); rc=$?
set -e
[ $rc -ne 0 ] && grep -q "REJECTED.*finite" <<<"$out" || fail "NaN gain not rejected: $out"
echo "$out"
set +e
out=$(ctl swap rotor stntsmc --timeout 5); rc=$?
set -e
[ $rc -ne 0 ] && grep -q "no component 'rotor'" <<<"$out" || fail "unknown component not rejected: $out"
echo "$out"
status=$(ctl status)
grep -E "^attitude .*stntsmc \(practical\)" <<<"$status" >/dev/null || fail "active law after the rejects is not stntsmc: $status"
all_alive
"$root/deploy/down.sh" "$run" >/dev/null
python3 - "$run" <<'PY'
import json, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
ev = s.get("events", [])
print("verdict", s["verdict"], "rmse", s["tracking"]["rmse_m"])
accepted = [e for e in ev if "accepted" in e]
rejected = [e for e in ev if "rejected" in e]
print("\n".join(ev))
assert len([e for e in accepted if e.startswith("attitude")]) >= 3, "swaps not recorded as events"
assert rejected, "rejections not recorded"
assert s["verdict"] not in ("diverged", "no_data"), "diverged during the swaps"
assert max(s["tracking"]["max_m"].values()) < 0.5, "excursion above 0.5 m"
PY
