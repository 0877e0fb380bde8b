// Reads a quad-recorder MCAP with independent readers (@mcap/core + the
// @foxglove OMG IDL CDR deserializer), decodes every channel's messages with
// the schema stored in the file, and checks the values the test publisher
// (build/mcap_test_publisher) wrote: sample k carries known values.
//   node verify_mcap.mjs recording.mcap N
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";

const [file, countText] = process.argv.slice(2);
const expected = Number(countText);
const handle = await open(file, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: await loadDecompressHandlers(),
});
const fail = (msg) => { console.error("FAIL: " + msg); process.exit(1); };
const readers = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (schema.encoding !== "omgidl" || ch.messageEncoding !== "cdr") fail(`channel ${ch.topic}: ${schema.encoding}/${ch.messageEncoding}`);
  readers.set(id, { topic: ch.topic, reader: new MessageReader(schema.name, parseIDL(new TextDecoder().decode(schema.data))), n: 0 });
}
const close = (a, b, what) => { if (Math.abs(a - b) > 1e-9) fail(`${what}: ${a} != ${b}`); };
let total = 0;
for await (const msg of reader.readMessages()) {
  const r = readers.get(msg.channelId);
  const m = r.reader.readMessage(msg.data);
  total++;
  // The recorder's own health (and any other component's) is recorded too: decoded, not value-checked.
  if (r.topic === "quad/health" && m.component_name !== "test_pub") continue;
  const k = Number(m.hdr.seq);
  if (k < 1) fail(`${r.topic}: seq ${k}`);
  close(m.hdr.sim_time, k * 0.001, `${r.topic} sim_time of sample ${k}`);
  if (msg.publishTime <= 0n || msg.logTime <= 0n) fail(`${r.topic}: timestamps not set`);
  if (r.topic === "quad/trajectory/reference") {
    [k, 2 * k, 3 * k].forEach((v, i) => close(m.position[i], v, `reference.position[${i}]`));
    close(m.yaw, k / 10, "reference.yaw");
  } else if (r.topic === "quad/attitude/actuator_cmd") {
    [1, 2, 3, 4].forEach((v, i) => close(m.rotor_speed[i], 100 * v + k, `actuator_cmd.rotor_speed[${i}]`));
    if (m.law !== "stntsmc" || m.instance !== "test_pub") fail(`actuator_cmd strings ${m.law} ${m.instance}`);
  } else if (r.topic === "quad/control/select") {
    if (m.target !== "attitude" || m.law !== "ntsmc") fail(`select strings ${m.target} ${m.law}`);
    if (m.parameters.length !== 2 || m.parameters[1].key !== "tau2") fail("select parameters");
    close(m.parameters[0].value, k * 1.5, "select.parameters[0].value");
  } else if (r.topic === "quad/health") {
    if (m.component_name !== "test_pub" || m.latency.length !== 3 || m.events.length !== 2) fail("health sequences");
    close(m.latency[2].p99_us, k + 0.5, "health.latency[2].p99_us");
    if (m.events[1] !== `event ${k}`) fail(`health.events[1] = ${m.events[1]}`);
  }
  r.n++;
}
const stats = reader.statistics;
if (Number(stats.messageCount) !== total) fail(`statistics say ${stats.messageCount}, read ${total}`);
for (const r of readers.values()) {
  if (["quad/trajectory/reference", "quad/attitude/actuator_cmd", "quad/control/select", "quad/health"].includes(r.topic) && r.n !== expected)
    fail(`${r.topic}: ${r.n} messages, published ${expected}`);
}
const md = [];
for await (const m of reader.readMetadata({ name: "recorder_counts" })) md.push(m);
if (md.length !== 1) fail("no recorder_counts metadata");
const counts = md[0].metadata;
if (Number(counts.get("quad/trajectory/reference.received")) !== expected) fail("metadata received count");
console.log(`ok: ${total} messages on ${readers.size} channels decoded with the stored omgidl schemas; values match; chunks ${stats.chunkCount}`);
await handle.close();
