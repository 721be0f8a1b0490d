// A client of the Foxglove WebSocket protocol that we did not write (@foxglove/ws-protocol)
// against `vcm drive --ocu`: it must list the channels and receive /vcm/state and /vcm/camera
// in their schemas. Usage: node foxglove_client.mjs ws://HOST:PORT [timeout_s]
// Prints one JSON line with what it saw; exit 0 when every check held, 1 otherwise.
import foxglove from "@foxglove/ws-protocol";
const { FoxgloveClient } = foxglove;
import WebSocket from "ws";

const url = process.argv[2];
const timeoutS = Number(process.argv[3] ?? 15);
const seen = { channels: [], states: 0, frames: 0, status: [], errors: [] };
const want = ["/vcm/state", "/vcm/map", "/vcm/camera", "/vcm/path", "/vcm/log", "/vcm/payload"];
const subs = new Map();

function check(cond, what) {
  if (!cond && !seen.errors.includes(what)) seen.errors.push(what);
}

function finish() {
  for (const t of want) check(seen.channels.includes(t), `channel ${t} not advertised`);
  check(seen.states >= 5, `only ${seen.states} /vcm/state messages`);
  check(seen.frames >= 2, `only ${seen.frames} /vcm/camera messages`);
  console.log(JSON.stringify(seen));
  process.exit(seen.errors.length === 0 ? 0 : 1);
}

const client = new FoxgloveClient({
  ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
});
client.on("error", (e) => {
  seen.errors.push(`socket error: ${e?.message ?? e}`);
  finish();
});
client.on("serverInfo", (info) => {
  seen.server = info.name;
  check(info.supportedEncodings?.includes("json"), "serverInfo does not list json");
});
client.on("status", (s) => seen.status.push(s.message));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    seen.channels.push(ch.topic);
    check(ch.encoding === "json", `${ch.topic}: encoding ${ch.encoding}`);
    if (ch.topic === "/vcm/state") {
      check(ch.schemaName === "vcm.State", `/vcm/state schema ${ch.schemaName}`);
      subs.set(client.subscribe(ch.id), "state");
    }
    if (ch.topic === "/vcm/camera") {
      check(ch.schemaName === "foxglove.CompressedImage", `/vcm/camera schema ${ch.schemaName}`);
      subs.set(client.subscribe(ch.id), "camera");
    }
    if (ch.topic === "/vcm/map") check(ch.schemaName === "foxglove.Grid", "/vcm/map schema");
    if (ch.topic === "/vcm/log") check(ch.schemaName === "foxglove.Log", "/vcm/log schema");
    check(typeof ch.schema === "string" && JSON.parse(ch.schema).type === "object",
          `${ch.topic}: schema is not a JSON schema`);
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const kind = subs.get(subscriptionId);
  const msg = JSON.parse(new TextDecoder().decode(data));
  if (kind === "state") {
    seen.states++;
    for (const k of ["t", "mode", "dbw_state", "x", "y", "yaw", "speed_mps", "yaw_rate",
                     "slip_l", "slip_r", "speed_limit_mps", "gnss_fix", "event"]) {
      check(k in msg, `/vcm/state lacks ${k}`);
    }
    check(["MANUAL", "TELEOP", "AUTO", "HOLD", "ESTOP"].includes(msg.mode),
          `/vcm/state mode ${msg.mode}`);
    seen.mode = msg.mode;
  } else if (kind === "camera") {
    seen.frames++;
    check(msg.format === "jpeg", `/vcm/camera format ${msg.format}`);
    check(Number.isInteger(msg.timestamp?.sec) && Number.isInteger(msg.timestamp?.nsec),
          "/vcm/camera timestamp not {sec, nsec}");
    const jpeg = Buffer.from(msg.data ?? "", "base64");
    check(jpeg.length > 1000 && jpeg[0] === 0xff && jpeg[1] === 0xd8,
          "/vcm/camera data is not a JPEG");
  }
  if (seen.states >= 20 && seen.frames >= 5) finish();
});
setTimeout(finish, timeoutS * 1000);
