#!/usr/bin/env bash
# MCAP round trip: quad-recorder records what a test publisher sends; an
# independent reader (npm @mcap/core + @foxglove/omgidl-serialization, installed
# here from the npm registry) decodes every channel with the stored schema and
# checks the values. Also: quad-report on a truncated and a corrupt file, a kill -9 leaves the chunks written so far readable
# (no footer), and an unwritable output path is a clear error.
source "$(dirname "$0")/../integration/lib.sh"
n=400
# 1) an unwritable path: clear error, exit 2
set +e; out=$("$bin/quad-recorder" --domain "$domain" --out /proc/quad_no_such_dir --duration 1 2>&1); rc=$?; set -e
[ $rc -eq 2 ] && grep -q "cannot" <<<"$out" || fail "unwritable path: rc $rc, $out"
echo "ok   unwritable output path -> exit 2: $(grep -o 'cannot.*' <<<"$out" | head -1)"
# 2) record, stop cleanly
"$bin/quad-recorder" --domain "$domain" --out "$run/rec" > "$run/recorder.log" 2>&1 &
rec=$!
"$bin/mcap_test_publisher" --domain "$domain" --count "$n" --matched 1
kill -TERM "$rec"; wait "$rec" || fail "recorder exited with an error: $(tail -3 "$run/recorder.log")"
[ -s "$run/rec/recording.mcap" ] || fail "no recording.mcap"
python3 - "$run/rec/summary.json" "$n" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); n = int(sys.argv[2])
r = s["recorder"]["quad/trajectory/reference"]
assert r["received"] == n and r["lost"] == 0, r
print("ok   summary.json recorder counts: reference received %d, lost %d" % (r["received"], r["lost"]))
PY
# 3) quad-report on good, truncated and corrupt files
"$bin/quad-report" "$run/rec" --out "$run/rep" --no-plots >/dev/null || fail "quad-report on a good recording"
size=$(stat -c %s "$run/rec/recording.mcap")
head -c $((size / 2)) "$run/rec/recording.mcap" > "$run/half.mcap"
out=$("$bin/quad-report" "$run/half.mcap" --out "$run/rep_half" --no-plots 2>&1) || fail "truncated file: $out"
grep -q "truncated" <<<"$out" || fail "truncation not reported: $out"
echo "ok   truncated recording: $out"
printf 'garbage' > "$run/bad.mcap"
set +e; out=$("$bin/quad-report" "$run/bad.mcap" --no-plots 2>&1); rc=$?; set -e
[ $rc -eq 2 ] && grep -q "not an MCAP file" <<<"$out" || fail "bad magic: rc $rc $out"
echo "ok   not an MCAP file -> exit 2"
cp "$run/rec/recording.mcap" "$run/corrupt.mcap"
python3 - "$run/corrupt.mcap" <<'PY'
import sys
import struct
p = sys.argv[1]; b = bytearray(open(p, "rb").read())
i = 8
while b[i] != 0x06:                  # walk the records to the first chunk
    i += 9 + struct.unpack_from("<Q", b, i + 1)[0]
for k in range(i + 120, i + 600): b[k] ^= 0x5A   # scramble its compressed records
open(p, "wb").write(bytes(b))
PY
set +e; out=$("$bin/quad-report" "$run/corrupt.mcap" --no-plots 2>&1); rc=$?; set -e
[ $rc -eq 2 ] && grep -qi "corrupt" <<<"$out" || fail "corrupt chunk: rc $rc $out"
echo "ok   corrupt chunk -> exit 2: $out"
# 4) kill -9 mid-recording: chunks written so far stay readable
"$bin/quad-recorder" --domain "$domain" --out "$run/killed" > "$run/killed.log" 2>&1 &
rec=$!
"$bin/mcap_test_publisher" --domain "$domain" --count 2000 --matched 1 --rate 1000 >/dev/null
kill -KILL "$rec"; wait "$rec" 2>/dev/null || true
# 5) the independent reader (the checks above need no npm)
if ! npm_checks "$root/tests/mcap"; then
  echo "SKIP: npm install failed (npm missing or the registry unreachable; see $npm_dir/npm-install.log):"
  echo "      the independent reader's decode and the killed recorder's readable chunks were not checked"
  exit 77
fi
check="$npm_dir"
node "$check/verify_mcap.mjs" "$run/rec/recording.mcap" "$n"
node --input-type=module - "$run/killed/recording.mcap" "$check" <<'JS'
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";
const [file, dir] = process.argv.slice(2);
const require = createRequire(dir + "/package.json");
const { McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");
const reader = new McapStreamReader({ decompressHandlers: await loadDecompressHandlers(), validateCrcs: true });
reader.append(await readFile(file));
let messages = 0, footer = false, rec;
while ((rec = reader.nextRecord())) { if (rec.type === "Message") messages++; if (rec.type === "Footer") footer = true; }
if (messages === 0) { console.error("FAIL: nothing readable after kill -9"); process.exit(1); }
console.log(`ok   after kill -9: ${messages} messages readable up to the last complete chunk, footer ${footer ? "present" : "absent (expected)"}`);
JS
