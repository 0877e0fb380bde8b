// The benchmark's client (tools/bench_bridge.sh): subscribes to the given
// topics of a quad-bridge and measures each sample's age on arrival, from
// its CDR header's publish stamp (CLOCK_MONOTONIC; process.hrtime is that
// clock) to the client's receipt.
//   node bench_client.mjs ws://127.0.0.1:PORT SECONDS OUT.json TOPIC...
import WebSocket from "ws";
import { writeFileSync } from "node:fs";

const [url, secondsText, out, ...topics] = process.argv.slice(2);
const ws = new WebSocket(url, ["foxglove.websocket.v1"]);
ws.binaryType = "nodebuffer";
const ages = [], counts = {};
let subs = new Map(), t0 = 0;
ws.on("message", (data, binary) => {
  if (!binary) {
    const m = JSON.parse(data.toString());
    if (m.op !== "advertise") return;
    const chosen = m.channels.filter((c) => topics.includes(c.topic));
    chosen.forEach((c, i) => subs.set(i + 1, c));
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: chosen.map((c, i) => ({ id: i + 1, channelId: c.id })) }));
    t0 = Number(process.hrtime.bigint());
    setTimeout(finish, Number(secondsText) * 1000);
    return;
  }
  const now = process.hrtime.bigint();
  const c = subs.get(data.readUInt32LE(1));
  if (!c) return;
  counts[c.topic] = (counts[c.topic] ?? 0) + 1;
  if (c.encoding !== "cdr" || data.length < 13 + 20) return;
  const stamp = data.readBigInt64LE(13 + 12);  // payload: 4-byte encapsulation, seq, stamp_ns
  ages.push(Number(now - stamp) / 1e6);
});
function finish() {
  ages.sort((a, b) => a - b);
  const q = (p) => ages.length ? ages[Math.min(ages.length - 1, Math.floor(p * ages.length))] : null;
  const seconds = (Number(process.hrtime.bigint()) - t0) / 1e9;
  const result = { samples: ages.length, seconds, per_topic_per_s: Object.fromEntries(Object.entries(counts).map(([k, v]) => [k, v / seconds])),
                   age_ms: { p50: q(0.5), p99: q(0.99), max: ages.at(-1) ?? null } };
  writeFileSync(out, JSON.stringify(result, null, 1));
  ws.close();
  process.exit(0);
}
ws.on("error", (e) => { console.error("bench client: " + e.message); process.exit(1); });
