// A client that subscribes to every channel of a quad-bridge and then reads
// nothing (its socket paused) until it is stopped (tests/bridge/bridge_test.sh).
//   node stall_client.mjs ws://127.0.0.1:PORT
import WebSocket from "ws";

const ws = new WebSocket(process.argv[2], ["foxglove.websocket.v1"]);
ws.on("message", (data, binary) => {
  if (binary) return;
  const m = JSON.parse(data.toString());
  if (m.op !== "advertise") return;
  ws.send(JSON.stringify({ op: "subscribe", subscriptions: m.channels.map((c, i) => ({ id: i + 1, channelId: c.id })) }));
  setTimeout(() => {
    ws._socket.pause();  // from now on the kernel's buffers fill and the bridge's writes stall
    console.log(`stalled with ${m.channels.length} subscriptions`);
  }, 200);
});
ws.on("error", (e) => { console.error("stall client: " + e.message); process.exit(1); });
process.on("SIGTERM", () => process.exit(0));
setInterval(() => {}, 1000);  // a paused socket alone does not keep Node running
