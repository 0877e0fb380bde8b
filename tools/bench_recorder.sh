#!/usr/bin/env bash
# Recorder throughput benchmark: a publisher sends 4 topics (reference,
# actuator_cmd, control/select, health; ~100-600 B each) at increasing rates
# for --seconds each; the recorder writes MCAP. Reports, per rate, the samples
# and bytes recorded per second and the samples lost (seq gaps) or dropped.
# Writes JSON (--json FILE, default bench_recorder.json).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=8 json="bench_recorder.json" rates="1000 2000 4000 8000"
source "$root/deploy/lib.sh"
parse_options 2,7 "seconds json rates" "$@"
"$root/tools/setup.sh"; "$root/tools/build.sh" >/dev/null
bin="${BUILD_DIR:-$root/build}"
work=$(mktemp -d /tmp/quad_benchrec.XXXXXX)
rec=""
trap '[ -n "$rec" ] && kill "$rec" 2>/dev/null; rm -rf "$work"' EXIT
domain=$(( ($$ % 50) + 180 ))
results=()
for rate in $rates; do
  n=$(python3 -c "print(int($rate * $seconds))")
  "$bin/quad-recorder" --domain "$domain" --out "$work/$rate" > "$work/$rate.log" 2>&1 &
  rec=$!
  start=$(date +%s.%N)
  "$bin/mcap_test_publisher" --domain "$domain" --count "$n" --rate "$rate" --matched 2 >/dev/null
  end=$(date +%s.%N)
  kill -TERM "$rec"; wait "$rec" || true; rec=""
  results+=("$rate $n $start $end $work/$rate")
  domain=$((domain + 1))
done
python3 - "$json" "${results[@]}" <<'PY'
import json, os, sys
out = sys.argv[1]; rows = []
for r in sys.argv[2:]:
    rate, n, start, end, d = r.split(); rate, n = float(rate), int(n)
    s = json.load(open(f"{d}/summary.json"))["recorder"]
    topics = ["quad/trajectory/reference", "quad/attitude/actuator_cmd", "quad/control/select", "quad/health"]
    rec = sum(s[t]["received"] for t in topics); lost = sum(s[t]["lost"] for t in topics)
    span = n / rate
    size = os.path.getsize(f"{d}/recording.mcap")
    rows.append({"rate_hz_per_topic": rate, "published": 4 * n, "recorded": rec, "lost": lost, "missing": max(0, 4 * n - rec),  # recorded includes the recorder's own 2 Hz health
                 "samples_per_s": rec / span, "mcap_mb_per_s": size / span / 1e6})
json.dump(rows, open(out, "w"), indent=2)
print("%10s %10s %10s %8s %8s %12s %10s" % ("Hz/topic", "published", "recorded", "lost", "missing", "samples/s", "MCAP MB/s"))
for r in rows:
    print("%10.0f %10d %10d %8d %8d %12.0f %10.2f" % (r["rate_hz_per_topic"], r["published"], r["recorded"], r["lost"], r["missing"], r["samples_per_s"], r["mcap_mb_per_s"]))
print("wrote " + out)
PY
