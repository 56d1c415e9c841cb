// End-to-end test of the training view with an instrument set (docs/training-view.md
// "Instrument sets"): `angioforce run --device virtual` with the catheter-over-wire scenario, in
// Debian's chromium (headless, playwright-core). The page lists both instruments; the up arrow
// moves the driven one only (the wire first), "1" switches to the catheter and the up arrow then
// moves it only, Tab switches back; the engine (GET /api/state) agrees with the page; the 3D view
// draws both tubes and the catheter's tip marker, the fluoroscopy image shows both tips dark
// (radiopaque) against the tissue beside them, and the plots follow the driven instrument.
//
//   node e2e_coaxial.mjs --angioforce <bin> --scenario <set.json> --web-dir <dist> --out <folder>
//
// Exit 0 pass, 1 fail, 77 skipped (no chromium or playwright-core).
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

import { args, check, failures, freePort, loadChromium, sleep } from './e2e_common.mjs';

const out = path.resolve(args.out ?? 'e2e-coaxial-out');
fs.mkdirSync(out, { recursive: true });

const { chromium, CHROMIUM } = loadChromium();

const port = await freePort();
const listen = `127.0.0.1:${port}`;
const base = `http://${listen}/`;
// 30 mm/s while a key is held
const cmd = [args.angioforce, 'run', '--device', 'virtual', '--scenario', args.scenario, '--key-speed', '0.03', '--listen', listen, '--web-dir', args['web-dir']];
console.log(`server: ${cmd.join(' ')}`);
const server = spawn(cmd[0], cmd.slice(1), { stdio: ['ignore', 'pipe', 'pipe'] });
let serverLog = '';
server.stdout.on('data', (d) => { serverLog += d; });
server.stderr.on('data', (d) => { serverLog += d; });
let serverExited = null;
server.on('exit', (code, sig) => { serverExited = { code, sig }; });

async function waitForServer() {
  for (let i = 0; i < 300; ++i) {
    if (serverExited) throw new Error(`server exited early (${JSON.stringify(serverExited)}):\n${serverLog}`);
    try {
      if ((await fetch(base)).ok) return;
    } catch { /* not up yet */ }
    await sleep(100);
  }
  throw new Error(`server did not answer on ${base} within 30 s:\n${serverLog}`);
}
const engine = async () => (await fetch(`${base}api/state`)).json();
const mm = (st) => st.instruments.map((i) => (1000 * i.insertion).toFixed(1)).join(' / ');

