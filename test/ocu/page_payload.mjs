// The payload panel of the operator's page in Debian's chromium (headless, playwright-core)
// against `vcm drive --ocu` and `vcm vehicle` (with its video): the panel lists the head and the
// loads; its buttons pan the head 30 degrees left, and the video shows it (the tree ahead of the
// start moves right in the image, found by its pixels); the scenario's over-current fault shows
// on the load's row. Usage: node page_payload.mjs URL OUT.json [SCREENSHOT.png]
// Exit 0 when it could do every step, 1 otherwise; OUT.json has what it measured.
import fs from "node:fs";
import { chromium } from "playwright-core";

const [url, outPath, shot] = process.argv.slice(2);
const out = { errors: [] };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: ["--no-sandbox", "--disable-gpu"],
});
const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
page.on("console", (m) => {
  if (m.type() === "error") out.errors.push(`console: ${m.text()}`);
});
page.on("pageerror", (e) => out.errors.push(`page error: ${e.message}`));
const stats = () => page.evaluate(() => window.vcm.stats);
async function waitFor(what, pred, timeoutMs) {
  const t0 = Date.now();
  for (;;) {
    const s = await stats();
    if (pred(s)) return s;
    if (Date.now() - t0 > timeoutMs) throw new Error(`timed out waiting for ${what}`);
    await sleep(50);
  }
}
// The mean column of the pixels darker than the sky in the rows just above the horizon
// (horizon_row 0.3125 of the height) of the image the page shows; null when there are none.
const treeColumnNow = () => page.evaluate(async () => {
  const img = document.getElementById("video");
  try {
    await img.decode();  // the frame now in src (a newer one may replace it: then retried)
  } catch (e) {
    return { retry: true };
  }
  const w = img.naturalWidth, h = img.naturalHeight;
  if (!w || !h) return { retry: true };
  const c = document.createElement("canvas");
  c.width = w;
  c.height = h;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const cy = Math.round(0.3125 * h);
  const d = g.getImageData(0, cy - 20, w, 18).data;
  let sum = 0, n = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i] < 170) {
      sum += (i / 4) % w;
      n++;
    }
  }
  return n > 50 ? { column: sum / n, width: w, pixels: n } : null;
});
async function treeColumn() {
  for (let i = 0; i < 40; i++) {
    const m = await treeColumnNow();
    if (!m || !m.retry) return m;
    await sleep(25);
  }
  throw new Error("no decoded video frame to measure");
}

try {
  await page.goto(url);
  await waitFor("the link", (s) => s.connected && s.states > 0, 10000);
  await waitFor("the payloads", (s) => (s.lastPayload?.loads ?? []).length === 2, 8000);
  await waitFor("video", (s) => s.frames > 3, 10000);
  out.panel_visible = await page.isVisible("#payload");
  out.load_rows = await page.$$eval("#pl-loads li", (l) => l.map((x) => x.dataset.load));
  out.before = await treeColumn();
  await page.fill("#pl-rate", "60");
  await page.click("#pl-left");
  await sleep(100);
  await page.click("#pl-left");
  const s = await waitFor("the head at 30 deg",
    (x) => Math.abs(x.lastPayload.pan_deg - 30) < 0.1 && !x.lastPayload.moving, 6000);
  out.head = s.lastPayload;
  const f0 = (await stats()).frames;
  await waitFor("new frames", (x) => x.frames >= f0 + 4, 3000);
  out.after = await treeColumn();
  out.head_text = await page.textContent("#pl-head");
  await page.waitForFunction(() => {
    const li = document.querySelector('#pl-loads li[data-load="mast_light"]');
    return li && li.querySelector(".pl-fault").textContent.includes("OVER-CURRENT");
  }, null, { timeout: 20000 });
  out.fault_text = await page.textContent('#pl-loads li[data-load="mast_light"] .pl-fault');
  out.reset_visible = await page.isVisible('#pl-loads li[data-load="mast_light"] .pl-reset');
  out.switch_on = await page.isChecked('#pl-loads li[data-load="mast_light"] .pl-switch');
  if (shot) await page.screenshot({ path: shot });
} catch (e) {
  out.errors.push(String(e && e.stack ? e.stack : e));
}
await browser.close();
fs.writeFileSync(outPath, JSON.stringify(out, null, 1));
process.exit(out.errors.length === 0 ? 0 : 1);
