// Unit tests of the page's contrast transport (web/src/contrast.js) against plug flow and the
// flow split, without a browser: node --test tests/web/contrast_test.mjs
import assert from 'node:assert/strict';
import test from 'node:test';

import { ContrastTransport, opacity } from '../../web/src/contrast.js';

// a straight branch along z from z0 [m], n points dz apart, radius r [m] (or r(s)), flow Q [m^3/s]
function tube({ z0 = 0, x = 0, length, dz = 0.002, r, Q, dir = 1, parent = -1, pa = 0 }) {
  const n = Math.round(length / dz) + 1;
  const points = [];
  const radius = [];
  for (let i = 0; i < n; ++i) {
    points.push(x, 0, z0 + (i * length) / (n - 1));
    radius.push(typeof r === 'function' ? r((i * length) / (n - 1)) : r);
  }
  return { name: 'tube', points, radius, parent, parent_arc_length: pa, flow_rate: Q, flow_direction: dir };
}

// first time [s] at which the concentration at (b, s) reaches `level`, scanning in steps of dt
function arrival(tr, b, s, level, tEnd, dt = 1e-3) {
  for (let t = 0; t <= tEnd; t += dt) if (tr.concentrationAt(b, s, t) >= level) return t;
  return Infinity;
}

// contrast volume [m^3] that crosses (b, s) in [0, tEnd]: the integral of c Q dt
function volumeThrough(tr, b, s, tEnd, dt = 2e-3) {
  const Q = tr.branches[b].Q;
  let v = 0;
  for (let t = dt / 2; t < tEnd; t += dt) v += tr.concentrationAt(b, s, t) * Q * dt;
  return v;
}

const ML = 1e-6; // [m^3]

for (const dispersion of [0, 0.1]) {
  test(`straight tube: the front arrives at distance / mean velocity within 5 % (dispersion ${dispersion})`, () => {
    // R = 5 mm, Q = 5 mL/s: mean velocity u = Q / (pi R^2) = 63.7 mm/s
    const R = 0.005;
    const Q = 5 * ML;
    const u = Q / (Math.PI * R * R);
    const tr = new ContrastTransport([tube({ length: 0.25, r: R, Q })], { dispersion });
    const inj = tr.inject({ branch: 0, arc: 0.01, t: 0, volume: 5 * ML, rate: 2 * ML });
    assert.ok(Math.abs(inj.c0 - 0.4) < 1e-12, `plug concentration ${inj.c0} = rate / flow = 0.4`);
    assert.ok(Math.abs(inj.duration - 2.5) < 1e-12);
    for (const x of [0.03, 0.08, 0.15, 0.22]) {
      const expected = (x - 0.01) / u;
      const got = arrival(tr, 0, x, inj.c0 / 2, 10);
      const err = Math.abs(got - expected) / expected;
      assert.ok(err < 0.05, `arrival at ${x} m: ${got.toFixed(3)} s, plug flow ${expected.toFixed(3)} s (error ${(100 * err).toFixed(2)} %)`);
      assert.ok(Math.abs(tr.transitTime(0, 0.01, 0, x) - expected) / expected < 1e-9, 'transitTime is the plug-flow time');
    }
    // upstream of the tip stays clear; the bolus washes out behind its tail
    assert.equal(tr.concentrationAt(0, 0.005, 1.0), 0);
    const tail = (0.15 - 0.01) / u + inj.duration;
    assert.ok(tr.concentrationAt(0, 0.15, tail + 0.5 + 6 * dispersion * (tail - inj.duration)) < 0.01, 'washed out after the tail passed');
    assert.ok(tr.concentrationAt(0, 0.15, tail - 0.5) > 0.9 * inj.c0, 'plateau at the plug concentration');
  });
}

