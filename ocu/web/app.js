// vcm operator station: Foxglove WebSocket (v1) client, map, video, controls, tele-operation.
"use strict";

(() => {
  // ---------- helpers ----------
  const $ = (id) => document.getElementById(id);
  const isNum = (v) => typeof v === "number" && Number.isFinite(v);
  const num = (v, d = 0) => (isNum(v) ? v : d);
  const str = (v, d = "") => (typeof v === "string" ? v : d);
  const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
  const fix = (v, n) => (isNum(v) ? v.toFixed(n) : "—");
  const round = (v, n) => Math.round(v * 10 ** n) / 10 ** n;
  const DEG = 180 / Math.PI;

  function pushCapped(arr, item, cap) {
    arr.push(item);
    if (arr.length > cap) arr.splice(0, arr.length - cap);
  }

  function b64ToBytes(s) {
    const bin = atob(s);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }

  // [[x, y], ...] with finite numbers only, at most cap points.
  function points(v, cap = 5000) {
    if (!Array.isArray(v)) return [];
    const out = [];
    for (const p of v) {
      if (out.length >= cap) break;
      if (Array.isArray(p) && isNum(p[0]) && isNum(p[1])) out.push([p[0], p[1]]);
    }
    return out;
  }

  function setText(id, text, cls) {
    const el = $(id);
    if (!el) return;
    if (el.textContent !== text) el.textContent = text;
    if (cls !== undefined && el.className !== cls) el.className = cls;
  }

  const clock = (ms) => new Date(ms).toTimeString().slice(0, 8);

  // ---------- constants ----------
  const SERVER_TOPICS = ["/vcm/state", "/vcm/map", "/vcm/camera", "/vcm/path", "/vcm/log", "/vcm/payload"];
  const CLIENT_CHANNELS = [
    { id: 1, topic: "/vcm/teleop", encoding: "json", schemaName: "vcm.Teleop" },
    { id: 2, topic: "/vcm/command", encoding: "json", schemaName: "vcm.Command" },
    { id: 3, topic: "/vcm/payload_command", encoding: "json", schemaName: "vcm.PayloadCommand" },
  ];
  const CLIENT_ID = { "/vcm/teleop": 1, "/vcm/command": 2, "/vcm/payload_command": 3 };
  const TICK_MS = 50;
  const AUTO_LIMIT_MPS = 5.56;
  const MODES = ["MANUAL", "TELEOP", "AUTO", "HOLD", "ESTOP"];
  const MAX_EVENTS = 30;
  const MODE_COLOURS = { MANUAL: "#8b9099", TELEOP: "#2f7cf6", AUTO: "#1fae4b", HOLD: "#f0a500", ESTOP: "#e0201b" };

  // ---------- test hooks and shared stats ----------
  const stats = {
    connected: false,
    frames: 0,
    frameAges: [],
    states: 0,
    lastState: null,
    statuses: [],
    clientId: null,
    operator: false,
    mapMessages: 0,
    pathMessages: 0,
    payloadMessages: 0,
    lastPayload: null,
  };

  // ---------- events list ----------
  const events = []; // newest first: {text, cls, source, at (shown time), seen (arrival), count}
  let eventsDirty = false;

  function addEvent(text, cls = "ev-event", source = "page", atMs = Date.now()) {
    text = String(text).slice(0, 300);
    const now = Date.now();
    // The same event from another source (state vs log): keep one, the more severe colour.
    for (let i = 0; i < Math.min(events.length, 6); i++) {
      const e = events[i];
      if (e.text === text && e.source !== source && now - e.seen < 3000) {
        if (severity(cls) > severity(e.cls)) e.cls = cls;
        eventsDirty = true;
        return;
      }
    }
    const top = events[0];
    if (top && top.text === text && top.source === source) {
      top.count++;
      top.at = atMs;
      top.seen = now;
    } else {
      events.unshift({ text, cls, source, at: atMs, seen: now, count: 1 });
      if (events.length > MAX_EVENTS) events.length = MAX_EVENTS;
    }
    eventsDirty = true;
  }

  const severity = (cls) => (cls.includes("error") ? 3 : cls.includes("warn") ? 2 : 1);

  function renderEvents() {
    if (!eventsDirty) return;
    eventsDirty = false;
    const ul = $("events");
    const frag = document.createDocumentFragment();
    for (const e of events) {
      const li = document.createElement("li");
      li.className = e.cls;
      const t = document.createElement("span");
      t.className = "t";
      t.textContent = clock(e.at);
      li.appendChild(t);
      li.appendChild(document.createTextNode(e.text + (e.count > 1 ? `  ×${e.count}` : "")));
      frag.appendChild(li);
    }
    ul.replaceChildren(frag);
  }

  // ---------- protocol client ----------
  const link = {
    ws: null,
    open: false,
    advertised: false,
    channels: new Map(), // server channel id -> {topic}
    subs: new Map(), // subscription id -> {topic, channelId}
    subscribedChannels: new Set(),
    nextSubId: 1,
    connectErrorShown: false,
    wasConnected: false,
  };
  const encoder = new TextEncoder();
  const decoder = new TextDecoder();

  function connect() {
    let ws;
    try {
      ws = new WebSocket("ws://" + location.host + "/", ["foxglove.websocket.v1"]);
    } catch (e) {
      if (!link.connectErrorShown) addEvent(`cannot open the link: ${e.message}`, "ev-warn");
      link.connectErrorShown = true;
      setTimeout(connect, 1000);
      return;
    }
    ws.binaryType = "arraybuffer";
    link.ws = ws;
    ws.onopen = () => {
      link.open = true;
      stats.connected = true;
      link.connectErrorShown = false;
    };
    ws.onmessage = (ev) => {
      try {
        if (typeof ev.data === "string") onText(ev.data);
        else onBinary(ev.data);
      } catch (e) {
        addEvent(`bad message: ${e.message}`, "ev-warn");
      }
    };
    ws.onerror = () => {}; // a close follows
    ws.onclose = () => {
      if (link.ws !== ws) return;
      if (link.wasConnected) addEvent("link down", "ev-error");
      link.wasConnected = false;
      link.ws = null;
      link.open = false;
      link.advertised = false;
      link.channels.clear();
      link.subs.clear();
      link.subscribedChannels.clear();
      stats.connected = false;
      stats.operator = false;
      stats.clientId = null;
      setTimeout(connect, 1000);
    };
  }

  function sendText(obj) {
    if (!link.ws || link.ws.readyState !== WebSocket.OPEN) return false;
    link.ws.send(JSON.stringify(obj));
    return true;
  }

  function onText(text) {
    const msg = JSON.parse(text);
    if (!msg || typeof msg !== "object") throw new Error("not an object");
    switch (msg.op) {
      case "serverInfo": {
        const id = msg.metadata && typeof msg.metadata === "object" ? msg.metadata.client_id : undefined;
        if (id !== undefined && id !== null) stats.clientId = String(id);
        link.advertised = sendText({ op: "advertise", channels: CLIENT_CHANNELS });
        link.wasConnected = true;
        addEvent(`connected to ${str(msg.name, "server")}` +
          (stats.clientId ? ` as client ${stats.clientId}` : ""), "ev-info");
        break;
      }
      case "advertise":
        for (const ch of Array.isArray(msg.channels) ? msg.channels : []) {
          if (ch && isNum(ch.id) && typeof ch.topic === "string") link.channels.set(ch.id, { topic: ch.topic });
        }
        subscribeAll();
        break;
      case "unadvertise":
        for (const id of Array.isArray(msg.channelIds) ? msg.channelIds : []) {
          link.channels.delete(id);
          link.subscribedChannels.delete(id);
          for (const [subId, sub] of link.subs) if (sub.channelId === id) link.subs.delete(subId);
        }
        break;
      case "status": {
        const level = num(msg.level, 0);
        const message = str(msg.message, "(status without a message)");
        pushCapped(stats.statuses, { level, message }, 2000);
        addEvent(message, level >= 2 ? "ev-status ev-error" : level === 1 ? "ev-status ev-warn" : "ev-status", "status");
        break;
      }
      default:
        break; // other ops are not used here
    }
  }

  function subscribeAll() {
    const subscriptions = [];
    for (const [channelId, ch] of link.channels) {
      if (!SERVER_TOPICS.includes(ch.topic) || link.subscribedChannels.has(channelId)) continue;
      const id = link.nextSubId++;
      link.subs.set(id, { topic: ch.topic, channelId });
      link.subscribedChannels.add(channelId);
      subscriptions.push({ id, channelId });
    }
    if (subscriptions.length) sendText({ op: "subscribe", subscriptions });
  }

  function onBinary(buf) {
    if (!(buf instanceof ArrayBuffer) || buf.byteLength < 13) throw new Error("short binary frame");
    const dv = new DataView(buf);
    if (dv.getUint8(0) !== 0x01) return; // only message data is used
    const sub = link.subs.get(dv.getUint32(1, true));
    if (!sub) return;
    let msg;
    try {
      msg = JSON.parse(decoder.decode(new Uint8Array(buf, 13)));
      if (!msg || typeof msg !== "object") throw new Error("not an object");
    } catch (e) {
      addEvent(`bad ${sub.topic} message: ${e.message}`, "ev-warn");
      return;
    }
    try {
      if (sub.topic === "/vcm/state") onState(msg);
      else if (sub.topic === "/vcm/map") onMap(msg);
      else if (sub.topic === "/vcm/camera") onCamera(msg);
      else if (sub.topic === "/vcm/path") onPath(msg);
      else if (sub.topic === "/vcm/log") onLog(msg);
      else if (sub.topic === "/vcm/payload") onPayload(msg);
    } catch (e) {
      addEvent(`bad ${sub.topic} message: ${e.message}`, "ev-warn");
    }
  }

  // Publishes a JSON message on a client channel; false when it could not be sent.
  function publish(topic, obj) {
    const id = CLIENT_ID[topic];
    const ws = link.ws;
    if (!id || !ws || ws.readyState !== WebSocket.OPEN || !link.advertised) return false;
    if (id === 1 && ws.bufferedAmount > 256 * 1024) return false; // never queue stale teleop
    let body;
    try {
      body = encoder.encode(JSON.stringify(obj));
    } catch (e) {
      return false;
    }
    const buf = new Uint8Array(5 + body.length);
    buf[0] = 0x01;
    new DataView(buf.buffer).setUint32(1, id, true);
    buf.set(body, 5);
    ws.send(buf);
    return true;
  }

  // ---------- control ownership ----------
  let intent = false; // this page has commanded, so it keeps the teleop stream going

  const operatorId = () => num(stats.lastState && stats.lastState.operator, 0);
  const isMe = (op) => op !== 0 && stats.clientId !== null && String(op) === stats.clientId;
  const otherOperator = () => operatorId() !== 0 && stats.clientId !== null && !isMe(operatorId());

  function command(obj, label) {
    const ok = publish("/vcm/command", obj);
    if (!ok) {
      addEvent(`${label || JSON.stringify(obj)} not sent: link down`, obj && obj.estop ? "ev-error" : "ev-warn");
      return false;
    }
    if (obj && obj.release) intent = false;
    else if (!(obj && obj.estop && otherOperator())) intent = true;
    return true;
  }

  // ---------- state ----------
  let lastStateAt = 0;

  function onState(s) {
    stats.states++;
    stats.lastState = s;
    lastStateAt = performance.now();
    stats.operator = isMe(operatorId());
    const ev = str(s.event);
    if (ev) addEvent(ev, "ev-event", "state");
    if (view.follow && isNum(s.x) && isNum(s.y)) {
      view.cx = s.x;
      view.cy = s.y;
    }
    renderHeader(s);
    renderState(s);
    requestDraw();
  }

  function renderHeader(s) {
    const mode = str(s.mode, "?");
    const known = MODES.includes(mode);
    setText("mode", mode, "mode mode-" + (known ? mode.toLowerCase() : "none") +
      (mode === "HOLD" || mode === "ESTOP" ? " alert" : ""));
    const stopped = mode === "HOLD" || mode === "ESTOP";
    const reason = str(s.reason) || (stopped ? "(no reason given)" : "");
    const r = $("reason");
    r.hidden = !reason;
    setText("reason", reason, "reason" + (stopped ? " reason-stop reason-" + mode.toLowerCase() : ""));
    const op = operatorId();
    if (isMe(op)) setText("operator", "you are the operator", "operator me");
    else if (op !== 0) setText("operator", `operator: client ${op}`, "operator other");
    else setText("operator", "operator: nobody", "operator");
    for (const b of document.querySelectorAll("[data-mode]")) b.classList.toggle("active", b.dataset.mode === mode);
    $("clear-estop").classList.toggle("attention", s.estop_latched === true);
  }

  function renderState(s) {
    const v = num(s.speed_mps, NaN);
    const lim = num(s.speed_limit_mps, 0);
    const kmh = isNum(v) ? (v * 3.6).toFixed(1) : "—";
    setText("speed-kmh", `${kmh} / ${lim > 0 ? (lim * 3.6).toFixed(0) : "—"} km/h`);
    const frac = lim > 0 && isNum(v) ? Math.abs(v) / lim : 0;
    const bar = $("speed-bar");
    bar.style.width = (clamp(frac, 0, 1) * 100).toFixed(1) + "%";
    bar.className = "fill" + (frac > 1 ? " over" : frac > 0.9 ? " near" : "");

    const dbw = str(s.dbw_state, "—");
    setText("st-dbw", dbw, "v " + (dbw === "enabled" ? "ok" : dbw === "fault" || dbw === "override" ? "bad" : "dim"));
    const gfix = str(s.gnss_fix, "—");
    const gage = num(s.gnss_age_s, NaN);
    setText("st-gnss", `${gfix} · ${fix(gage, 1)} s`,
      "v " + (gfix === "none" || !(gage < 1) ? "bad" : gfix.startsWith("rtk") || gfix === "dgps" ? "ok" : ""));
    setText("st-est", s.est_valid === false ? "LOST" : s.est_valid === true ? "valid" : "—",
      "v " + (s.est_valid === false ? "bad" : "ok"));
    setText("st-pose", `${fix(s.x, 1)}, ${fix(s.y, 1)} · ${isNum(s.yaw) ? (s.yaw * DEG).toFixed(0) : "—"}°`);
    setText("st-slip", `${fix(s.slip_l, 2)} / ${fix(s.slip_r, 2)}`);
    setText("st-yawrate", `${isNum(s.yaw_rate) ? (s.yaw_rate * DEG).toFixed(1) : "—"} °/s`);
    const gear = s.gear === undefined || s.gear === null ? "—" : String(s.gear);
    setText("st-cmd", `throttle ${fix(s.throttle, 2)} · brakes ${fix(s.brake_l, 2)} / ${fix(s.brake_r, 2)} · gear ${gear}` +
      (s.estop_latched === true ? " · ESTOP latched" : ""));
    setText("st-mission", `${str(s.behavior) || "no mission"} · ${str(s.mission_state) || "—"}`);
    setText("st-teleop", `${fix(s.teleop_age_s, 2)} s`);
    const h = s.health && typeof s.health === "object" ? s.health : {};
    const hs = str(h.state, "—");
    const factors = hs === "ok" ? "" :
      ` · speed x${fix(h.speed_factor, 2)} · throttle x${fix(h.throttle_ceiling, 2)}`;
    setText("st-health", `${hs}${factors}${str(h.reason) ? " · " + str(h.reason) : ""}`,
      "v " + (hs === "ok" ? "ok" : hs === "stop" ? "bad" : hs === "—" ? "dim" : "warn"));
    const tc = h.temps_c && typeof h.temps_c === "object" ? h.temps_c : {};
    const TEMP_NAMES = [["coolant", "coolant"], ["transmission_oil", "trans"], ["brake_l", "brake L"],
      ["brake_r", "brake R"], ["electronics", "elec"], ["computer", "cpu"]];
    setText("st-temps", TEMP_NAMES.filter(([k]) => isNum(tc[k]))
      .map(([k, label]) => `${label} ${tc[k].toFixed(0)}`).join(" · ") || "—");

    const l = s.link && typeof s.link === "object" ? s.link : {};
    const stateAge = isNum(s.stamp_ms) ? Math.max(0, Date.now() - s.stamp_ms) : NaN;
    setText("st-link", `rtt ${fix(l.rtt_ms, 0)} ms · heard ${fix(l.heard_age_s, 2)} s · state age ${fix(stateAge, 0)} ms`);
    $("st-sim-row").hidden = l.simulated !== true;
    if (l.simulated === true) {
      const onoff = (b) => (b === true ? "on" : b === false ? "OFF" : "—");
      setText("st-sim", `${fix(l.distance_m, 0)} m · loss ${isNum(l.loss) ? (l.loss * 100).toFixed(1) : "—"} % · ` +
        `+${fix(l.latency_ms, 0)} ms · video ${onoff(l.video)} · data ${onoff(l.data)}`,
        "v " + (l.data === false ? "bad" : l.video === false ? "warn" : ""));
    }
  }

  // Link state, stale state and stale video: refreshed on a timer.
  function renderLink() {
    const staleState = !stats.connected || performance.now() - lastStateAt > 1000;
    document.body.classList.toggle("stale", staleState && !!stats.lastState); // shown values may be old
    if (!stats.connected) {
      setText("link", "link down", "link link-down");
      setText("operator", "operator: unknown", "operator");
    } else if (staleState) setText("link", "link up · no state", "link link-stale");
    else {
      const l = stats.lastState && stats.lastState.link;
      setText("link", `link up · rtt ${fix(l && l.rtt_ms, 0)} ms`, "link link-up");
    }
    const since = video.lastShownAt ? (performance.now() - video.lastShownAt) / 1000 : Infinity;
    const stale = since > 1.5;
    const overlay = $("video-overlay");
    overlay.hidden = !stale;
    if (stale) overlay.textContent = isFinite(since) ? `no video for ${since.toFixed(0)} s` : "no video";
    const age = video.lastAgeMs;
    const ageText = isNum(age) ? `${age.toFixed(0)} ms` + (stale ? " (stale)" : "") : "—";
    setText("st-video", ageText, "v " + (stale ? "bad" : age > 500 ? "warn" : ""));
    setText("video-age-tag", isNum(age) && !stale ? `${age.toFixed(0)} ms` : "");
  }

  function onLog(m) {
    const level = num(m.level, 2);
    const ts = m.timestamp && typeof m.timestamp === "object" ? m.timestamp : null;
    const at = ts && isNum(ts.sec) ? ts.sec * 1000 + num(ts.nsec) / 1e6 : Date.now();
    addEvent(str(m.message, "(empty log message)"), level >= 4 ? "ev-log ev-error" : level === 3 ? "ev-log ev-warn" : "ev-log", "log", at);
  }

  // ---------- map view ----------
  const canvas = $("map");
  const ctx = canvas.getContext("2d");
  const view = { cx: 0, cy: 0, ppm: 4, follow: true, w: 300, h: 300, dpr: 1, centred: false };
  const grid = { img: null, ox: 0, oy: 0, yaw: 0, cw: 1, ch: 1 };
  const paths = { planned: [], mission: [], trail: [] };
  const edit = { pending: [], guide: null }; // guide: {heading_deg, length_m}
  let drawQueued = false;

  function worldToCanvas(x, y) {
    return { px: view.w / 2 + (x - view.cx) * view.ppm, py: view.h / 2 - (y - view.cy) * view.ppm };
  }
  function canvasToWorld(px, py) {
    return { x: view.cx + (px - view.w / 2) / view.ppm, y: view.cy - (py - view.h / 2) / view.ppm };
  }

  function requestDraw() {
    if (drawQueued) return;
    drawQueued = true;
    requestAnimationFrame(() => {
      drawQueued = false;
      try {
        drawMap();
      } catch (e) {
        addEvent(`map drawing failed: ${e.message}`, "ev-warn");
      }
    });
  }

  function resizeCanvas() {
    const r = canvas.getBoundingClientRect();
    view.dpr = window.devicePixelRatio || 1;
    view.w = Math.max(1, r.width);
    view.h = Math.max(1, r.height);
    canvas.width = Math.round(view.w * view.dpr);
    canvas.height = Math.round(view.h * view.dpr);
    requestDraw();
  }

  // Occupancy colour: free dark .. occupied white, unknown mid grey.
  const LUT = new Uint8Array(256 * 3);
  for (let v = 0; v < 256; v++) {
    const f = v === 255 ? -1 : Math.min(v, 100) / 100;
    const c = f < 0 ? [92, 96, 104] : [24 + f * 231, 27 + f * 228, 32 + f * 223];
    LUT.set(c.map(Math.round), v * 3);
  }

  function onMap(g) {
    stats.mapMessages++;
    const cols = num(g.column_count, 0);
    const cell = g.cell_size && typeof g.cell_size === "object" ? g.cell_size : {};
    const cw = num(cell.x, 0), ch = num(cell.y, 0);
    if (!(cols >= 1 && Number.isInteger(cols)) || !(cw > 0) || !(ch > 0) || typeof g.data !== "string") {
      throw new Error("grid without column_count, cell_size or data");
    }
    const bytes = b64ToBytes(g.data);
    const cellStride = Math.max(1, num(g.cell_stride, 1));
    const rowStride = Math.max(1, num(g.row_stride, cols * cellStride));
    const fields = Array.isArray(g.fields) ? g.fields : [];
    const field = fields.find((f) => f && f.name === "occupancy") || fields[0];
    const off = field ? num(field.offset, 0) : 0;
    const rows = Math.floor(bytes.length / rowStride);
    if (rows < 1 || off + (cols - 1) * cellStride >= rowStride || cols * rows > 16e6) {
      throw new Error("grid size does not match its data");
    }
    let img = grid.img;
    if (!img || img.width !== cols || img.height !== rows) {
      img = document.createElement("canvas");
      img.width = cols;
      img.height = rows;
    }
    const ictx = img.getContext("2d");
    const data = ictx.createImageData(cols, rows);
    const px = data.data;
    for (let r = 0; r < rows; r++) {
      for (let c = 0; c < cols; c++) {
        const v = bytes[r * rowStride + c * cellStride + off];
        const i = (r * cols + c) * 4;
        px[i] = LUT[v * 3];
        px[i + 1] = LUT[v * 3 + 1];
        px[i + 2] = LUT[v * 3 + 2];
        px[i + 3] = 255;
      }
    }
    ictx.putImageData(data, 0, 0);
    const pose = g.pose && typeof g.pose === "object" ? g.pose : {};
    const pos = pose.position && typeof pose.position === "object" ? pose.position : {};
    const q = pose.orientation && typeof pose.orientation === "object" ? pose.orientation : {};
    const qx = num(q.x), qy = num(q.y), qz = num(q.z), qw = num(q.w, 1);
    Object.assign(grid, {
      img, cw, ch,
      ox: num(pos.x), oy: num(pos.y),
      yaw: Math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)),
    });
    if (!view.centred && !stats.lastState) {
      view.cx = grid.ox + (cols * cw) / 2;
      view.cy = grid.oy + (rows * ch) / 2;
    }
    view.centred = true;
    requestDraw();
  }

  function onPath(m) {
    stats.pathMessages++;
    paths.planned = points(m.planned);
    paths.mission = points(m.mission, 1000);
    paths.trail = points(m.trail, 2000);
    requestDraw();
  }

  function polyline(pts, color, width, dash) {
    if (pts.length < 2) return;
    ctx.beginPath();
    pts.forEach((p, i) => {
      const c = worldToCanvas(p[0], p[1]);
      if (i === 0) ctx.moveTo(c.px, c.py);
      else ctx.lineTo(c.px, c.py);
    });
    ctx.setLineDash(dash || []);
    ctx.lineJoin = "round";
    ctx.strokeStyle = "rgba(0,0,0,0.7)"; // dark underlay keeps lines visible on white cells
    ctx.lineWidth = width + 3;
    ctx.stroke();
    ctx.strokeStyle = color;
    ctx.lineWidth = width;
    ctx.stroke();
    ctx.setLineDash([]);
  }

  function markers(pts, color, radius) {
    ctx.font = "bold 12px sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    pts.forEach((p, i) => {
      const c = worldToCanvas(p[0], p[1]);
      ctx.beginPath();
      ctx.arc(c.px, c.py, radius, 0, 2 * Math.PI);
      ctx.fillStyle = color;
      ctx.fill();
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#000";
      ctx.stroke();
      ctx.fillStyle = "#000";
      ctx.fillText(String(i + 1), c.px, c.py + 0.5);
    });
  }

  function arrow(x, y, headingDeg, length, color) {
    const a = headingDeg / DEG;
    const p0 = worldToCanvas(x, y);
    const p1 = worldToCanvas(x + length * Math.cos(a), y + length * Math.sin(a));
    ctx.strokeStyle = color;
    ctx.fillStyle = color;
    ctx.lineWidth = 4;
    ctx.beginPath();
    ctx.moveTo(p0.px, p0.py);
    ctx.lineTo(p1.px, p1.py);
    ctx.stroke();
    const ang = Math.atan2(p1.py - p0.py, p1.px - p0.px);
    ctx.beginPath();
    ctx.moveTo(p1.px, p1.py);
    ctx.lineTo(p1.px - 16 * Math.cos(ang - 0.4), p1.py - 16 * Math.sin(ang - 0.4));
    ctx.lineTo(p1.px - 16 * Math.cos(ang + 0.4), p1.py - 16 * Math.sin(ang + 0.4));
    ctx.closePath();
    ctx.fill();
  }

  function drawVehicle(s) {
    const c = worldToCanvas(s.x, s.y);
    const len = Math.max(7.0 * view.ppm, 18), wid = Math.max(3.4 * view.ppm, 9);
    ctx.save();
    ctx.translate(c.px, c.py);
    ctx.rotate(-num(s.yaw)); // canvas y points down: CCW in the world is negative here
    ctx.fillStyle = MODE_COLOURS[s.mode] || "#888";
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 2;
    ctx.fillRect(-len / 2, -wid / 2, len, wid);
    ctx.strokeRect(-len / 2, -wid / 2, len, wid);
    ctx.beginPath(); // nose
    ctx.moveTo(len / 2 + Math.max(wid * 0.6, 8), 0);
    ctx.lineTo(len / 2, -wid / 2);
    ctx.lineTo(len / 2, wid / 2);
    ctx.closePath();
    ctx.fillStyle = "#fff";
    ctx.fill();
    ctx.restore();
  }

  function drawScaleBar() {
    const len = 10 * view.ppm;
    const x0 = 16, y0 = view.h - 18;
    ctx.fillStyle = "rgba(0,0,0,0.6)";
    ctx.fillRect(x0 - 8, y0 - 22, len + 60, 34);
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.moveTo(x0, y0 - 6); ctx.lineTo(x0, y0); ctx.lineTo(x0 + len, y0); ctx.lineTo(x0 + len, y0 - 6);
    ctx.stroke();
    ctx.fillStyle = "#fff";
    ctx.font = "bold 13px sans-serif";
    ctx.textAlign = "left";
    ctx.textBaseline = "alphabetic";
    ctx.fillText("10 m", x0 + len + 8, y0);
  }

  function drawMap() {
    ctx.setTransform(view.dpr, 0, 0, view.dpr, 0, 0);
    ctx.fillStyle = "#050607";
    ctx.fillRect(0, 0, view.w, view.h);
    if (grid.img) {
      const o = worldToCanvas(grid.ox, grid.oy);
      ctx.save();
      ctx.translate(o.px, o.py);
      ctx.rotate(-grid.yaw);
      ctx.scale(view.ppm * grid.cw, -view.ppm * grid.ch); // row 0 at the bottom
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(grid.img, 0, 0);
      ctx.restore();
    }
    polyline(paths.trail, "#8c9bb0", 2);
    polyline(paths.mission, "#46d369", 2, [8, 6]);
    polyline(paths.planned, "#27c8ff", 3);
    markers(paths.mission, "#46d369", 8);
    polyline(edit.pending, "#ff4fd8", 2, [4, 4]);
    markers(edit.pending, "#ff4fd8", 10);
    const s = stats.lastState;
    const hasPose = s && isNum(s.x) && isNum(s.y);
    if (hasPose && edit.guide && $("behavior").value === "teleguide") {
      arrow(s.x, s.y, edit.guide.heading_deg, edit.guide.length_m, "#ffb020");
    }
    if (hasPose) drawVehicle(s);
    drawScaleBar();
  }

  function zoom(factor, px = view.w / 2, py = view.h / 2) {
    const before = canvasToWorld(px, py);
    view.ppm = clamp(view.ppm * factor, 0.2, 60);
    if (!view.follow) {
      const after = canvasToWorld(px, py);
      view.cx += before.x - after.x;
      view.cy += before.y - after.y;
    }
    requestDraw();
  }

  function setupMapInput() {
    let drag = null;
    const local = (e) => {
      const r = canvas.getBoundingClientRect();
      return { px: e.clientX - r.left, py: e.clientY - r.top };
    };
    canvas.addEventListener("pointerdown", (e) => {
      if (e.button !== 0) return;
      const p = local(e);
      drag = { ...p, cx: view.cx, cy: view.cy, moved: false };
      try { canvas.setPointerCapture(e.pointerId); } catch (_) { /* not capturable */ }
    });
    canvas.addEventListener("pointermove", (e) => {
      const p = local(e);
      const w = canvasToWorld(p.px, p.py);
      setText("map-coords", `${w.x.toFixed(1)}, ${w.y.toFixed(1)} m`);
      if (!drag) return;
      const dx = p.px - drag.px, dy = p.py - drag.py;
      if (Math.hypot(dx, dy) > 6) drag.moved = true;
      if (drag.moved && !view.follow) {
        view.cx = drag.cx - dx / view.ppm;
        view.cy = drag.cy + dy / view.ppm;
        requestDraw();
      }
    });
    canvas.addEventListener("pointerup", (e) => {
      if (!drag) return;
      const wasClick = !drag.moved;
      drag = null;
      if (wasClick) {
        const p = local(e);
        onMapClick(canvasToWorld(p.px, p.py));
      }
    });
    canvas.addEventListener("pointercancel", () => { drag = null; });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      const p = local(e);
      zoom(e.deltaY < 0 ? 1.2 : 1 / 1.2, p.px, p.py);
    }, { passive: false });
    $("zoom-in").addEventListener("click", () => zoom(1.4));
    $("zoom-out").addEventListener("click", () => zoom(1 / 1.4));
    $("follow").addEventListener("change", (e) => {
      view.follow = e.target.checked;
      const s = stats.lastState;
      if (view.follow && s && isNum(s.x) && isNum(s.y)) {
        view.cx = s.x;
        view.cy = s.y;
      }
      requestDraw();
    });
    new ResizeObserver(resizeCanvas).observe(canvas);
    resizeCanvas();
  }

  // ---------- mission editor ----------
  function readSpeed() {
    const el = $("speed");
    let v = parseFloat(el.value);
    if (!isNum(v) || v <= 0) {
      addEvent("speed must be a positive number (m/s)", "ev-warn");
      return null;
    }
    if (v > AUTO_LIMIT_MPS) {
      v = AUTO_LIMIT_MPS;
      el.value = String(v);
      addEvent(`speed capped at the AUTO limit, ${AUTO_LIMIT_MPS} m/s`, "ev-warn");
    }
    return v;
  }

  function readTolerance() {
    const v = parseFloat($("tolerance").value);
    if (!isNum(v) || v <= 0) {
      addEvent("goal tolerance must be a positive number (m)", "ev-warn");
      return null;
    }
    return v;
  }

  const vehiclePose = () => {
    const s = stats.lastState;
    return s && isNum(s.x) && isNum(s.y) ? s : null;
  };

  function startAutoIfNeeded() {
    const mode = stats.lastState && stats.lastState.mode;
    if (mode !== "AUTO") command({ mode: "AUTO" });
  }

  function onMapClick(w) {
    if ($("behavior").value === "teleguide") {
      pointHeading(w);
      return;
    }
    if (edit.pending.length >= 200) {
      addEvent("at most 200 waypoints", "ev-warn");
      return;
    }
    edit.pending.push([round(w.x, 2), round(w.y, 2)]);
    updateMissionHint();
    requestDraw();
  }

  function pointHeading(w) {
    const s = vehiclePose();
    if (!s) {
      addEvent("no vehicle position yet: cannot point a heading", "ev-warn");
      return;
    }
    const dx = w.x - s.x, dy = w.y - s.y;
    if (Math.hypot(dx, dy) < 1) return;
    const S = readSpeed();
    if (S === null) return;
    const heading = round(Math.atan2(dy, dx) * DEG, 1);
    const ok = command({ mission: { behavior: "teleguide", hints: [[0, heading, S]], speed_mps: S } }, "teleguide");
    if (!ok) return;
    startAutoIfNeeded();
    edit.guide = { heading_deg: heading, length_m: Math.hypot(dx, dy) };
    updateMissionHint();
    requestDraw();
  }

  function stopHere() {
    const s = vehiclePose();
    if (!s || !isNum(s.yaw)) {
      addEvent("no vehicle heading yet", "ev-warn");
      return;
    }
    const S = readSpeed();
    if (S === null) return;
    const heading = round(s.yaw * DEG, 1);
    if (command({ mission: { behavior: "teleguide", hints: [[0, heading, 0]], speed_mps: S } }, "stop here")) {
      edit.guide = null;
      requestDraw();
    }
  }

  function sendMission() {
    const behavior = $("behavior").value;
    if (behavior === "teleguide") {
      addEvent("teleguide: click the map to point a heading", "ev-warn");
      return;
    }
    const need = behavior === "path" ? 2 : 1;
    if (edit.pending.length < need) {
      addEvent(`${behavior}: click the map to add ${need === 2 ? "at least 2 waypoints" : "a waypoint"}`, "ev-warn");
      return;
    }
    const S = readSpeed(), G = readTolerance();
    if (S === null || G === null) return;
    const mission = { behavior, waypoints: edit.pending.map((p) => [p[0], p[1]]), speed_mps: S, goal_tolerance_m: G };
    if (!command({ mission }, "mission")) return;
    addEvent(`mission sent: ${behavior}, ${mission.waypoints.length} waypoint(s), ${S} m/s`, "ev-info");
    if ($("start-auto").checked) startAutoIfNeeded();
    edit.pending = [];
    updateMissionHint();
    requestDraw();
  }

  function updateMissionHint() {
    const tg = $("behavior").value === "teleguide";
    $("stop-here").hidden = !tg;
    $("send-mission").disabled = tg;
    setText("mission-hint", tg
      ? (edit.guide ? `heading ${edit.guide.heading_deg.toFixed(0)}°` : "click the map to point a heading")
      : `${edit.pending.length} pending waypoint(s): click the map to add`);
  }

  function setupMission() {
    $("behavior").addEventListener("change", () => { updateMissionHint(); requestDraw(); });
    $("send-mission").addEventListener("click", sendMission);
    $("clear-mission").addEventListener("click", () => {
      edit.pending = [];
      edit.guide = null;
      updateMissionHint();
      requestDraw();
    });
    $("stop-here").addEventListener("click", stopHere);
    updateMissionHint();
  }

  // ---------- video ----------
  const video = { pending: null, shownUrl: null, lastAgeMs: NaN, lastShownAt: 0, errors: 0 };

  function onCamera(m) {
    if (typeof m.data !== "string") throw new Error("image without data");
    const ts = m.timestamp && typeof m.timestamp === "object" ? m.timestamp : {};
    const captureMs = isNum(ts.sec) ? ts.sec * 1000 + num(ts.nsec) / 1e6 : NaN;
    const format = str(m.format, "jpeg").toLowerCase();
    const type = format === "jpeg" || format === "jpg" ? "image/jpeg" : "image/" + format;
    const url = URL.createObjectURL(new Blob([b64ToBytes(m.data)], { type }));
    const prev = video.pending; // a frame not yet decoded is superseded
    video.pending = { url, captureMs };
    $("video").src = url;
    if (prev) URL.revokeObjectURL(prev.url);
  }

  function setupVideo() {
    const img = $("video");
    img.addEventListener("load", () => {
      const p = video.pending;
      if (!p || img.src !== p.url) return;
      video.pending = null;
      if (video.shownUrl) URL.revokeObjectURL(video.shownUrl);
      video.shownUrl = p.url;
      video.lastShownAt = performance.now();
      stats.frames++;
      if (isNum(p.captureMs)) {
        const age = Date.now() - p.captureMs;
        video.lastAgeMs = age;
        pushCapped(stats.frameAges, age, 2000);
      }
    });
    img.addEventListener("error", () => {
      const p = video.pending;
      if (!p || img.src !== p.url) return;
      video.pending = null;
      URL.revokeObjectURL(p.url);
      if (video.errors++ % 50 === 0) addEvent("a camera frame could not be decoded", "ev-warn");
    });
  }

  // ---------- controls ----------
  function estop() {
    command({ estop: true }, "ESTOP");
    tele.estopAt = performance.now(); // zeros until the new mode is known
    const b = $("estop");
    b.classList.add("pressed");
    setTimeout(() => b.classList.remove("pressed"), 300);
  }

  // Space is typed only in text fields; arrows and letters also edit number fields.
  const isTextInput = (el) => !!el && (el.tagName === "TEXTAREA" || el.isContentEditable ||
    (el.tagName === "INPUT" && ["text", "search", "password", "email", "url", "tel"].includes(el.type)));
  const isEditable = (el) => isTextInput(el) || (!!el && el.tagName === "INPUT" && el.type === "number");

  const DRIVE_KEYS = {
    ArrowUp: "up", KeyW: "up", ArrowDown: "down", KeyS: "down",
    ArrowLeft: "left", KeyA: "left", ArrowRight: "right", KeyD: "right",
  };

  function setupControls() {
    $("estop").addEventListener("click", estop);
    for (const b of document.querySelectorAll("[data-mode]")) {
      b.addEventListener("click", () => command({ mode: b.dataset.mode }, b.dataset.mode));
    }
    $("clear-estop").addEventListener("click", () => command({ clear_estop: true }, "clear ESTOP"));
    $("release").addEventListener("click", () => {
      if (command({ release: true }, "release")) addEvent("control released", "ev-info");
    });
    const scale = $("key-scale");
    scale.addEventListener("input", () => setText("key-scale-val", num(parseFloat(scale.value), 1).toFixed(2)));

    window.addEventListener("keydown", (e) => {
      if (e.code === "Space" || e.key === " ") {
        if (isTextInput(e.target)) return;
        e.preventDefault();
        if (!e.repeat) estop();
        return;
      }
      const k = DRIVE_KEYS[e.code];
      if (!k || isEditable(e.target) || e.ctrlKey || e.altKey || e.metaKey) return;
      e.preventDefault();
      tele.keys.add(k);
    });
    window.addEventListener("keyup", (e) => {
      const k = DRIVE_KEYS[e.code];
      if (k) tele.keys.delete(k);
      if (e.code === "Space" && !isTextInput(e.target)) e.preventDefault(); // no button click on release
    });
    window.addEventListener("blur", () => tele.keys.clear());
  }

  // ---------- teleop ----------
  const tele = { keys: new Set(), kd: 0, kt: 0, override: null, gpB: false, estopAt: -1e9 };
  const DEAD_ZONE = 0.08;

  // Towards the target by `up` per tick, back towards zero by `down`.
  function ramp(cur, target, up = 0.1, down = 0.25) {
    const towardZero = Math.abs(target) < Math.abs(cur) || Math.sign(target) * Math.sign(cur) < 0;
    const step = towardZero ? down : up;
    const next = Math.abs(target - cur) <= step ? target : cur + Math.sign(target - cur) * step;
    return round(next, 3);
  }

  function deadZone(v) {
    const a = Math.abs(v);
    return a < DEAD_ZONE ? 0 : Math.sign(v) * Math.min(1, (a - DEAD_ZONE) / (1 - DEAD_ZONE));
  }

  function readGamepad() {
    let pads = [];
    try {
      pads = navigator.getGamepads ? Array.from(navigator.getGamepads() || []) : [];
    } catch (_) {
      return null;
    }
    const p = pads.find((g) => g && g.connected);
    if (!p) {
      tele.gpB = false;
      return null;
    }
    const axes = p.axes || [];
    const ax = (i) => deadZone(clamp(num(axes[i], 0), -1, 1));
    const right = ax(2);
    const b = !!(p.buttons && p.buttons[1] && p.buttons[1].pressed);
    if (b && !tele.gpB) estop();
    tele.gpB = b;
    return { name: str(p.id, "gamepad").slice(0, 40), drive: -ax(1), turn: -(right !== 0 ? right : ax(0)) };
  }

  function shouldSendTeleop() {
    return link.open && link.advertised && intent && !otherOperator();
  }

  function teleopTick() {
    const teleMode = !!stats.lastState && stats.lastState.mode === "TELEOP" &&
      performance.now() - tele.estopAt > 500;
    const gp = readGamepad();
    const k = tele.keys;
    const keyDrive = (k.has("up") ? 1 : 0) - (k.has("down") ? 1 : 0);
    const keyTurn = (k.has("left") ? 1 : 0) - (k.has("right") ? 1 : 0);
    const scale = clamp(num(parseFloat($("key-scale").value), 1), 0.1, 1);
    tele.kd = teleMode ? ramp(tele.kd, keyDrive * scale) : 0;
    tele.kt = teleMode ? ramp(tele.kt, keyTurn) : 0;

    let drive = 0, turn = 0, source = "none";
    if (tele.override) {
      ({ drive, turn } = tele.override);
      source = "test override";
    } else if (k.size || tele.kd || tele.kt) {
      drive = tele.kd;
      turn = tele.kt;
      source = "keys";
    } else if (gp) {
      drive = gp.drive;
      turn = gp.turn;
      source = gp.name;
    }
    if (!teleMode) drive = turn = 0;
    drive = round(clamp(num(drive), -1, 1), 3);
    turn = round(clamp(num(turn), -1, 1), 3);

    const sending = shouldSendTeleop();
    if (sending) publish("/vcm/teleop", { drive, turn });

    setText("input-source", source);
    setText("drive-val", drive.toFixed(2));
    setText("turn-val", turn.toFixed(2));
    setBar("drive-bar", drive);
    setBar("turn-bar", -turn); // left is positive: drawn to the left
    setText("teleop-note", !sending ? (otherOperator() ? "another client holds control" : "not sending teleop")
      : teleMode ? "sending teleop, 20 Hz" : "not in TELEOP: sending zeros");
  }

  // A bar centred at zero: v in [-1, 1], positive to the right.
  function setBar(id, v) {
    const el = $(id);
    const w = Math.abs(v) * 50;
    el.style.left = (v >= 0 ? 50 : 50 - w) + "%";
    el.style.width = w + "%";
  }

  // ---------- payloads ----------
  // The head's angles and each load, from /vcm/payload; commands on /vcm/payload_command (the
  // vehicle checks the limits and the mode and answers with a status).
  let loadNames = "";

  function payloadCommand(obj, label) {
    if (!publish("/vcm/payload_command", obj)) {
      addEvent(`${label} not sent: link down`, "ev-warn");
      return false;
    }
    intent = true;
    return true;
  }

  function pointHead(pan, tilt) {
    const rate = clamp(num(Number($("pl-rate").value), 30), 1, 60);
    pan = clamp(Math.round(num(Number(pan))), -170, 170);
    tilt = clamp(Math.round(num(Number(tilt))), -30, 60);
    $("pl-pan").value = pan;
    $("pl-tilt").value = tilt;
    payloadCommand({ pan_deg: pan, tilt_deg: tilt, rate_dps: rate }, `pan-tilt ${pan} / ${tilt} deg`);
  }

  function onPayload(m) {
    stats.payloadMessages++;
    stats.lastPayload = m;
    const panel = $("payload");
    const loads = Array.isArray(m.loads) ? m.loads : [];
    panel.hidden = !m.pan_tilt && loads.length === 0;
    setText("pl-head", m.pan_tilt
      ? `${num(m.pan_deg).toFixed(1)}\u00b0 / ${num(m.tilt_deg).toFixed(1)}\u00b0` +
        (m.moving ? ` \u2192 ${num(m.cmd_pan_deg).toFixed(0)}\u00b0 / ${num(m.cmd_tilt_deg).toFixed(0)}\u00b0` : "")
      : "no head", m.pan_tilt ? "v" : "v warn");
    const names = loads.map((l) => String(l.name)).join(",");
    const list = $("pl-loads");
    if (names !== loadNames) {
      loadNames = names;
      list.textContent = "";
      for (const l of loads) {
        const li = document.createElement("li");
        li.dataset.load = l.name;
        const sw = document.createElement("label");
        sw.className = "toggle";
        const box = document.createElement("input");
        box.type = "checkbox";
        box.className = "pl-switch";
        box.addEventListener("change", () => {
          payloadCommand({ load: l.name, on: box.checked }, `${l.name} ${box.checked ? "on" : "off"}`);
        });
        sw.append(box, " " + l.name);
        const cur = document.createElement("span");
        cur.className = "pl-current num";
        const fault = document.createElement("span");
        fault.className = "pl-fault";
        const reset = document.createElement("button");
        reset.type = "button";
        reset.className = "pl-reset";
        reset.textContent = "Reset";
        reset.addEventListener("click", () => payloadCommand({ reset_fault: l.name }, `${l.name} reset`));
        li.append(sw, cur, fault, reset);
        list.append(li);
      }
    }
    for (const li of list.children) {
      const l = loads.find((x) => x.name === li.dataset.load);
      if (!l) continue;
      const box = li.querySelector(".pl-switch");
      if (document.activeElement !== box) box.checked = !!l.on;
      li.querySelector(".pl-current").textContent =
        `${num(l.current_a).toFixed(2)} A / ${num(l.limit_a).toFixed(1)} A`;
      const f = li.querySelector(".pl-fault");
      f.textContent = l.fault ? `OVER-CURRENT ${num(l.fault_current_a).toFixed(1)} A: off` : "";
      li.className = l.fault ? "pl-faulted" : l.on ? "pl-on" : "";
      li.querySelector(".pl-reset").hidden = !l.fault;
    }
  }

  function setupPayload() {
    $("pl-go").addEventListener("click", () => pointHead($("pl-pan").value, $("pl-tilt").value));
    $("pl-centre").addEventListener("click", () => pointHead(0, 0));
    const step = (dp, dt) => () =>
      pointHead(num(Number($("pl-pan").value)) + dp, num(Number($("pl-tilt").value)) + dt);
    $("pl-left").addEventListener("click", step(15, 0));  // pan positive to the left
    $("pl-right").addEventListener("click", step(-15, 0));
    $("pl-up").addEventListener("click", step(0, 10));
    $("pl-down").addEventListener("click", step(0, -10));
  }

  // ---------- start ----------
  window.vcm = {
    stats,
    worldToCanvas: (x, y) => worldToCanvas(num(x), num(y)),
    send(topic, obj) {
      if (topic === "/vcm/command") return command(obj) === true;
      const ok = publish(topic, obj);
      if (ok && topic === "/vcm/teleop") intent = true;
      return ok;
    },
    setTeleop(drive, turn) {
      tele.override = drive === null || drive === undefined ? null
        : { drive: clamp(num(drive), -1, 1), turn: clamp(num(turn), -1, 1) };
    },
  };

  setupMapInput();
  setupMission();
  setupVideo();
  setupControls();
  setupPayload();
  setInterval(() => {
    try {
      teleopTick();
    } catch (e) {
      addEvent(`teleop: ${e.message}`, "ev-warn");
    }
    renderEvents();
  }, TICK_MS);
  setInterval(renderLink, 250);
  renderLink();
  connect();
})();
