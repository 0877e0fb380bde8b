// An independent Foxglove client of a running quad-bridge (tests/bridge/bridge_test.sh):
// @foxglove/ws-protocol's FoxgloveClient over `ws`, messages decoded with the
// advertised omgidl schemas by @foxglove/omgidl-serialization.
//   node check_protocol.mjs ws://127.0.0.1:PORT HOVER_Z RATE_CAP_HZ
// Checks: channels and schemas; true_state decoded, finite, at the hover
// height, at most the rate cap; the live channel; a gain read and set; a law
// swapped by client publishing (quad/control/status shows it); bad input gets
// an error status while another client keeps its stream; subprotocols.
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
const { FoxgloveClient } = wsProtocol;
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";

const [url, hoverZText, capText] = process.argv.slice(2);
const hoverZ = Number(hoverZText), cap = Number(capText);
const fail = (msg) => { console.error("FAIL: " + msg); process.exit(1); };
const ok = (msg) => console.log("ok   " + msg);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const within = (ms, what, pred) => new Promise((resolve, reject) => {
  const t0 = Date.now();
  const poll = () => { const v = pred(); if (v) return resolve(v); if (Date.now() - t0 > ms) return reject(new Error("timed out: " + what)); setTimeout(poll, 20); };
  poll();
});
process.on("unhandledRejection", (e) => fail(e.message ?? e));

function connect(protocol = FoxgloveClient.SUPPORTED_SUBPROTOCOL) {
  const client = new FoxgloveClient({ ws: new WebSocket(url, [protocol]) });
  const state = { info: null, channels: new Map(), statuses: [], params: [], messages: new Map() };
  client.on("serverInfo", (i) => (state.info = i));
  client.on("advertise", (cs) => cs.forEach((c) => state.channels.set(c.id, c)));
  client.on("status", (s) => state.statuses.push(s));
  client.on("parameterValues", (p) => state.params.push(p));
  client.on("message", (m) => {
    const list = state.messages.get(m.subscriptionId) ?? [];
    list.push({ ...m, at: performance.now() });
    state.messages.set(m.subscriptionId, list);
  });
  client.on("error", (e) => fail("client error: " + (e?.message ?? e)));
  return { client, state };
}

// 1) channels and schemas
const { client, state } = connect();
await within(5000, "serverInfo and advertise", () => state.info && state.channels.size > 0);
for (const cap of ["parameters", "clientPublish"]) if (!state.info.capabilities.includes(cap)) fail("capability " + cap + " missing");
const byTopic = (t) => [...state.channels.values()].find((c) => c.topic === t) ?? fail("no channel " + t);
for (const c of state.channels.values()) {
  if (c.topic === "bridge/live") { if (c.encoding !== "json") fail("bridge/live encoding " + c.encoding); continue; }
  if (c.encoding !== "cdr" || c.schemaEncoding !== "omgidl" || !c.schema.includes("module quad")) fail(`channel ${c.topic}: ${c.encoding}/${c.schemaEncoding}`);
}
ok(`${state.channels.size} channels advertised (CDR with omgidl schemas; bridge/live as JSON), capabilities ${state.info.capabilities.join(", ")}`);

// 2) true_state, decoded with its advertised schema
const trueState = byTopic("quad/plant/true_state");
const reader = new MessageReader(trueState.schemaName, parseIDL(trueState.schema));
const sub = client.subscribe(trueState.id);
await sleep(2000);
const samples = state.messages.get(sub) ?? [];
if (samples.length < 20) fail(`only ${samples.length} true_state samples in 2 s`);
const rate = samples.length / 2;
if (rate > cap * 1.25 + 2) fail(`true_state at ${rate}/s, over the ${cap} Hz cap`);
const decoded = samples.map((m) => reader.readMessage(m.data));
for (const s of decoded) {
  for (const v of [...s.position, ...s.velocity, ...s.attitude, ...s.rotor_speed]) if (!Number.isFinite(v)) fail("a non-finite true_state value");
}
const last = decoded[decoded.length - 1];
if (Math.abs(last.position[2] - hoverZ) > 0.1) fail(`z = ${last.position[2]} m, not at the hover height ${hoverZ}`);
const times = decoded.map((s) => s.hdr.sim_time);
if (!(times[times.length - 1] > times[0])) fail("sim time does not advance");
ok(`true_state: ${samples.length} samples in 2 s (${rate}/s, cap ${cap} Hz), decoded: z = ${last.position[2].toFixed(3)} m, sim time ${times[0].toFixed(2)} -> ${times[times.length - 1].toFixed(2)} s`);

// 3) the page's channel
const liveSub = client.subscribe(byTopic("bridge/live").id);
await within(3000, "bridge/live", () => (state.messages.get(liveSub) ?? []).length >= 3);
const live = JSON.parse(new TextDecoder().decode(state.messages.get(liveSub).at(-1).data));
if (!(live.sim_time > 0) || live.position.length !== 3 || !live.laws.attitude) fail("bridge/live: " + JSON.stringify(live).slice(0, 300));
ok(`bridge/live: sim time ${live.sim_time.toFixed(2)} s, attitude law ${live.laws.attitude.law}, ${live.components.length} components' health`);

