// The operator's page in Debian's chromium (headless, playwright-core) against `vcm drive --ocu`
// and `vcm vehicle`. Usage: node page_test.mjs URL auto|teleop OUT.json [SCREENSHOT.png]
//   auto:   the video and its frame age; waypoints clicked on the map sent as an AUTO mission,
//           driven to its end; a heading pointed on the map (tele-guidance); ESTOP by the space
//           bar, latched, its reason on the page, then cleared
//   teleop: TELEOP, forward on a gamepad (the Gamepad API stubbed: no real pad here), then full
//           forward with the arrow key, then the page closed while driving
// Writes what it saw, with the module's clock (state.t) at each action, for the C++ test to hold
// against log.csv and vehicle.csv. Exit 0 when it could do every step, 1 otherwise.
import fs from "node:fs";
import { chromium } from "playwright-core";

const [url, phase, outPath, shot] = process.argv.slice(2);
const out = { phase, steps: [], errors: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu"],
});
const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
// A stand-in for the browser's Gamepad API: window.__pad is the one pad (null: none).
await page.addInitScript(() => {
  window.__pad = null;
  navigator.getGamepads = () => [window.__pad];
});
page.on("console", (m) => {
  if (m.type() === "error") out.errors.push(`console: ${m.text()}`);
});
page.on("pageerror", (e) => out.errors.push(`page error: ${e.message}`));

const stats = () => page.evaluate(() => window.vcm.stats);
const state = async () => (await stats()).lastState ?? {};
async function waitFor(what, pred, timeoutMs) {
  const t0 = Date.now();
  for (;;) {
    const s = await stats();
    if (pred(s)) return s;
    if (Date.now() - t0 > timeoutMs) throw new Error(`timed out waiting for ${what}`);
    await sleep(50);
  }
}
async function step(name, extra = {}) {
  const s = await state();
  out.steps.push({ name, t: s.t ?? null, mode: s.mode ?? null, ...extra });
}

