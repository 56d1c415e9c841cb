// End-to-end test of the training view in Debian's chromium (headless, driven by playwright-core):
// the page loads without console errors, the 3D and fluoroscopy canvases are not blank (pixel
// statistics of screenshots), holding the up arrow for 1 s advances the insertion on the page and
// in the engine, the force plot receives points, and Stop shows the session metrics. Fluoroscopy
// as operated: no image before the pedal, pulses at the pulse rate while it is held, a frozen
// image (last-image hold) after it is released; an injection at the catheter tip opacifies the
// downstream branch within the plug-flow transit time computed here from the scene's flow and
// geometry, darkens it on the image within that time and clears after the bolus, and enables the
// DSA roadmap; a cine run; the dose and contrast readouts count them, and the server's metrics,
// the page's downloads and the session's final report carry the same numbers.
// A task set on the command line is completed by that push and shown, the metrics
// count the push and a turn of the handle, the force plot receives points, and Stop shows the
// session report with the task and the downloads hold the new fields.
//
//   node e2e.mjs --angioforce <bin> [--demo <web_demo>] --web-dir <dist> --out <folder>
//
// The server is `angioforce run --device virtual --scenario aortic-arch` when the binary has the
// `run` command, else the test's web_demo (fake session). Exit 0 pass, 1 fail, 77 skipped.
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';

import { args, check, failures, freePort, loadChromium, skip, sleep } from './e2e_common.mjs';

const out = path.resolve(args.out ?? 'e2e-out');
fs.mkdirSync(out, { recursive: true });

const { chromium, CHROMIUM } = loadChromium();

// ---- server ------------------------------------------------------------------------------

