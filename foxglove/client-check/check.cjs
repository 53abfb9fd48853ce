// Connect to the INFANTE live view with Foxglove's npm client (@foxglove/ws-protocol), not this
// project's code: subscribe to every advertised channel, count the messages and the time
// broadcasts for WAIT_MS, print one JSON line. Usage: node check.cjs ws://127.0.0.1:PORT WAIT_MS
// The client is given the foxglove.sdk.v1 subprotocol: foxglove-sdk's server (like foxglove_bridge
// 3.x) refuses the client's default foxglove.websocket.v1 with HTTP 400.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, waitMs] = [process.argv[2], Number(process.argv[3] || 5000)];
const out = { subprotocol: null, serverInfo: null, channels: {}, received: {}, times: 0, lastTime: null };
const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const topicOf = new Map();
client.on("open", () => { out.subprotocol = ws.protocol; });
client.on("serverInfo", (info) => { out.serverInfo = info; });
client.on("advertise", (channels) => {
  for (const channel of channels) {
    out.channels[channel.topic] = { encoding: channel.encoding, schemaName: channel.schemaName,
                                    schemaEncoding: channel.schemaEncoding };
    topicOf.set(client.subscribe(channel.id), channel.topic);
  }
});
client.on("message", ({ subscriptionId }) => {
  const topic = topicOf.get(subscriptionId);
  out.received[topic] = (out.received[topic] || 0) + 1;
});
client.on("time", ({ timestamp }) => { out.times += 1; out.lastTime = timestamp.toString(); });
client.on("error", (error) => { console.error(`client error: ${error}`); process.exit(1); });
setTimeout(() => { console.log(JSON.stringify(out)); client.close(); process.exit(0); }, waitMs);