test('flow against point order: the bolus runs toward the branch start', () => {
  const R = 0.004;
  const Q = 3 * ML;
  const u = Q / (Math.PI * R * R);
  const tr = new ContrastTransport([tube({ length: 0.2, r: R, Q, dir: -1 })]);
  const inj = tr.inject({ branch: 0, arc: 0.18, t: 1.0, volume: 3 * ML, rate: 1 * ML });
  const expected = 1.0 + (0.18 - 0.05) / u;
  const got = arrival(tr, 0, 0.05, inj.c0 / 2, 10);
  assert.ok(Math.abs(got - expected) / (expected - 1) < 0.05, `arrival ${got} s, expected ${expected} s`);
  assert.equal(tr.concentrationAt(0, 0.19, 2.0), 0, 'nothing upstream (toward the end)');
});

test('tapering tube: transit time is swept volume / flow', () => {
  // radius 6 mm -> 3 mm over 0.2 m: the plug speeds up; t = integral of pi r(s)^2 ds / Q
  const r = (s) => 0.006 - 0.015 * s;
  const Q = 4 * ML;
  const tr = new ContrastTransport([tube({ length: 0.2, r, Q, dz: 0.001 })], { dispersion: 0 });
  const inj = tr.inject({ branch: 0, arc: 0, t: 0, volume: 4 * ML, rate: 2 * ML });
  // closed form: pi/Q * integral_0^x (a - b s)^2 ds = pi/Q * (a^3 - (a - b x)^3) / (3 b)
  const x = 0.18;
  const expected = (Math.PI / Q) * (0.006 ** 3 - r(x) ** 3) / (3 * 0.015);
  const got = arrival(tr, 0, x, inj.c0 / 2, 20);
  assert.ok(Math.abs(got - expected) / expected < 0.01, `arrival ${got} s, closed form ${expected} s`);
});

// a Y: parent 0 (r 6 mm), children 1 and 2 leaving at its end with the Murray split by r^3
function murrayY() {
  const r0 = 0.006;
  const r1 = 0.0045;
  const r2 = 0.003;
  const Q0 = 10 * ML;
  const Q1 = (Q0 * r1 ** 3) / (r1 ** 3 + r2 ** 3);
  const Q2 = Q0 - Q1;
  return {
    Q0, Q1, Q2, r0, r1, r2,
    branches: [
      tube({ length: 0.1, r: r0, Q: Q0 }),
      tube({ z0: 0.1, x: 0, length: 0.08, r: r1, Q: Q1, parent: 0, pa: 0.1 }),
      tube({ z0: 0.1, x: 0.0001, length: 0.06, r: r2, Q: Q2, parent: 0, pa: 0.1 }),
    ],
  };
}

test('branch split: each child carries the contrast volume of its flow share (Murray split)', () => {
  const y = murrayY();
  const tr = new ContrastTransport(y.branches);
  const V = 4 * ML;
  const inj = tr.inject({ branch: 0, arc: 0.02, t: 0, volume: V, rate: 4 * ML });
  const tEnd = 12;
  const v1 = volumeThrough(tr, 1, 0.04, tEnd);
  const v2 = volumeThrough(tr, 2, 0.03, tEnd);
  const share1 = y.r1 ** 3 / (y.r1 ** 3 + y.r2 ** 3); // Murray: Q ~ r^3
  assert.ok(Math.abs(v1 / V - share1) < 0.02, `child 1: ${(v1 / V).toFixed(4)} of the bolus, flow share ${share1.toFixed(4)}`);
  assert.ok(Math.abs(v2 / V - (1 - share1)) < 0.02, `child 2: ${(v2 / V).toFixed(4)} of the bolus, flow share ${(1 - share1).toFixed(4)}`);
  assert.ok(Math.abs((v1 + v2) / V - 1) < 0.02, `conserved: ${((v1 + v2) / V).toFixed(4)} of the bolus`);
  // a split does not dilute: both children see the plug concentration
  const t1 = tr.transitTime(0, 0.02, 1, 0.04);
  const t2 = tr.transitTime(0, 0.02, 2, 0.03);
  assert.ok(tr.concentrationAt(1, 0.04, t1 + inj.duration / 2) > 0.95 * inj.c0);
  assert.ok(tr.concentrationAt(2, 0.03, t2 + inj.duration / 2) > 0.95 * inj.c0);
  // arrival in each child: parent remainder + child length at each one's own mean velocity
  const u0 = y.Q0 / (Math.PI * y.r0 ** 2);
  const u2 = y.Q2 / (Math.PI * y.r2 ** 2);
  const expected2 = 0.08 / u0 + 0.03 / u2;
  const got2 = arrival(tr, 2, 0.03, inj.c0 / 2, 10);
  assert.ok(Math.abs(got2 - expected2) / expected2 < 0.05, `child 2 arrival ${got2} s, plug flow ${expected2} s`);
});

