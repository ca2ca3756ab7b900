// Screenshot of the operator view with headless Chromium over the DevTools
// protocol (a plain --screenshot fires before the page has its data, and
// --virtual-time-budget never ends while the SSE stream is open).
//
//   node --experimental-websocket crates/web/tools/screenshot.mjs URL OUT.png [WAIT_MS] [WIDTHxHEIGHT]
//
// Needs Debian's `chromium` and Node >= 20.10.
import { spawn } from "node:child_process";
import { writeFileSync, mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const [url, out, waitArg, sizeArg] = process.argv.slice(2);
if (!url || !out) {
  console.error("usage: screenshot.mjs URL OUT.png [WAIT_MS] [WIDTHxHEIGHT]");
  process.exit(2);
}
const wait = Number(waitArg ?? 5000);
const [width, height] = (sizeArg ?? "1400x1000").split("x").map(Number);
const port = 9200 + Math.floor(Math.random() * 700);
const profile = mkdtempSync(join(tmpdir(), "gp-chromium-"));
const browser = spawn("chromium", [
  "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
  `--remote-debugging-port=${port}`, `--user-data-dir=${profile}`,
  `--window-size=${width},${height}`, "about:blank",
], { stdio: "ignore" });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const fail = (m) => { console.error(m); browser.kill(); process.exit(1); };

let target;
for (let i = 0; i < 100 && !target; i++) {
  await sleep(200);
  try {
    const list = await (await fetch(`http://127.0.0.1:${port}/json`)).json();
    target = list.find((t) => t.type === "page");
  } catch (_) { /* not up yet */ }
}
if (!target) fail("chromium did not start");
const ws = new WebSocket(target.webSocketDebuggerUrl);
await new Promise((r, j) => { ws.onopen = r; ws.onerror = j; });
let id = 0;
const pending = new Map();
ws.onmessage = (m) => {
  const msg = JSON.parse(m.data);
  if (msg.id && pending.has(msg.id)) { pending.get(msg.id)(msg); pending.delete(msg.id); }
};
const call = (method, params = {}) => new Promise((r) => {
  const n = ++id;
  pending.set(n, r);
  ws.send(JSON.stringify({ id: n, method, params }));
});
await call("Emulation.setDeviceMetricsOverride", { width, height, deviceScaleFactor: 1, mobile: false });
await call("Page.enable");
await call("Page.navigate", { url });
await sleep(wait);
const shot = await call("Page.captureScreenshot", { format: "png" });
if (!shot.result) fail("screenshot failed: " + JSON.stringify(shot.error));
writeFileSync(out, Buffer.from(shot.result.data, "base64"));
console.log(`wrote ${out} (${width}x${height}) after ${wait} ms`);
ws.close();
browser.kill();
process.exit(0);
