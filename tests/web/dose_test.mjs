// Unit tests of the page's X-ray pedal, pulse schedule and dose proxy (web/src/dose.js):
// node --test tests/web/dose_test.mjs
import assert from 'node:assert/strict';
import test from 'node:test';

import { CINE_FACTOR, CINE_RATE, D_REF, DoseCounter, IMAGING_FIELDS, K_PULSE, XrayControl, exposedFraction, imagingReportRows } from '../../web/src/dose.js';
import { IMAGING_KEYS, msg } from '../../web/src/protocol.js';

const near = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a}, expected ${b} +- ${tol}`);
const FULL = { diameter: D_REF, iris: 1, shutter: 1 };

test('collimation: exposed share of the round field', () => {
  assert.equal(exposedFraction(1, 1), 1);
  near(exposedFraction(0.5, 1), 0.25, 1e-12, 'iris at half the radius');
  // shutters at +-0.5 R: against a numerical integral of the clipped disc
  let inside = 0;
  const n = 2000;
  for (let i = 0; i < n; ++i) {
    for (let j = 0; j < n; ++j) {
      const x = -1 + (2 * (i + 0.5)) / n;
      const y = -1 + (2 * (j + 0.5)) / n;
      if (x * x + y * y <= 1 && Math.abs(x) <= 0.5) inside += 1;
    }
  }
  near(exposedFraction(1, 0.5), (inside * 4) / (n * n) / Math.PI, 2e-3, 'shutters at 0.5');
  near(exposedFraction(0.6, 0.9), 0.36, 1e-12, 'shutters outside the iris change nothing');
  assert.equal(exposedFraction(1, 0), 0);
});

test('pulsed fluoroscopy: pulses at the chosen rate, only while the pedal is held', () => {
  for (const rate of [7.5, 15, 30]) {
    const x = new XrayControl();
    x.setRate(rate);
    x.pedal('fluoro', true, 10);
    // irregular frame times, as a loaded page renders
    let images = 0;
    let t = 10;
    while (t < 12) {
      if (x.advance(t, FULL) > 0) images += 1;
      t += 0.013 + 0.03 * Math.abs(Math.sin(37 * t));
    }
    x.pedal('fluoro', false, 12);
    x.advance(12.5, FULL);
    // pulses at 10 + k / rate for k / rate < 2 s
    assert.equal(x.dose.pulses, 2 * rate, `${rate} p/s for 2 s`);
    near(x.dose.fluoroTime, 2, 1e-9, 'fluoroscopy time');
    assert.ok(images <= 2 * rate, `the image changed ${images} times, at most once per pulse`);
    assert.equal(x.advance(20, FULL), 0, 'no pulses after the release');
  }
});

test('cine: a run of frames at the cine rate, counted apart from fluoroscopy', () => {
  const x = new XrayControl();
  x.pedal('fluoro', true, 0);
  x.advance(0.5, FULL);
  x.pedal('cine', true, 0.5);
  x.advance(1.49, FULL);
  x.pedal('cine', false, 1.5);
  x.advance(1.6, FULL);
  x.pedal('fluoro', false, 1.6);
  assert.equal(x.dose.cineRuns, 1);
  assert.equal(x.dose.cineFrames, CINE_RATE);
  // fluoroscopy: 0..0.5 s (8 pulses at 15 p/s: 0, 1/15, ..., 7/15) and 1.5..1.6 s (2)
  assert.equal(x.dose.pulses, 8 + 2);
  near(x.dose.fluoroTime, 0.6, 1e-9, 'fluoroscopy time');
  near(x.dose.cineTime, 1.0, 1e-9, 'cine time');
});

test('dose proxy: pulse count x field area; magnification costs kerma, collimation saves DAP', () => {
  const d = new DoseCounter();
  for (let i = 0; i < 100; ++i) d.addPulse('fluoro', FULL);
  const area = Math.PI * 15 * 15; // [cm^2] 30 cm field
  near(d.kerma, 100 * K_PULSE, 1e-12, 'kerma');
  near(d.dap, 100 * K_PULSE * area, 1e-9, 'DAP');
  // the same pulses through a half-area collimation: half the DAP, same kerma
  const c = new DoseCounter();
  for (let i = 0; i < 100; ++i) c.addPulse('fluoro', { diameter: D_REF, iris: Math.SQRT1_2, shutter: 1 });
  near(c.dap / d.dap, 0.5, 1e-9, 'collimated DAP share');
  // magnified 15 cm field: 4x the kerma, the same DAP over a quarter of the area
  const m = new DoseCounter();
  for (let i = 0; i < 100; ++i) m.addPulse('fluoro', { diameter: D_REF / 2, iris: 1, shutter: 1 });
  near(m.kerma / d.kerma, 4, 1e-9, 'magnified kerma');
  near(m.dap / d.dap, 1, 1e-9, 'magnified DAP');
  const k = new DoseCounter();
  k.addPulse('cine', FULL);
  near(k.dap, CINE_FACTOR * K_PULSE * area, 1e-9, 'a cine frame');
  k.addContrast(8e-6);
  k.addContrast(0);
  const mt = k.metrics();
  near(mt.contrast_volume_mL, 8, 1e-9, 'contrast volume');
  assert.equal(mt.contrast_injections, 1);
  assert.equal(mt.cine_frames, 1);
});

test('a new scene starts the counters again; a pedal held through it keeps exposing', () => {
  const x = new XrayControl();
  x.pedal('fluoro', true, 0);
  x.advance(1, FULL); // 16 pulses at 15 p/s: t = 0, 1/15, ..., 1
  x.dose.addContrast(10e-6);
  assert.equal(x.dose.pulses, 16);
  x.resetCounters(1.5); // pulses up to 1.5 s belong to the old scene
  for (const [k, v] of Object.entries(x.dose.metrics())) assert.equal(v, 0, `${k} after the reset`);
  // still held: the schedule goes on (next pulse at 23/15 s), time counts from the reset
  x.advance(2, FULL);
  assert.equal(x.dose.pulses, 8); // 23/15 .. 30/15
  near(x.dose.fluoroTime, 0.5, 1e-12, 'pedal time after the reset');
  x.pedal('fluoro', false, 2);
  // a cine run in progress counts as the first run of the new counters
  x.pedal('cine', true, 3);
  x.resetCounters(3.2);
  assert.equal(x.dose.cineRuns, 1);
  assert.equal(x.dose.cineFrames, 0);
});

test('the imaging message carries every counter, integers as integers, bad values as 0', () => {
  assert.deepEqual(IMAGING_KEYS, IMAGING_FIELDS.map((f) => f[0]));
  const d = new DoseCounter();
  d.addPulse('fluoro', FULL);
  d.addPulse('cine', FULL);
  d.addContrast(12e-6);
  d.fluoroTime = 0.4;
  const o = JSON.parse(msg.imaging(5, d.metrics()));
  assert.deepEqual(Object.keys(o), ['type', 'generation', ...IMAGING_KEYS]);
  assert.equal(o.type, 'imaging');
  assert.equal(o.generation, 5);
  assert.equal(o.fluoro_pulses, 1);
  assert.equal(o.cine_frames, 1);
  near(o.contrast_volume_mL, 12, 1e-9, 'contrast [mL]');
  near(o.dap_proxy_mGy_cm2, d.dap, 1e-9, 'DAP');
  const bad = JSON.parse(msg.imaging(1, { fluoro_time_s: NaN, fluoro_pulses: 2.6, dap_proxy_mGy_cm2: -1 }));
  assert.equal(bad.fluoro_time_s, 0);
  assert.equal(bad.fluoro_pulses, 3);
  assert.equal(bad.dap_proxy_mGy_cm2, 0);
  assert.equal(bad.contrast_injections, 0);
});

test('report rows: one per imaging field, from the metrics given', () => {
  const rows = imagingReportRows({ fluoro_time_s: 12.34, fluoro_pulses: 185, dap_proxy_mGy_cm2: 1234.4, contrast_volume_mL: 12 });
  assert.equal(rows.length, IMAGING_FIELDS.length);
  const get = (label) => rows.find((r) => r[0] === label)?.[1];
  assert.equal(get('Fluoroscopy time'), '12.3 s');
  assert.equal(get('Fluoroscopy pulses'), '185');
  assert.equal(get('Dose-area product (proxy)'), '1234 mGy cm\u00b2');
  assert.equal(get('Contrast volume'), '12.0 mL');
  assert.equal(get('Cine frames'), '\u2014'); // not reported
});

test('sync counts pulses and time together and leaves the image to the next advance', () => {
  const x = new XrayControl();
  x.pedal('fluoro', true, 0);
  assert.equal(x.advance(0, FULL), 1);
  x.sync(0.5); // a report between two frames: pulses at 1/15 .. 7/15
  assert.equal(x.dose.pulses, 8);
  near(x.dose.fluoroTime, 0.5, 1e-12, 'pedal time at the sync');
  assert.ok(x.advance(0.51, FULL) >= 7, 'the next frame still draws the synced pulses');
  assert.equal(x.dose.pulses, 8); // none counted twice
  // a frame stamped before the last sync (animation frames carry their start time) takes
  // nothing back and counts nothing twice
  x.sync(1.0);
  x.advance(0.9, FULL);
  x.advance(1.0, FULL);
  near(x.dose.fluoroTime, 1.0, 1e-12, 'pedal time after an older frame');
  assert.equal(x.dose.pulses, 16);
});
