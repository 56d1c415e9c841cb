// Unit test of the task panel's pure helpers (web/src/task.js) and the page's metrics downloads
// (web/src/protocol.js), in node without a browser. Exit 0 pass, 1 fail.
import assert from 'node:assert/strict';

import { metricsCsv, metricsJson } from '../../web/src/protocol.js';
import { addMetricsSource, pointAlong, targetMarker, taskReportRows, taskStateLabel, withPageMetrics } from '../../web/src/task.js';

let failed = 0;
function test(name, f) {
  try {
    f();
    console.log(`ok   ${name}`);
  } catch (e) {
    failed += 1;
    console.log(`FAIL ${name}: ${e.message}`);
  }
}

// a branch along x: 0, 10, 30 mm
const branch = { name: 'left-subclavian', points: [0, 0, 0, 0.01, 0, 0, 0.03, 0, 0], radius: [0.004, 0.003, 0.002] };

test('pointAlong interpolates by arc length and clamps at the end', () => {
  assert.deepEqual(pointAlong(branch, 0.005), [0.005, 0, 0]);
  assert.deepEqual(pointAlong(branch, 0.02), [0.02, 0, 0]);
  assert.deepEqual(pointAlong(branch, 0.05), [0.03, 0, 0]);
  assert.equal(pointAlong(null, 0.01), null);
});

test('targetMarker: position, nearest radius and tangent of the target', () => {
  const t = targetMarker({ target_branch_index: 0, target_depth: 0.011 }, [branch]);
  assert.ok(Math.abs(t.position[0] - 0.011) < 1e-12);
  assert.equal(t.radius, 0.003);
  assert.deepEqual(t.tangent.map((c) => Math.round(c * 1e9) / 1e9), [1, 0, 0]);
});

test('task state labels', () => {
  assert.deepEqual(taskStateLabel('succeeded'), ['COMPLETED', 'pill-ok']);
  assert.deepEqual(taskStateLabel('timed-out'), ['TIME OUT', 'pill-bad']);
  assert.deepEqual(taskStateLabel(undefined), ['NO TASK', 'pill-idle']);
});

const metrics = {
  procedure_time_s: 20, task_state: 'succeeded', time_to_target_s: 12.5, task_completed_s: 13.5,
  milestones: [{ branch: 'a', time_s: 0.001 }, { branch: 'left-subclavian', time_s: null }],
  wall_force_limit_N: 0.5, wall_force_exceedances: 2, wall_force_exceedance_time_s: 0.25, peak_wall_force_N: 0.9,
  exceedance_spots: [{ branch_index: 0, arc_length_m: 0.012, position_m: [0, 0, 0], peak_N: 0.9, duration_s: 0.2 }],
  buckling_events: 1, prolapse_events: 0, hand_path_length_m: 0.64, total_rotation_rad: Math.PI,
  fluoro_time_s: 3.5, fluoro_pulses: 53, cine_runs: 0, cine_frames: 0, cine_time_s: 0,
  dap_proxy_mGy_cm2: 812.5, air_kerma_proxy_mGy: 1.5, contrast_volume_mL: null, contrast_injections: 0,
};

test('report rows: task, milestones, exceedances with where; no imaging rows (their own table)', () => {
  const task = { name: 'LSA', target_branch: 'left-subclavian', target_depth: 0.03, tolerance: 0.01, hold_time: 1, time_allowed: 120 };
  const rows = taskReportRows(task, metrics, [branch]);
  const get = (label) => rows.find((r) => r[0] === label)?.[1];
  assert.equal(get('Task'), 'LSA: completed');
  assert.equal(get('Time to target'), '0:12.5');
  assert.equal(get('\u2003reached Left subclavian'), 'not reached');
  assert.equal(get('Wall force above 0.50 N'), '2 \u00d7, 0.25 s');
  assert.equal(get('\u2003where'), 'Left subclavian 12 mm');
  assert.equal(get('Buckling / prolapse'), '1 / 0');
  assert.equal(get('Hand path / rotation'), '640 mm / 180\u00b0');
  for (const label of ['Fluoroscopy time', 'Dose proxy (DAP)', 'Contrast volume']) assert.equal(get(label), undefined);
  // without a task: no task rows
  assert.equal(taskReportRows(null, metrics, [branch]).find((r) => r[0] === 'Task'), undefined);
});

test('page metric sources fill the fluoroscopy and contrast fields, and only those', () => {
  addMetricsSource(() => ({ fluoro_time_s: 42.5, contrast_volume_mL: 12, procedure_time_s: -1 }));
  addMetricsSource(() => { throw new Error('a broken module'); });
  const m = withPageMetrics(metrics);
  assert.equal(m.fluoro_time_s, 42.5);
  assert.equal(m.contrast_volume_mL, 12);
  assert.equal(m.fluoro_pulses, 53); // not given by the source: the server's value
  assert.equal(m.procedure_time_s, 20);
  assert.equal(metrics.fluoro_time_s, 3.5);  // the server's object is left alone
});

test('downloads: CSV columns as the server writes them, JSON with the lists', () => {
  const csv = metricsCsv(withPageMetrics(metrics), 'say "hi"').trim().split('\n');
  const cols = csv[0].split(',');
  assert.equal(cols.length, 29);
  assert.equal(cols[0], 'scenario');
  assert.equal(cols[28], 'milestones');
  assert.deepEqual(cols.slice(19, 28), ['fluoro_time_s', 'fluoro_pulses', 'cine_runs', 'cine_frames', 'cine_time_s', 'dap_proxy_mGy_cm2', 'air_kerma_proxy_mGy', 'contrast_volume_mL', 'contrast_injections']);
  assert.ok(csv[1].startsWith('"say ""hi""",20,'));
  assert.ok(csv[1].endsWith(',"a=0.001;left-subclavian="'));
  assert.ok(csv[1].includes(',"succeeded",12.5,13.5,0.5,2,0.25,0.9,1,0,0.64,'));
  assert.ok(csv[1].includes(',42.5,53,0,0,0,812.5,1.5,12,0,'), csv[1]);
  const j = JSON.parse(metricsJson(metrics, 'x'));
  assert.equal(j.exceedance_spots.length, 1);
  assert.equal(j.tip_events, null);
  assert.equal(j.scenario, 'x');
});

console.log(failed ? `FAILED: ${failed}` : 'PASS');
process.exit(failed ? 1 : 0);
