// End-to-end test of the training view in Debian's chromium (headless, driven by playwright-core):
// the page loads without console errors, the 3D and fluoroscopy canvases are not blank (pixel
// statistics of screenshots), holding the up arrow for 1 s advances the insertion on the page and
// in the engine, the force plot receives points, and Stop shows the session metrics.
//
//   node e2e.mjs --angioforce <bin> [--demo <web_demo>] --web-dir <dist> --out <folder>
//
// The server is `angioforce run --device virtual --scenario aortic-arch` when the binary has the
// `run` command, else the test's web_demo (fake session). Exit 0 pass, 1 fail, 77 skipped.
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import { createRequire } from 'node:module';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';

const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));
const CHROMIUM = process.env.AF_CHROMIUM ?? '/usr/bin/chromium';
const out = path.resolve(args.out ?? 'e2e-out');
fs.mkdirSync(out, { recursive: true });

function skip(why) {
  console.log(`SKIP: ${why}`);
  process.exit(77);
}
if (!fs.existsSync(CHROMIUM)) skip(`${CHROMIUM} not found (apt-get install chromium; scripts/install-deps.sh test)`);
const nodeModules = process.env.AF_WEB_NODE_MODULES;
if (!nodeModules || !fs.existsSync(path.join(nodeModules, 'playwright-core'))) skip('playwright-core not installed (build the web_assets target: npm ci)');
const { chromium } = createRequire(path.join(nodeModules, 'noop.js'))('playwright-core');

const failures = [];
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// ---- server ------------------------------------------------------------------------------

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

const port = await freePort();
const listen = `127.0.0.1:${port}`;
const base = `http://${listen}/`;
let cmd;
const hasRun = args.angioforce && spawnSync(args.angioforce, ['run', '--help'], { stdio: 'ignore' }).status === 0;
if (hasRun) {
  // 20 mm/s while a key is held: 1 s of the up arrow should advance about 20 mm
  cmd = [args.angioforce, 'run', '--device', 'virtual', '--scenario', 'aortic-arch', '--key-speed', '0.02', '--listen', listen, '--web-dir', args['web-dir']];
} else if (args.demo) {
  cmd = [args.demo, '--listen', listen, '--web-dir', args['web-dir']];
} else {
  skip('neither `angioforce run` nor web_demo is available');
}
console.log(`server: ${cmd.join(' ')}`);
const server = spawn(cmd[0], cmd.slice(1), { stdio: ['ignore', 'pipe', 'pipe'] });
let serverLog = '';
server.stdout.on('data', (d) => { serverLog += d; });
server.stderr.on('data', (d) => { serverLog += d; });
let serverExited = null;
server.on('exit', (code, sig) => { serverExited = { code, sig }; });

async function waitForServer() {
  for (let i = 0; i < 200; ++i) {
    if (serverExited) throw new Error(`server exited early (${JSON.stringify(serverExited)}):\n${serverLog}`);
    try {
      const r = await fetch(base);
      if (r.ok) return;
    } catch { /* not up yet */ }
    await sleep(100);
  }
  throw new Error(`server did not answer on ${base} within 20 s:\n${serverLog}`);
}

async function engineState() {
  const r = await fetch(`${base}api/state`);
  return r.json();
}

// ---- PNG decoding for pixel statistics (8-bit RGB/RGBA, non-interlaced, as chromium writes) --