// 4) a gain read and set (through the controller's answer)
client.getParameters([], "all");
await within(3000, "parameterValues", () => state.params.find((p) => p.id === "all"));
const all = state.params.find((p) => p.id === "all").parameters;
const tau1 = all.find((p) => p.name === "gains.attitude.tau1") ?? fail("no gains.attitude.tau1 parameter");
client.setParameters([{ name: "gains.attitude.tau1", value: tau1.value * 0.9 }], "set1");
const set = await within(5000, "setParameters answer", () => state.params.find((p) => p.id === "set1"));
if (Math.abs(set.parameters[0].value - tau1.value * 0.9) > 1e-9) fail("set gain reads back " + set.parameters[0].value);
ok(`gains as parameters: ${all.length} of them; gains.attitude.tau1 ${tau1.value} -> ${set.parameters[0].value} (confirmed by the controller)`);
const before = state.statuses.length;
client.setParameters([{ name: "gains.attitude.gamma", value: 7 }], "set2");  // out of (1, 2): the controller refuses it
await within(5000, "rejected gain", () => state.statuses.slice(before).find((s) => s.level === 2 && /rejected/.test(s.message)));
client.getParameters(["gains.attitude.gamma"], "gamma");
const gamma = await within(3000, "gamma", () => state.params.find((p) => p.id === "gamma"));
if (gamma.parameters[0].value === 7) fail("a rejected gain was recorded as set");
ok(`an out-of-range gain is rejected by the controller (error status), the parameter stays ${gamma.parameters[0].value}`);

// 5) a law swap by client publishing, seen on quad/control/status
const status = byTopic("quad/control/status");
const statusReader = new MessageReader(status.schemaName, parseIDL(status.schema));
const statusSub = client.subscribe(status.id);
const select = client.advertise({ topic: "quad/control/select", encoding: "json", schemaName: "quad::ControlSelect" });
const mark = state.statuses.length;
client.sendMessage(select, new TextEncoder().encode(JSON.stringify({ target: "attitude", law: "ntsmc" })));
await within(5000, "the swap's confirmation", () => state.statuses.slice(mark).find((s) => s.level === 0 && /accepted/.test(s.message)));
await within(3000, "control/status showing ntsmc", () => (state.messages.get(statusSub) ?? []).map((m) => statusReader.readMessage(m.data))
  .find((s) => s.controller === "attitude" && s.active_law === "ntsmc"));
ok("law swap by a client-published quad/control/select: accepted, quad/control/status shows attitude on ntsmc");
client.sendMessage(select, new TextEncoder().encode(JSON.stringify({ target: "attitude", law: "stntsmc" })));

// 6) bad input on a second connection: an error status each, no crash, the first client unaffected
const raw = new WebSocket(url, ["foxglove.websocket.v1"]);
const rawStatus = [];
raw.on("message", (data, binary) => { if (!binary) { const m = JSON.parse(data.toString()); if (m.op === "status") rawStatus.push(m); } });
await new Promise((r, j) => { raw.on("open", r); raw.on("error", j); });
const bad = [
  ["{not json", /malformed/],
  [JSON.stringify({ op: "fly" }), /unknown op/],
  [JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 9999 }] }), /no channel 9999/],
  [JSON.stringify({ op: "subscribe", subscriptions: [{ id: "one" }] }), /malformed/],
  ["x".repeat(100 * 1024), /ignored/],
  [Buffer.from([0x09, 0, 0, 0, 0]), /opcode/],
  [Buffer.from([0x01, 42, 0, 0, 0, 0x7b, 0x7d]), /did not advertise/],
];
for (const [msg, expect] of bad) {
  const n = rawStatus.length;
  raw.send(msg, { binary: typeof msg !== "string" });
  const s = await within(3000, "status for " + expect, () => rawStatus[n]);
  if (s.level !== 2 || !expect.test(s.message)) fail(`bad input ${expect}: got ${JSON.stringify(s)}`);
}
if (raw.readyState !== WebSocket.OPEN) fail("the bad client's connection was closed");
const n0 = (state.messages.get(sub) ?? []).length;
await sleep(500);
if ((state.messages.get(sub) ?? []).length - n0 < 5) fail("the first client's stream stopped after another client's bad input");
ok(`bad input (${bad.length} kinds): an error status each, the connection kept, the other client's stream unaffected`);
raw.close();

// 7) subprotocols: the SDK's name too; none at all is refused
const sdk = connect("foxglove.sdk.v1");
await within(5000, "serverInfo over foxglove.sdk.v1", () => sdk.state.info);
sdk.client.close();
const refused = await new Promise((resolve) => {
  const w = new WebSocket(url, ["chat"]);
  w.on("unexpected-response", (req, res) => resolve(res.statusCode));
  w.on("open", () => resolve("open"));
  w.on("error", () => {});
});
if (refused !== 400) fail("an unknown subprotocol was answered " + refused);
ok("subprotocols foxglove.websocket.v1 and foxglove.sdk.v1 accepted, another one refused (400)");
client.close();
process.exit(0);