try {
  await page.goto(url);
  await waitFor("the link", (s) => s.connected && s.states > 0, 10000);
  await waitFor("a valid estimate", (s) => s.lastState?.est_valid === true, 15000);
  // The health row, once the vehicle's temperatures have come (1 Hz).
  await waitFor("the temperatures", (s) => s.lastState?.health?.temps_c?.coolant != null, 5000);
  await sleep(200);
  await step("connected", {
    health_text: await page.textContent("#st-health"),
    temps_text: await page.textContent("#st-temps"),
  });

  if (phase === "auto") {
    // The video: 4 s of frames, their age from capture to display.
    const f0 = (await stats()).frames;
    const t0 = Date.now();
    await sleep(4000);
    const s = await stats();
    out.video_fps = (s.frames - f0) / ((Date.now() - t0) / 1000);
    const ages = s.frameAges.slice(5).sort((a, b) => a - b);
    out.frame_age_ms_p50 = ages[Math.floor(0.5 * (ages.length - 1))] ?? null;
    out.frame_age_ms_p95 = ages[Math.floor(0.95 * (ages.length - 1))] ?? null;
    out.frame_age_count = ages.length;

    // Waypoints clicked on the map, ahead of the vehicle.
    const st = await state();
    const c = Math.cos(st.yaw), sn = Math.sin(st.yaw);
    const wps = [[25, 4], [50, -3]].map(([a, b]) => [st.x + a * c - b * sn, st.y + a * sn + b * c]);
    out.waypoints = wps;
    await page.selectOption("#behavior", "waypoints");
    await page.fill("#speed", "5");
    const box = await page.locator("#map").boundingBox();
    for (const [x, y] of wps) {
      const p = await page.evaluate(([x, y]) => window.vcm.worldToCanvas(x, y), [x, y]);
      await page.mouse.click(box.x + p.px, box.y + p.py);
      await sleep(150);
    }
    await page.click("#send-mission");
    await step("mission sent");
    await waitFor("AUTO", (s) => s.lastState?.mode === "AUTO", 5000);
    await step("auto");
    let vmax = 0;
    const tEnd = Date.now() + 45000;
    for (;;) {
      const s2 = await state();
      vmax = Math.max(vmax, Math.abs(s2.speed_mps ?? 0));
      if (s2.mission_state === "done" && Math.abs(s2.speed_mps) < 0.2) break;
      if (Date.now() > tEnd) throw new Error(`mission not done: ${s2.mission_state}, ${s2.reason}`);
      await sleep(100);
    }
    out.auto_speed_max_mps = vmax;
    await step("mission done");
    if (shot) await page.screenshot({ path: shot });

    // Tele-guidance: a heading pointed on the map, 90 degrees to the left of the vehicle.
    const g = await state();
    const want = g.yaw + Math.PI / 2;
    const target = [g.x + 30 * Math.cos(want), g.y + 30 * Math.sin(want)];
    await page.selectOption("#behavior", "teleguide");
    await page.fill("#speed", "3");
    const p = await page.evaluate(([x, y]) => window.vcm.worldToCanvas(x, y), target);
    await page.mouse.click(box.x + p.px, box.y + p.py);
    await step("heading pointed");
    await sleep(12000);
    const g2 = await state();
    const err = Math.atan2(Math.sin(g2.yaw - want), Math.cos(g2.yaw - want));
    out.teleguide_heading_error_deg = (err * 180) / Math.PI;
    out.teleguide_behavior = g2.behavior;
    out.teleguide_speed_mps = g2.speed_mps;
    await page.click("#stop-here");
    await waitFor("standing", (s) => Math.abs(s.lastState?.speed_mps ?? 9) < 0.2, 15000);
    await step("stopped here");

    // ESTOP from the keyboard, latched until cleared.
    await page.locator("body").click({ position: { x: 5, y: 5 } });
    await page.keyboard.press(" ");
    await step("estop pressed");
    await waitFor("ESTOP", (s) => s.lastState?.mode === "ESTOP", 2000);
    await step("estop");
    await sleep(2000);
    const s3 = await state();
    out.estop_latched_after_2s = s3.mode === "ESTOP" && s3.brake_l === 1 && s3.brake_r === 1 &&
                                 s3.throttle === 0;
    out.reason_on_page = await page.locator("#reason").innerText();
    await page.click("#btn-auto");  // refused while latched
    await sleep(500);
    out.auto_refused_while_estop = (await state()).mode === "ESTOP";
    await page.click("#clear-estop");
    await waitFor("MANUAL after clearing", (s) => s.lastState?.mode === "MANUAL", 3000);
    await step("estop cleared");
    out.statuses = (await stats()).statuses.map((x) => x.message).slice(-20);
  } else if (phase === "teleop") {
    await page.click("#btn-teleop");
    await waitFor("TELEOP", (s) => s.lastState?.mode === "TELEOP", 5000);
    await step("teleop");
    // The gamepad: left stick full forward for 3 s.
    await page.evaluate(() => {
      const buttons = Array.from({ length: 16 }, () => ({ pressed: false, value: 0 }));
      window.__pad = { id: "stub pad", index: 0, connected: true, axes: [0, -1, 0, 0], buttons };
    });
    await sleep(3000);
    const gp = await state();
    out.gamepad_speed_mps = gp.speed_mps;
    out.gamepad_drive_shown = await page.locator("#drive-val").innerText();
    await page.evaluate(() => { window.__pad = null; });
    await step("gamepad released");
    await page.locator("#map").hover();
    await page.keyboard.down("ArrowUp");
    let vmax = 0;
    const tEnd = Date.now() + Number(process.env.TELEOP_S ?? 25) * 1000;
    while (Date.now() < tEnd) {
      vmax = Math.max(vmax, Math.abs((await state()).speed_mps ?? 0));
      await sleep(100);
    }
    out.teleop_speed_max_mps = vmax;
    const s4 = await state();
    if (s4.mode !== "TELEOP") throw new Error(`left TELEOP while driving: ${s4.reason}`);
    await step("closing the page", { speed_mps: s4.speed_mps });
    await page.close();
    out.closed_unix_ms = Date.now();
  }
} catch (e) {
  out.errors.push(String(e?.message ?? e));
}
await browser.close();
fs.writeFileSync(outPath, JSON.stringify(out, null, 1));
process.exit(out.errors.filter((e) => !e.startsWith("console")).length === 0 ? 0 : 1);
