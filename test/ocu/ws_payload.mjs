// The payloads through `vcm drive --ocu` (Foxglove WebSocket protocol, the `ws` package): bad
// payload commands refused with their reason and changing nothing, a pan-tilt command that moves
// the vehicle's simulated head until its reported angles reach the command, the scenario's
// over-current fault seen on /vcm/payload and /vcm/log, "on" refused while it is latched, and
// every payload command refused in ESTOP.
// Usage: node ws_payload.mjs URL OUT.json. Exit 0 when every expectation held, 1 otherwise.
import fs from "node:fs";
import WebSocket from "ws";

const [url, outPath] = process.argv.slice(2);
const out = { checks: [], errors: [], logs: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const c = { ws: new WebSocket(url, ["foxglove.websocket.v1"]), status: [], subs: {}, payload: null,
            payloads: 0, state: null };
c.ws.binaryType = "nodebuffer";
const opened = new Promise((res, rej) => {
  c.ws.on("open", res);
  c.ws.on("error", rej);
});
// Before the open resolves: the server's advertise may come in the same read.
c.ws.on("message", (data, isBinary) => {
  if (!isBinary) {
    const m = JSON.parse(data.toString());
    if (m.op === "status") c.status.push(m);
    if (m.op === "advertise") {
      const subs = m.channels.map((ch, i) => {
        c.subs[i] = ch.topic;
        return { id: i, channelId: ch.id };
      });
      c.ws.send(JSON.stringify({ op: "subscribe", subscriptions: subs }));
    }
    return;
  }
  if (data[0] !== 1) return;
  const topic = c.subs[data.readUInt32LE(1)];
  const msg = JSON.parse(data.subarray(13).toString());
  if (topic === "/vcm/payload") {
    c.payload = msg;
    c.payloads++;
  }
  if (topic === "/vcm/state") c.state = msg;
  if (topic === "/vcm/log") out.logs.push({ level: msg.level, message: msg.message });
});
await opened;
function publish(channel, payload) {
  const body = Buffer.from(typeof payload === "string" ? payload : JSON.stringify(payload));
  const h = Buffer.alloc(5);
  h[0] = 1;
  h.writeUInt32LE(channel, 1);
  c.ws.send(Buffer.concat([h, body]));
}
const load = (name) => (c.payload?.loads ?? []).find((l) => l.name === name);
async function waitFor(what, pred, ms) {
  const t0 = Date.now();
  while (Date.now() - t0 < ms) {
    if (pred()) return Date.now() - t0;
    await sleep(20);
  }
  out.errors.push(`timed out waiting for ${what}`);
  return null;
}
// Sends, then expects a status of `level` whose message holds `want`.
async function expectStatus(what, payload, level, want) {
  const n = c.status.length;
  publish(3, payload);
  const t0 = Date.now();
  while (Date.now() - t0 < 2000) {
    const got = c.status.slice(n).find((s) => s.level === level);
    if (got) {
      const ok = got.message.includes(want);
      out.checks.push({ what, ok, message: got.message });
      if (!ok) out.errors.push(`${what}: status '${got.message}' does not say '${want}'`);
      return;
    }
    await sleep(20);
  }
  out.checks.push({ what, ok: false });
  out.errors.push(`${what}: no status of level ${level}`);
}

try {
  await waitFor("the payloads with their names", () => load("mast_light") && load("winch"), 8000);
  out.first = c.payload;
  c.ws.send(JSON.stringify({ op: "advertise", channels: [
    { id: 2, topic: "/vcm/command", encoding: "json" },
    { id: 3, topic: "/vcm/payload_command", encoding: "json" }] }));
  await sleep(200);
  // Refused, each with its reason; the head stays where it is.
  await expectStatus("pan beyond the travel", { pan_deg: 200, tilt_deg: 0, rate_dps: 30 }, 2,
                     "payload command refused: pan 200.0 deg outside [-170.0, 170.0] deg");
  await expectStatus("tilt beyond the travel", { pan_deg: 0, tilt_deg: -45, rate_dps: 30 }, 2,
                     "tilt -45.0 deg outside [-30.0, 60.0] deg");
  await expectStatus("rate too high", { pan_deg: 0, tilt_deg: 0, rate_dps: 90 }, 2,
                     "rate 90.0 deg/s outside (0.0, 60.0] deg/s");
  await expectStatus("pan not a number", { pan_deg: "left", tilt_deg: 0, rate_dps: 30 }, 2,
                     "'pan_deg' must be a finite number");
  await expectStatus("a field missing", { pan_deg: 10, tilt_deg: 0 }, 2,
                     "exactly pan_deg, tilt_deg, rate_dps");
  await expectStatus("unknown load", { load: "periscope", on: true }, 2,
                     "no load named 'periscope'");
  await expectStatus("on not a boolean", { load: "winch", on: "yes" }, 2,
                     "'on' must be true or false");
  await expectStatus("unknown command", { raise: "mast" }, 2, "expected {\"pan_deg\"");
  await expectStatus("not JSON", "{pan_deg", 2, "malformed JSON");
  await sleep(300);
  out.after_bad = { cmd_pan_deg: c.payload.cmd_pan_deg, pan_deg: c.payload.pan_deg,
                    winch_on: load("winch").on };
  // The head: 30 deg left, 10 up at 40 deg/s.
  await expectStatus("pan-tilt command", { pan_deg: 30, tilt_deg: 10, rate_dps: 40 }, 0,
                     "payload: pan-tilt to 30.0 / 10.0 deg at 40.0 deg/s");
  const t0 = Date.now();
  await waitFor("the head moving", () => c.payload.moving && c.payload.pan_deg > 1, 2000);
  out.moving_seen = c.payload;
  out.reach_ms = await waitFor("the head at the command",
    () => Math.abs(c.payload.pan_deg - 30) < 0.1 && Math.abs(c.payload.tilt_deg - 10) < 0.1 &&
          !c.payload.moving, 6000);
  out.reach_ms = out.reach_ms === null ? null : Date.now() - t0;
  out.reached = c.payload;
  // A second client may watch, not work the payloads.
  {
    const b = new WebSocket(url, ["foxglove.websocket.v1"]);
    const bs = [];
    b.on("message", (data, isBinary) => {
      if (!isBinary) {
        const m = JSON.parse(data.toString());
        if (m.op === "status") bs.push(m);
      }
    });
    await new Promise((res, rej) => {
      b.on("open", res);
      b.on("error", rej);
    });
    b.send(JSON.stringify({ op: "advertise", channels: [
      { id: 3, topic: "/vcm/payload_command", encoding: "json" }] }));
    await sleep(200);
    const body = Buffer.from(JSON.stringify({ pan_deg: -90, tilt_deg: 0, rate_dps: 60 }));
    const h = Buffer.alloc(5);
    h[0] = 1;
    h.writeUInt32LE(3, 1);
    b.send(Buffer.concat([h, body]));
    const t1 = Date.now();
    while (Date.now() - t1 < 2000 && !bs.some((x) => x.level === 2)) await sleep(20);
    const got = bs.find((x) => x.level === 2);
    const ok = !!got && got.message.includes("payload command refused: another operator holds control");
    out.checks.push({ what: "a second client", ok, message: got?.message });
    if (!ok) out.errors.push(`a second client: ${got?.message ?? "no error status"}`);
    b.close();
    await sleep(300);
    out.after_second = { cmd_pan_deg: c.payload.cmd_pan_deg };
  }
  await expectStatus("winch on", { load: "winch", on: true }, 0, "payload: winch on");
  await waitFor("the winch on", () => load("winch").on && load("winch").current_a > 5, 2000);
  out.winch = load("winch");
  // The scenario's over-current on the mast light.
  await waitFor("the mast light's fault", () => load("mast_light").fault, 20000);
  out.fault = load("mast_light");
  await waitFor("the fault on the log",
                () => out.logs.some((l) => l.message.includes("mast_light: over-current")), 2000);
  await expectStatus("on while latched", { load: "mast_light", on: true }, 2,
                     "mast_light: over-current fault latched (reset it or switch it off)");
  // ESTOP: every payload command refused.
  publish(2, { estop: true });
  await waitFor("ESTOP", () => c.state?.mode === "ESTOP", 3000);
  await expectStatus("pan-tilt in ESTOP", { pan_deg: 0, tilt_deg: 0, rate_dps: 30 }, 2,
                     "payload command refused: ESTOP latched");
  await expectStatus("reset in ESTOP", { reset_fault: "mast_light" }, 2,
                     "payload command refused: ESTOP latched");
  await sleep(500);
  out.last = c.payload;
  out.payload_messages = c.payloads;
} catch (e) {
  out.errors.push(String(e && e.stack ? e.stack : e));
}
c.ws.close();
fs.writeFileSync(outPath, JSON.stringify(out, null, 1));
process.exit(out.errors.length === 0 ? 0 : 1);