function decodePng(buf) {
  let off = 8;
  let width = 0;
  let height = 0;
  let channels = 0;
  const idat = [];
  while (off < buf.length) {
    const len = buf.readUInt32BE(off);
    const type = buf.toString('ascii', off + 4, off + 8);
    const data = buf.subarray(off + 8, off + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error('unsupported PNG');
      channels = { 2: 3, 6: 4 }[data[9]];
      if (!channels) throw new Error(`unsupported PNG colour type ${data[9]}`);
    } else if (type === 'IDAT') {
      idat.push(data);
    }
    off += 12 + len;
  }
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * channels;
  const px = Buffer.alloc(height * stride);
  for (let y = 0; y < height; ++y) {
    const f = raw[y * (stride + 1)];
    for (let x = 0; x < stride; ++x) {
      const v = raw[y * (stride + 1) + 1 + x];
      const a = x >= channels ? px[y * stride + x - channels] : 0;
      const b = y > 0 ? px[(y - 1) * stride + x] : 0;
      const c = x >= channels && y > 0 ? px[(y - 1) * stride + x - channels] : 0;
      let p = 0;
      if (f === 1) p = a;
      else if (f === 2) p = b;
      else if (f === 3) p = (a + b) >> 1;
      else if (f === 4) {
        const pa = Math.abs(b - c);
        const pb = Math.abs(a - c);
        const pc = Math.abs(a + b - 2 * c);
        p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      px[y * stride + x] = (v + p) & 0xff;
    }
  }
  return { width, height, channels, px };
}

// luminance variance, and the fraction of pixels that differ from the most common colour
function pixelStats(png) {
  const { width, height, channels, px } = decodePng(png);
  let sum = 0;
  let sum2 = 0;
  const counts = new Map();
  const n = width * height;
  for (let i = 0; i < n; ++i) {
    const r = px[i * channels];
    const g = px[i * channels + 1];
    const b = px[i * channels + 2];
    const l = 0.299 * r + 0.587 * g + 0.114 * b;
    sum += l;
    sum2 += l * l;
    const key = (r << 16) | (g << 8) | b;
    counts.set(key, (counts.get(key) ?? 0) + 1);
  }
  const mean = sum / n;
  const mode = Math.max(...counts.values());
  return { width, height, mean, variance: sum2 / n - mean * mean, nonBackground: 1 - mode / n };
}

// ---- the test ----------------------------------------------------------------------------

let context;
let exitCode = 1;
try {
  await waitForServer();
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'af-e2e-chromium-'));
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1600, height: 900 },
    acceptDownloads: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run', '--disable-quic', '--use-gl=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-dev-shm-usage'],
  });
  const page = context.pages()[0] ?? (await context.newPage());
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => consoleErrors.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  const external = [];
  page.on('request', (r) => { if (!r.url().startsWith(base) && !r.url().startsWith('ws://' + listen) && !r.url().startsWith('blob:') && !r.url().startsWith('data:')) external.push(r.url()); });

  // page load and live stream
  await page.goto(base, { waitUntil: 'load' });
  await page.waitForFunction(() => window.__af && window.__af.connected && window.__af.stateFrames > 20, null, { timeout: 60000 });
  await sleep(1500);
  check(true, 'page loaded and receives the state stream');
  await page.screenshot({ path: path.join(out, 'page-start.png') });

  // canvases not blank
  // an element's pixels, cut from a page screenshot: a locator screenshot first waits for the
  // element to be stable over animation frames, which a loaded machine can delay past its timeout
  const shotOf = async (selector, file) => {
    const box = await page.evaluate((sel) => {
      const el = document.querySelector(sel);
      if (!el) return null;
      const r = el.getBoundingClientRect();
      return { x: r.left + window.scrollX, y: r.top + window.scrollY, width: r.width, height: r.height };
    }, selector);
    if (!box || !(box.width > 0 && box.height > 0)) throw new Error(`${selector} has no box on the page`);
    return page.screenshot({ path: path.join(out, file), clip: box, fullPage: true });
  };
  const s3 = pixelStats(await shotOf('#canvas3d canvas', 'view3d.png'));
  check(s3.variance > 20 && s3.nonBackground > 0.02, `3D view is not blank (luminance variance ${s3.variance.toFixed(1)}, ${(100 * s3.nonBackground).toFixed(1)} % off the background)`);
  const sf = pixelStats(await shotOf('#fluoro-canvas', 'fluoro.png'));
  check(sf.variance > 20 && sf.nonBackground > 0.2, `fluoroscopy view is not blank (luminance variance ${sf.variance.toFixed(1)}, ${(100 * sf.nonBackground).toFixed(1)} % off the background)`);

  // hold the up arrow for 1 s
  const before = await engineState();
  const shownBefore = Number(await page.locator('#m-insertion').textContent());
  await page.locator('body').click({ position: { x: 5, y: 880 } });
  await page.keyboard.down('ArrowUp');
  await sleep(1000);
  await page.keyboard.up('ArrowUp');
  await sleep(600);
  const after = await engineState();
  const shownAfter = Number(await page.locator('#m-insertion').textContent());
  const dEngine = (after.insertion - before.insertion) * 1000;
  const dShown = shownAfter - shownBefore;
  // lower bound: half the expected 20 mm (key events and the first tick take some time)
  check(dEngine > 10, `engine insertion advanced by ${dEngine.toFixed(1)} mm while the up arrow was held for 1 s (20 mm/s)`);
  check(dShown > 10, `page insertion advanced by ${dShown.toFixed(1)} mm (${shownBefore} -> ${shownAfter} mm)`);
  check(Math.abs(shownAfter - after.insertion * 1000) < 1.0, `page shows the engine's insertion (${shownAfter} mm vs ${(after.insertion * 1000).toFixed(2)} mm)`);
  await page.screenshot({ path: path.join(out, 'page-after-push.png') });

  // force plot points
  const p0 = Number(await page.locator('#plot-resultant').getAttribute('data-points'));
  await sleep(500);
  const p1 = Number(await page.locator('#plot-resultant').getAttribute('data-points'));
  check(p0 > 50 && p1 > 0, `force plot holds ${p1} points (was ${p0} half a second earlier)`);

  // C-arm angle changes the projection
  await page.locator('#lao').fill('40');
  await sleep(300);
  await shotOf('#fluoro-canvas', 'fluoro-lao40.png');

  // stop: the report with its metrics
  await page.locator('#btn-stop').click();
  await page.locator('#report').waitFor({ state: 'visible', timeout: 20000 });
  const rows = await page.locator('#report-table tr').allTextContents();
  check(rows.length === 7 && rows[0].startsWith('Procedure time'), `report shows ${rows.length} metrics: ${rows.map((r) => r.replace(/\s+/g, ' ')).join(' | ')}`);
  await page.screenshot({ path: path.join(out, 'page-report.png') });
  const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#dl-json').click()]);
  const metrics = JSON.parse(fs.readFileSync(await download.path(), 'utf8'));
  check(metrics.procedure_time_s > 0 && metrics.tip_path_length_m > 0.005, `downloaded metrics JSON: procedure ${metrics.procedure_time_s} s, path ${metrics.tip_path_length_m} m`);

  check(external.length === 0, `nothing loaded from outside the server${external.length ? `: ${external.join(', ')}` : ''}`);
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