let context;
let exitCode = 1;
try {
  await waitForServer();
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'af-e2e-coax-chromium-'));
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1600, height: 900 },
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run', '--disable-quic', '--use-gl=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-dev-shm-usage'],
  });
  const page = context.pages()[0] ?? (await context.newPage());
  page.setDefaultTimeout(120000);
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));

  await page.goto(base, { waitUntil: 'load' });
  await page.waitForFunction(() => window.__af && window.__af.connected && window.__af.stateFrames > 20 && window.__af.instruments.length > 0, null, { timeout: 120000 });
  await sleep(1000);
  const buttons = await page.locator('#card-instruments .inst').allTextContents();
  check(buttons.length === 2 && /catheter/i.test(buttons[0]) && /guidewire/i.test(buttons[1]), `the instrument selector lists both instruments: ${buttons.map((b) => b.replace(/\s+/g, ' ')).join(' | ')}`);
  const e0 = await engine();
  check(e0.instruments?.length === 2 && e0.driven === 1, `the engine streams 2 instruments, the wire (1) driven (${JSON.stringify(e0.driven)})`);

  // the wire: held up arrow moves it, the catheter stays
  await page.locator('body').click({ position: { x: 5, y: 880 } });
  await page.keyboard.down('ArrowUp');
  await sleep(1000);
  await page.keyboard.up('ArrowUp');
  await sleep(400);
  const e1 = await engine();
  const dWire = 1000 * (e1.instruments[1].insertion - e0.instruments[1].insertion);
  const dCath = 1000 * (e1.instruments[0].insertion - e0.instruments[0].insertion);
  check(dWire > 10 && Math.abs(dCath) < 1e-9, `1 s of the up arrow advanced the wire ${dWire.toFixed(1)} mm, the catheter ${dCath.toFixed(3)} mm (insertions ${mm(e1)} mm)`);
  // (on a loaded machine the page may be seconds behind the stream: wait for it)
  const wantMm = 1000 * e1.instruments[1].insertion;
  await page.waitForFunction((w) => Math.abs(window.__af.instruments[1]?.insertionMm - w) < 1, wantMm, { timeout: 60000 }).catch(() => {});
  const p1 = await page.evaluate(() => window.__af.instruments);
  check(Math.abs(p1[1].insertionMm - wantMm) < 1 && Math.abs(p1[0].insertionMm) < 1e-6, `the page shows the wire at ${p1[1].insertionMm.toFixed(1)} mm (engine ${wantMm.toFixed(1)} mm), the catheter at ${p1[0].insertionMm.toFixed(1)} mm`);

  // "1": the catheter follows over the wire, the wire stays
  await page.keyboard.press('1');
  await page.waitForFunction(() => window.__af.driven === 0, null, { timeout: 60000 });
  const pressed = await page.locator('#card-instruments .inst[aria-pressed="true"]').allTextContents();
  check(pressed.length === 1 && /catheter/i.test(pressed[0]), `key 1 drives the catheter (pressed: ${pressed.join(' | ').replace(/\s+/g, ' ')})`);
  for (let i = 0; i < 100 && (await engine()).driven !== 0; ++i) await sleep(100);
  const e2a = await engine();
  await page.keyboard.down('ArrowUp');
  await sleep(1000);
  await page.keyboard.up('ArrowUp');
  await sleep(400);
  const e2 = await engine();
  const dCath2 = 1000 * (e2.instruments[0].insertion - e2a.instruments[0].insertion);
  const dWire2 = 1000 * (e2.instruments[1].insertion - e2a.instruments[1].insertion);
  check(e2.driven === 0 && dCath2 > 10 && Math.abs(dWire2) < 1e-9, `then 1 s of the up arrow advanced the catheter ${dCath2.toFixed(1)} mm, the wire ${dWire2.toFixed(3)} mm (insertions ${mm(e2)} mm)`);
  const plotTitle = await page.locator('#plot-instrument').textContent();
  check(/catheter/i.test(plotTitle), `the force plots show the driven instrument ("${plotTitle}")`);

  // drawn: both tubes and the catheter's tip marker in 3D
  const d3 = await page.evaluate(() => window.__af.drawn3d);
  check(d3.length === 2 && d3.every((d) => d.drawn >= 2) && d3[0].catheter && d3[0].marker && d3[0].radius > d3[1].radius, `the 3D view draws both instruments (${JSON.stringify(d3)})`);
  await page.screenshot({ path: path.join(out, 'page-coaxial.png') });

  // fluoroscopy: both tips radiopaque in a live image
  await page.keyboard.down('f');
  await page.waitForFunction(() => window.__af.xray.images > 2 && window.__af.xrayTips.length === 2, null, { timeout: 60000 });
  const tips = await page.evaluate(() => window.__af.xrayTips);
  const lum = (p) => page.evaluate(({ x, y }) => {
    const c = document.getElementById('fluoro-canvas');
    const k = c.width / c.clientWidth;
    const d = c.getContext('2d').getImageData(Math.round(k * x) - 2, Math.round(k * y) - 2, 5, 5).data;
    let sum = 0;
    for (let i = 0; i < d.length; i += 4) sum += 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
    return sum / 25;
  }, p);
  for (const [k, name] of [[0, 'catheter marker'], [1, 'wire tip']]) {
    const t = tips[k];
    const at = await lum(t);
    const beside = Math.max(...(await Promise.all([[30, 0], [-30, 0], [0, 30], [0, -30]].map(([dx, dy]) => lum({ x: t.x + dx, y: t.y + dy })))));
    check(at + 15 < beside, `fluoroscopy: the ${name} is dark (luminance ${at.toFixed(0)} against ${beside.toFixed(0)} beside it)`);
  }
  await page.screenshot({ path: path.join(out, 'page-coaxial-fluoro.png') });
  await page.keyboard.up('f');

  // Tab: back to the wire
  await page.keyboard.press('Tab');
  await page.waitForFunction(() => window.__af.driven === 1, null, { timeout: 60000 }).catch(() => {});
  check((await engine()).driven === 1, 'Tab drives the next instrument (the wire again)');
  check(consoleErrors.length === 0, `no console errors${consoleErrors.length ? `: ${consoleErrors.join(' | ')}` : ''}`);
  exitCode = failures.length ? 1 : 0;
} catch (e) {
  failures.push(String(e.message ?? e).split('\n')[0]);
  console.log(`FAIL ${e.stack ?? e}`);
  console.log(serverLog);
} finally {
  if (context) await context.close().catch(() => {});
  if (!serverExited) server.kill('SIGTERM');
  for (let i = 0; i < 50 && !serverExited; ++i) await sleep(100);
  if (!serverExited) server.kill('SIGKILL');
}
console.log(exitCode === 0 ? 'PASS' : `FAILED: ${failures.length} check(s)${failures.length ? `: ${failures.join('; ')}` : ''}`);
process.exit(exitCode);