test('flows that join dilute the bolus by their flow ratio', () => {
  // two inflows A (Q 2) and B (Q 6) entering the root's end, the root draining both toward its
  // start (flow direction -1, as the access branch of the aortic-arch phantom)
  const QA = 2 * ML;
  const QB = 6 * ML;
  const tr = new ContrastTransport([
    tube({ length: 0.1, r: 0.005, Q: QA + QB, dir: -1 }),
    tube({ z0: 0.1, length: 0.05, r: 0.003, Q: QA, dir: -1, parent: 0, pa: 0.1 }),
    tube({ z0: 0.1, x: 0.0001, length: 0.05, r: 0.004, Q: QB, dir: -1, parent: 0, pa: 0.1 }),
  ]);
  const inj = tr.inject({ branch: 1, arc: 0.04, t: 0, volume: 2 * ML, rate: 1 * ML });
  const T = tr.transitTime(1, 0.04, 0, 0.05);
  assert.ok(Number.isFinite(T), 'the root is downstream of A');
  const c = tr.concentrationAt(0, 0.05, T + inj.duration / 2);
  assert.ok(Math.abs(c - (inj.c0 * QA) / (QA + QB)) < 0.01 * inj.c0, `root concentration ${c}, expected ${(inj.c0 * QA) / (QA + QB)}`);
  assert.equal(tr.concentrationAt(2, 0.02, T + 1), 0, 'B is upstream: stays clear');
  const v = volumeThrough(tr, 0, 0.05, 10);
  assert.ok(Math.abs(v / (2 * ML) - 1) < 0.02, `all of the bolus leaves through the root (${(v / (2 * ML)).toFixed(4)})`);
});

test('segment concentrations (what the view draws) follow the same transport', () => {
  const R = 0.005;
  const Q = 5 * ML;
  const u = Q / (Math.PI * R * R);
  const tr = new ContrastTransport([tube({ length: 0.2, r: R, Q })], { dispersion: 0 });
  tr.inject({ branch: 0, arc: 0, t: 0, volume: 10 * ML, rate: 2 * ML });
  const t = 0.1 / u; // the front is at 0.1 m
  const c = tr.segmentConcentrations(t);
  // segments are 2 mm; the one whose midpoint is 2 mm behind the front is filled, 2 mm ahead empty
  assert.ok(c[48] > 0.39 && c[51] === 0, `c[48] = ${c[48]}, c[51] = ${c[51]}`);
  assert.ok(tr.active(t));
  assert.ok(!tr.active(1000));
  assert.equal(tr.segmentConcentrations(1000).reduce((a, b) => a + b, 0), 0);
});

test('no flow: nothing is carried downstream; opacity grows with concentration and diameter', () => {
  const tr = new ContrastTransport([tube({ length: 0.1, r: 0.004, Q: 0 })]);
  const inj = tr.inject({ branch: 0, arc: 0.05, t: 0, volume: ML, rate: ML });
  assert.equal(inj.paths.length, 0);
  assert.equal(tr.concentrationAt(0, 0.08, 1), 0);
  assert.equal(opacity(0, 0.02), 0);
  assert.ok(opacity(0.1, 0.025) > 0.85 && opacity(0.1, 0.025) < 0.9);
  assert.ok(opacity(0.1, 0.005) < opacity(0.1, 0.025));
  assert.equal(tr.inject({ branch: 0, arc: 0, t: 0, volume: 0, rate: ML }), null);
});
