// Keeps the training view open in headless chromium for a while (a connected browser for the
// web_load benchmark). Usage: node browser_client.mjs <url> <seconds> [<from> <to>]
// With <from> and <to> (Unix times [s]) it measures the page's renders in that window and
// closes at <to>; otherwise over the <seconds> after the page streams.
// AF_BROWSER_XRAY=1 holds the fluoroscopy pedal (pulsed fluoroscopy at the page's default
// 15 p/s) and injects contrast every 5 s while it measures, so that the bolus keeps flowing.
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const [url, seconds = '10', from, to] = process.argv.slice(2);
const sleepUntil = (unixSeconds) => new Promise((r) => setTimeout(r, Math.max(0, unixSeconds * 1000 - Date.now())));
const { chromium } = createRequire(path.join(process.env.AF_WEB_NODE_MODULES ?? '.', 'noop.js'))('playwright-core');
const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'af-bench-chromium-'));
const context = await chromium.launchPersistentContext(dir, {
  executablePath: process.env.AF_CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  viewport: { width: 1600, height: 900 },
  args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
    '--disable-sync', '--no-first-run', '--disable-quic', '--use-gl=swiftshader', '--enable-unsafe-swiftshader'],
});
const page = context.pages()[0] ?? (await context.newPage());
await page.goto(url);
await page.waitForFunction(() => window.__af && window.__af.stateFrames > 0, null, { timeout: 20000 }).catch(() => {});
const read = () => page.evaluate(() => ({ frames: window.__af?.stateFrames ?? 0, renders: window.__af?.renders ?? 0,
  fps: window.__af?.renderFps ?? 0, timing: window.__af?.timing ?? {}, now: performance.now() })).catch(() => null);
const xray = process.env.AF_BROWSER_XRAY === '1';
let injector = null;
if (xray) {
  await page.locator('body').click({ position: { x: 5, y: 880 } }).catch(() => {});
  await page.keyboard.down('f');
  await page.keyboard.press('i');
  injector = setInterval(() => page.keyboard.press('i').catch(() => {}), 5000);
}
if (from !== undefined) await sleepUntil(Number(from));
const a = await read();
if (to !== undefined) await sleepUntil(Number(to));
else await new Promise((r) => setTimeout(r, Number(seconds) * 1000));
const b = await read();
if (injector) clearInterval(injector);
if (xray && b) {
  const x = await page.evaluate(() => window.__af?.xray).catch(() => null);
  if (x) console.log(`browser_client: X-ray ${x.beamOn ? 'on' : 'off'}, ${x.images} images, ${x.metrics.fluoro_pulses} pulses, ${x.metrics.contrast_injections} injections`);
}
const frames = b?.frames ?? 0;
console.log(`browser_client: ${frames} state frames received`);
if (a && b) {
  // what the page did while it was connected: renders per second against the asked rate, and
  // its worst render times [ms]
  const s = (b.now - a.now) / 1000;
  console.log(`browser_client: ${((b.renders - a.renders) / s).toFixed(1)} renders/s (fps=${b.fps}), ` +
    `${((b.frames - a.frames) / s).toFixed(1)} state frames/s, worst ms ${JSON.stringify(b.timing)}`);
}
await context.close();
fs.rmSync(dir, { recursive: true, force: true });