const port = await freePort();
const listen = `127.0.0.1:${port}`;
const base = `http://${listen}/`;
let cmd;
const hasRun = args.angioforce && spawnSync(args.angioforce, ['run', '--help'], { stdio: 'ignore' }).status === 0;
if (hasRun) {
  // 20 mm/s while a key is held: 1 s of the up arrow should advance about 20 mm
  // a task the 1 s push completes: the tip 15 +- 12 mm into the first branch, held for 1 s; a
  // wall-force limit of 1 mN so that any wall contact counts as an exceedance
  cmd = [args.angioforce, 'run', '--device', 'virtual', '--scenario', 'aortic-arch', '--key-speed', '0.02', '--listen', listen, '--web-dir', args['web-dir'],
    '--set', 'task.target.branch=right-external-iliac', '--set', 'task.target.depth_m=0.015', '--set', 'task.target.tolerance_m=0.012',
    '--set', 'task.wall_force_limit_n=0.001', '--set', 'task.time_allowed_s=300', '--set', 'task.name=E2E iliac'];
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

// plug-flow transit time [s] along branch b of the scene from arc s0 to arc s1 [m]: the lumen
// volume between them (truncated cones from the scene's points and radii) over the branch's flow
function plugTransit(branch, s0, s1) {
  const p = branch.points;
  const r = branch.radius;
  const lo = Math.min(s0, s1);
  const hi = Math.max(s0, s1);
  let s = 0;
  let vol = 0;
  for (let i = 1; 3 * i + 2 < p.length; ++i) {
    const ds = Math.hypot(p[3 * i] - p[3 * i - 3], p[3 * i + 1] - p[3 * i - 2], p[3 * i + 2] - p[3 * i - 1]);
    const a = Math.max(lo, s);
    const b = Math.min(hi, s + ds);
    if (b > a) {
      // radius linear along the segment
      const ra = r[i - 1] + ((r[i] - r[i - 1]) * (a - s)) / ds;
      const rb = r[i - 1] + ((r[i] - r[i - 1]) * (b - s)) / ds;
      vol += (Math.PI / 3) * (b - a) * (ra * ra + ra * rb + rb * rb);
    }
    s += ds;
  }
  return vol / branch.flow_rate;
}

// ---- the test ----------------------------------------------------------------------------

let context;
let exitCode = 1;
let finalForLog = null; // the imaging numbers the page showed at Stop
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
  // a screenshot waits for a composited frame: on a 2-core machine loaded by compilers that has
  // taken 30-60 s (the page's own work is timed in window.__af.timing)
  page.setDefaultTimeout(120000);
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => consoleErrors.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  const external = [];
  page.on('request', (r) => { if (!r.url().startsWith(base) && !r.url().startsWith('ws://' + listen) && !r.url().startsWith('blob:') && !r.url().startsWith('data:')) external.push(r.url()); });

  // page load and live stream
  await page.goto(base, { waitUntil: 'load' });
  await page.waitForFunction(() => window.__af && window.__af.connected && window.__af.stateFrames > 20, null, { timeout: 120000 });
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

  // fluoroscopy as operated: nothing before the pedal; pulses while it is held
  const xray = () => page.evaluate(() => window.__af.xray);
  // the fluoroscopy canvas' pixels, read in the page (cheaper than a screenshot on a loaded
  // machine): a checksum of all of them, or the mean luminance of a 5 x 5 box at CSS px (x, y)
  const canvasSum = () => page.evaluate(() => {
    const c = document.getElementById('fluoro-canvas');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let h = 2166136261;
    for (let i = 0; i < d.length; ++i) h = Math.imul(h ^ d[i], 16777619);
    return h >>> 0;
  });
  const x0 = await xray();
  check(x0.images === 0 && !x0.beamOn && (await page.locator('#xray-status').textContent()) === 'NO IMAGE', `no X-ray image before the pedal (${x0.images} images)`);
  check(x0.roadmapReady === false && (await page.locator('#roadmap').isDisabled()), 'the roadmap is unavailable before contrast');
  await page.locator('body').click({ position: { x: 5, y: 880 } });
  const tDown = await page.evaluate(() => performance.now());
  await page.keyboard.down('f');
  await sleep(1500);
  const live1 = await shotOf('#fluoro-canvas', 'fluoro.png');
  const sum1 = await canvasSum();
  // a later pulse draws a new image (its noise differs); polled, as a screenshot can hold the
  // page's frames back for a while
  let sum2 = sum1;
  for (let i = 0; i < 20 && sum2 === sum1; ++i) {
    await sleep(200);
    sum2 = await canvasSum();
  }
  const xOn = await xray();
  const heldS = (await page.evaluate(() => performance.now()) - tDown) / 1000;
  check(xOn.beamOn && xOn.kind === 'fluoro', 'the beam is on while F is held');
  // 15 p/s by default: the pulses follow the pedal time, the images at most one per pulse
  // (counted against the page's own pedal time of the same snapshot: a screenshot can hold the
  // page's frames back, so the wall time since the key press may run ahead of it)
  const pulses = xOn.metrics.fluoro_pulses;
  const onS = xOn.metrics.fluoro_time_s;
  check(onS > 1.4 && onS <= heldS + 0.05 && Math.abs(pulses - (1 + Math.floor(15 * onS))) <= 1, `${pulses} pulses in ${onS.toFixed(2)} s of pedal time at 15 p/s (${heldS.toFixed(2)} s since the key press)`);
  check(xOn.images >= 2 && xOn.images <= pulses, `${xOn.images} images for ${pulses} pulses`);
  const sf = pixelStats(live1);
  check(sf.variance > 20 && sf.nonBackground > 0.2, `fluoroscopy view is not blank (luminance variance ${sf.variance.toFixed(1)}, ${(100 * sf.nonBackground).toFixed(1)} % off the background)`);
  check(sum1 !== sum2, `the live image changes from pulse to pulse (canvas checksum ${sum1} -> ${sum2})`);
  await page.keyboard.up('f');
  await sleep(400);
  const xOff = await xray();
  const held1 = await canvasSum();
  await sleep(1000);
  const held2 = await canvasSum();
  const xOff2 = await xray();
  check(!xOff.beamOn && xOff2.images === xOff.images && held1 === held2, `releasing the pedal freezes the image (last-image hold: ${xOff2.images - xOff.images} new images, canvas checksum ${held1} -> ${held2} over 1 s)`);
  await shotOf('#fluoro-canvas', 'fluoro-lih.png');
  check((await page.locator('#xray-status').textContent()).startsWith('LIH'), 'the monitor says LIH');
  check(Math.abs(xOff2.metrics.fluoro_time_s - heldS) < 0.5, `fluoroscopy time ${xOff2.metrics.fluoro_time_s.toFixed(2)} s for the pedal held ${heldS.toFixed(2)} s (+- 0.5 s: key latency)`);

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

  // the task: shown on the page, completed by holding the tip in the target for 1 s
  let task = null;
  if (hasRun) {
    task = await page.evaluate(() => window.__af.task);
    check(task && task.target_branch === 'right-external-iliac' && !(await page.locator('#card-task').isHidden()), `task card shown for ${task?.name}`);
    await page.waitForFunction(() => window.__af.metrics?.task_state === 'succeeded', null, { timeout: 20000 }).catch(() => {});
    const m = await page.evaluate(() => window.__af.metrics);
    const pill = await page.locator('#task-state').textContent();
    check(m.task_state === 'succeeded' && pill === 'COMPLETED', `task completed (state ${m.task_state}, page shows ${pill})`);
    check(Math.abs(m.task_completed_s - m.time_to_target_s - 1.0) < 0.002, `completed ${m.task_completed_s?.toFixed(3)} s = time to target ${m.time_to_target_s?.toFixed(3)} s + the 1 s hold`);
    const ms = m.milestones ?? [];
    check(ms.length === 1 && ms[0].branch === 'right-external-iliac' && ms[0].time_s > 0 && ms[0].time_s <= m.time_to_target_s, `milestone ${ms[0]?.branch} reached at ${ms[0]?.time_s?.toFixed(3)} s, before the target`);
    await page.screenshot({ path: path.join(out, 'page-task.png') });

    // the metrics count what happened: turn the handle for 0.5 s, compare with the engine
    await page.keyboard.down('ArrowRight');
    await sleep(500);
    await page.keyboard.up('ArrowRight');
    await sleep(800);
    const eng = await engineState();
    const m2 = await page.evaluate(() => window.__af.metrics);
    check(Math.abs(m2.hand_path_length_m - eng.insertion) < 5e-4, `hand path ${(m2.hand_path_length_m * 1000).toFixed(2)} mm = the pushed insertion ${(eng.insertion * 1000).toFixed(2)} mm`);
    check(Math.abs(eng.rotation) > 0.2 && Math.abs(m2.total_rotation_rad - Math.abs(eng.rotation)) < 0.01, `total rotation ${m2.total_rotation_rad.toFixed(3)} rad = |the handle's rotation| ${Math.abs(eng.rotation).toFixed(3)} rad`);
    const spots = m2.exceedance_spots ?? [];
    check((m2.peak_wall_force_N > m2.wall_force_limit_N) === (m2.wall_force_exceedances > 0) && spots.length === Math.min(64, m2.wall_force_exceedances) && spots.every((sp) => sp.peak_N > m2.wall_force_limit_N && sp.duration_s > 0),
      `wall force: peak ${m2.peak_wall_force_N.toFixed(4)} N, ${m2.wall_force_exceedances} exceedances above ${m2.wall_force_limit_N} N, ${spots.length} spots`);
    check(await page.evaluate(() => window.__af.spotsShown) === spots.length, `3D view marks ${spots.length} exceedance spots`);
  }

  // force plot points
  const p0 = Number(await page.locator('#plot-resultant').getAttribute('data-points'));
  await sleep(500);
  const p1 = Number(await page.locator('#plot-resultant').getAttribute('data-points'));
  check(p0 > 50 && p1 > 0, `force plot holds ${p1} points (was ${p0} half a second earlier)`);

  // C-arm angle changes the projection
  await page.locator('#lao').fill('40');
  await sleep(300);
  await shotOf('#fluoro-canvas', 'fluoro-lao40.png');

  // contrast: advance the tip into the right common iliac (flow toward its start, then split into
  // the external and the internal iliac), inject there, and watch the internal iliac opacify
  const branches = await page.evaluate(() => window.__af.fluoroView.sceneBranches);
  const iCommon = branches.findIndex((b) => b.name === 'right-common-iliac');
  const iInternal = branches.findIndex((b) => b.name === 'right-internal-iliac');
  check(iCommon >= 0 && iInternal >= 0 && branches[iCommon].flow_rate > 0 && branches[iCommon].flow_direction === -1, 'the scene sends the branches\' flow (right common iliac flowing toward the legs)');
  await page.keyboard.down('ArrowUp');
  let st = await engineState();
  let lastInsertion = st.insertion;
  for (let i = 0; i < 120 && !(st.tip_branch_index === iCommon && st.tip_arc_length > 0.045); ++i) {
    await sleep(250);
    st = await engineState();
    // a loaded page can be dropped as a slow client, which releases its keys: press again
    if (i % 8 === 7) {
      if (!(st.insertion > lastInsertion + 1e-4)) {
        await page.keyboard.up('ArrowUp');
        await page.locator('body').click({ position: { x: 5, y: 880 } });
        await page.keyboard.down('ArrowUp');
      }
      lastInsertion = st.insertion;
    }
  }
  await page.keyboard.up('ArrowUp');
  await sleep(400);
  st = await engineState();
  check(st.tip_branch_index === iCommon, `tip advanced into the right common iliac (branch ${st.tip_branch_index}, ${(st.tip_arc_length * 1000).toFixed(1)} mm along it)`);
  // 12 mL at 3 mL/s: a 4 s bolus, long enough to be caught by a screenshot on a loaded machine
  await page.locator('#inj-volume').fill('12');
  await page.locator('#inj-rate').fill('3');
  await page.locator('body').click({ position: { x: 5, y: 880 } });
  // a probe in the internal iliac: every X-ray image made from here on records the mean
  // luminance of a 5 x 5 px box there, with the image's page time (test-side wrapper of render)
  const probeU = 0.35;
  const probe = await page.evaluate(({ b, u }) => {
    const f = window.__af.fluoroView;
    const p = f.projectBranch(b, u);
    const render = f.render.bind(f);
    f.probeLog = [];
    f.darkestImage = null;
    let darkest = Infinity;
    f.render = (t) => {
      render(t);
      const k = f.canvas.width / f.canvas.clientWidth;
      const d = f.ctx.getImageData(Math.round(k * p.x) - 2, Math.round(k * p.y) - 2, 5, 5).data;
      let sum = 0;
      for (let i = 0; i < d.length; i += 4) sum += 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
      const lum = sum / 25;
      f.probeLog.push([t, lum]);
      // a copy of the darkest image at the probe (a screenshot comes too late on a loaded machine)
      if (lum < darkest - 2 && lum < f.probeLog[0][1] - 15) {
        darkest = lum;
        f.darkestImage = f.canvas.toDataURL('image/png');
      }
    };
    return p;
  }, { b: iInternal, u: probeU });
  await page.keyboard.down('f');
  await sleep(800);
  await page.keyboard.press('i');
  await page.waitForFunction((b) => window.__af.xray.opacifiedAt[b] !== null, iInternal, { timeout: 20000 }).catch(() => {});
  const xc = await xray();
  const inj = xc.injections[0];
  check(inj && inj.branch === iCommon, `the injection starts at the tip (branch ${inj?.branch}, ${((inj?.arc ?? NaN) * 1000).toFixed(1)} mm, ${inj ? (100 * inj.c0).toFixed(0) : '?'} % contrast)`);
  // the predictions below hold for an injection in the common iliac only (checked just above)
  if (inj && inj.branch === iCommon) {
    // the plug-flow prediction: the lumen volume from the tip to the branch's start over the flow
    const T = plugTransit(branches[iCommon], 0, inj.arc);
    const seen = xc.opacifiedAt[iInternal];
    const dt = seen === null ? Infinity : seen - inj.t;
    // the images the page made (a loaded page makes fewer than the pulses): the one before the
    // first opacified image must have come before the predicted arrival's upper bound, so that
    // no image after it missed the contrast
    const times = (await page.evaluate(() => window.__af.fluoroView.probeLog)).map(([t]) => t - inj.t);
    const prev = Math.max(0, ...times.filter((t) => t < dt - 1e-9));
    // lower bound: the bolus' front is spread by 10 % of the transit time; upper: 5 % + 2 pulses
    // (15 p/s) + 0.25 s for the page's frames on a loaded machine
    check(dt >= 0.8 * T && prev <= 1.05 * T + 2 / 15 + 0.25, `internal iliac opacified in the image made ${dt.toFixed(3)} s after the injection (the one before: ${prev.toFixed(3)} s); plug flow predicts ${T.toFixed(3)} s (window ${(0.8 * T).toFixed(3)}..${(1.05 * T + 2 / 15 + 0.25).toFixed(3)} s)`);

    // on the image: the probe darkens when the bolus reaches it and clears after its tail.
    // Transit to the probe: to the internal iliac's start, then along it to the probe's point
    const bi = branches[iInternal];
    const n = bi.points.length / 3;
    const iProbe = Math.min(n - 1, Math.round(probeU * (n - 1)));
    let sProbe = 0;
    for (let i = 1; i <= iProbe; ++i) sProbe += Math.hypot(bi.points[3 * i] - bi.points[3 * i - 3], bi.points[3 * i + 1] - bi.points[3 * i - 2], bi.points[3 * i + 2] - bi.points[3 * i - 1]);
    check(bi.flow_direction === 1, 'the internal iliac flows in its point order (away from the split)');
    const Tp = T + plugTransit(bi, 0, sProbe);
    // hold the pedal until the tail has passed the probe (bolus length + transit + its spread)
    const tEnd = inj.t + inj.duration + 1.5 * Tp + 0.8;
    for (let i = 0; i < 200 && (await page.evaluate(() => window.__af.xray.lastImageAt)) < tEnd; ++i) await sleep(250);
    const log = await page.evaluate(() => window.__af.fluoroView.probeLog);
    const dark = await page.evaluate(() => window.__af.fluoroView.darkestImage);
    if (dark) fs.writeFileSync(path.join(out, 'fluoro-contrast.png'), Buffer.from(dark.split(',')[1], 'base64'));
    const pre = log.filter(([t]) => t < inj.t);
    const base = pre.reduce((a, [, l]) => a + l, 0) / Math.max(1, pre.length);
    const noise = Math.max(0, ...pre.map(([, l]) => Math.abs(l - base)));
    // DARK: 20 grey levels (the 5 x 5 box's noise is a few levels; the images before the
    // injection are checked to vary by less than half of it). Dark exactly when the flow says:
    // no image before 0.8 Tp (the front is spread by 0.1 Tp), every image from 1.2 Tp + a pulse
    // (the front's 98 % point) to the start of the tail (bolus length + 0.6 Tp)
    const DARK = 20;
    const tau = log.filter(([t]) => t >= inj.t).map(([t, l]) => [t - inj.t, l]);
    const early = tau.filter(([t]) => t < 0.8 * Tp);
    const plateau = tau.filter(([t]) => t >= 1.2 * Tp + 1 / 15 && t <= inj.duration + 0.6 * Tp);
    const first = tau.find(([, l]) => l < base - DARK);
    const darkest = Math.min(...tau.map(([, l]) => l));
    check(pre.length >= 3 && noise < DARK / 2 && early.every(([, l]) => l >= base - DARK) && plateau.length >= 1 && plateau.every(([, l]) => l < base - DARK),
      `the internal iliac darkens on the image when the flow predicts: luminance ${base.toFixed(0)} (+-${noise.toFixed(1)}) before, darkest ${darkest.toFixed(0)} at ${probe.x.toFixed(0)},${probe.y.toFixed(0)}; first ${DARK} levels darker ${first ? first[0].toFixed(3) : '-'} s after the injection; plug flow predicts ${Tp.toFixed(3)} s to the probe: ${early.length} images before ${(0.8 * Tp).toFixed(3)} s not dark, ${plateau.filter(([, l]) => l < base - DARK).length} of ${plateau.length} from ${(1.2 * Tp + 1 / 15).toFixed(3)} to ${(inj.duration + 0.6 * Tp).toFixed(3)} s dark (${log.length} images)`);
    // washed out: the images after the tail has passed (bolus + 1.3 transit times, its spread
    // included) are no longer dark: within 8 levels of the image before (the white roadmap may
    // make it lighter)
    const late = log.filter(([t]) => t > inj.t + inj.duration + 1.3 * Tp + 0.3);
    const lateMin = Math.min(...late.map(([, l]) => l));
    check(late.length >= 2 && lateMin > base - 8, `the contrast washes out: ${late.length} images after the tail have luminance >= ${lateMin.toFixed(0)} (before: ${base.toFixed(0)})`);
  }
  await page.keyboard.up('f');
  await sleep(300);
  const xr = await xray();
  check(xr.roadmapReady && !(await page.locator('#roadmap').isDisabled()), 'the DSA roadmap is available after a contrast frame');
  check(Math.abs(xr.metrics.contrast_volume_mL - 12) < 1e-9 && (await page.locator('#x-contrast').textContent()) === '12 mL', `contrast used: ${xr.metrics.contrast_volume_mL} mL shown as "${await page.locator('#x-contrast').textContent()}"`);
  // a cine run of about 1 s at 15 frames/s
  await page.keyboard.down('c');
  await sleep(1000);
  await page.keyboard.up('c');
  await sleep(300);
  const xcine = await xray();
  check(xcine.metrics.cine_runs === 1 && xcine.metrics.cine_frames >= 12 && xcine.metrics.cine_frames <= 30, `cine: ${xcine.metrics.cine_runs} run of ${xcine.metrics.cine_frames} frames`);
  check(xcine.metrics.dap_proxy_mGy_cm2 > 0 && xcine.metrics.air_kerma_proxy_mGy > 0, `dose proxy: DAP ${xcine.metrics.dap_proxy_mGy_cm2.toFixed(0)} mGy cm2, kerma ${xcine.metrics.air_kerma_proxy_mGy.toFixed(2)} mGy`);
  await page.screenshot({ path: path.join(out, 'page-contrast.png') });

  // the imaging numbers reach the server: once the page has reported them (every 2 s at the
  // latest), GET /api/metrics and /api/metrics.csv carry what the X-ray & contrast card shows
  const IMAGING = ['fluoro_time_s', 'fluoro_pulses', 'cine_runs', 'cine_frames', 'cine_time_s', 'dap_proxy_mGy_cm2', 'air_kerma_proxy_mGy', 'contrast_volume_mL', 'contrast_injections'];
  const same = (a, b) => Number.isFinite(a) && Number.isFinite(b) && Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(b));
  const sameImaging = (got, want) => IMAGING.every((k) => same(Number(got?.[k]), want[k]));
  const shown = async () => ({
    time: await page.locator('#x-fluoro-time').textContent(),
    pulses: await page.locator('#x-pulses').textContent(),
    cine: await page.locator('#x-cine').textContent(),
    contrast: await page.locator('#x-contrast').textContent(),
    dap: await page.locator('#x-dap').textContent(),
  });
  // the card's formatting (fluoro.js) applied to a metrics object
  const asShown = (m) => ({
    time: `${m.fluoro_time_s.toFixed(1)} s`, pulses: String(m.fluoro_pulses), cine: `${m.cine_runs} runs \u00b7 ${m.cine_frames} fr`,
    contrast: `${m.contrast_volume_mL.toFixed(0)} mL`, dap: `${m.dap_proxy_mGy_cm2.toFixed(0)} mGy\u00b7cm\u00b2`,
  });
  const pageImaging = (await xray()).metrics;
  let served = null;
  for (let i = 0; i < 40; ++i) {
    served = await (await fetch(`${base}api/metrics`)).json();
    if (sameImaging(served, pageImaging)) break;
    await sleep(250);
  }
  const card = await shown();
  check(sameImaging(served, pageImaging) && JSON.stringify(asShown(served)) === JSON.stringify(card),
    `GET /api/metrics has the page's imaging numbers: ${IMAGING.map((k) => `${k} ${served?.[k]}`).join(', ')}; the card shows ${Object.values(card).join(' / ')}`);
  const [servedHead, servedRow] = (await (await fetch(`${base}api/metrics.csv`)).text()).trim().split('\n');
  const servedCsv = Object.fromEntries(servedHead.split(',').map((k, i) => [k, servedRow.split(',')[i]]));
  check(sameImaging(servedCsv, pageImaging), `GET /api/metrics.csv has them too (${IMAGING.map((k) => servedCsv[k]).join(',')})`);

  // stop: the report with its metrics
  await page.locator('#btn-stop').click();
  await page.locator('#report').waitFor({ state: 'visible', timeout: 20000 });
  const rows = await page.locator('#report-table tr').allTextContents();
  const wantRows = hasRun ? 14 : 7;  // 7 + the task's (task, time to target, 1 milestone) + 4 procedure rows
  check(rows.length >= wantRows && rows[0].startsWith('Procedure time') && (!hasRun || rows.some((r) => r.startsWith('Task') && r.includes('completed'))), `report shows ${rows.length} metrics: ${rows.map((r) => r.replace(/\s+/g, ' ')).join(' | ')}`);
  const imaging = await page.locator('#report-imaging tr').allTextContents();
  const finalImaging = (await xray()).metrics;
  check(imaging.length === 9 && imaging[0].startsWith('Fluoroscopy time') && imaging.some((r) => r.startsWith(`Fluoroscopy pulses${finalImaging.fluoro_pulses}`)),
    `report shows ${imaging.length} imaging rows: ${imaging.map((r) => r.replace(/\s+/g, ' ')).join(' | ')}`);
  // one set of imaging numbers: not repeated in the main table, none of its rows empty
  check(!rows.some((r) => /^(Fluoroscopy|Dose proxy|Contrast volume)/.test(r)), 'the report\'s main table repeats no imaging row (they are in the X-ray table)');
  await page.screenshot({ path: path.join(out, 'page-report.png') });
  const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#dl-json').click()]);
  const metrics = JSON.parse(fs.readFileSync(await download.path(), 'utf8'));
  check(metrics.procedure_time_s > 0 && metrics.tip_path_length_m > 0.005, `downloaded metrics JSON: procedure ${metrics.procedure_time_s} s, path ${metrics.tip_path_length_m} m`);
  if (hasRun) {
    check(metrics.task_state === 'succeeded' && Array.isArray(metrics.milestones) && Array.isArray(metrics.exceedance_spots), `downloaded JSON has the task (${metrics.task_state}), milestones, exceedance spots`);
    const [csvDl] = await Promise.all([page.waitForEvent('download'), page.locator('#dl-csv').click()]);
    const [head, row] = fs.readFileSync(await csvDl.path(), 'utf8').trim().split('\n');
    const cols = head.split(',');
    check(cols.length === 29 && cols.includes('wall_force_exceedances') && row.includes('"succeeded"'), `downloaded CSV: ${cols.length} columns, task succeeded`);
    const csvObj = Object.fromEntries(cols.map((k, i) => [k, row.split(',')[i]]));
    check(sameImaging(metrics, finalImaging) && sameImaging(csvObj, finalImaging) && sameImaging(served, finalImaging),
      `the downloaded JSON and CSV carry the imaging numbers the page showed and the server served (${IMAGING.map((k) => `${k} ${metrics[k]}`).join(', ')})`);
    finalForLog = finalImaging; // checked against run's final metrics line once it has exited
  }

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
  for (let i = 0; i < 300 && !serverExited; ++i) await sleep(100);
  if (!serverExited) server.kill('SIGKILL');
}
// the session's own report at exit (`angioforce run`'s final metrics line, printed on Stop or on
// SIGTERM) has the numbers the page showed
if (finalForLog && hasRun) {
  await sleep(200); // the last of its output
  const line = serverLog.split('\n').find((l) => l.includes('metrics: ')) ?? '';
  check(line.includes(`(${finalForLog.fluoro_pulses} pulses), cine ${finalForLog.cine_frames} frames`) && line.includes(`contrast ${finalForLog.contrast_volume_mL.toFixed(1)} mL`),
    `the session's final metrics line: ${line.includes('fluoroscopy') ? line.slice(line.indexOf('fluoroscopy')).trim() : line.trim()}`);
  if (failures.length) exitCode = 1;
}
console.log(exitCode === 0 ? 'PASS' : `FAILED: ${failures.length} check(s)${failures.length ? `: ${failures.join('; ')}` : ''}`);
process.exit(exitCode);
