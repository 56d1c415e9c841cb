// The training view: connects to the server's WebSocket, decodes the stream, and drives the
// 3D view, the fluoroscopy view, the plots, the readouts and the controls.
import './style.css';

import { clock, fmt, prettyName } from './format.js';
import { Fluoro, setupFluoroControls } from './fluoro.js';
import { InstrumentPanel, instrumentForKey, instrumentHooks, instrumentLabel } from './instruments.js';
import { craLabel, laoLabel } from './patient.js';
import { Plots } from './plots.js';
import { DEFAULT_INSTRUMENT_SCALARS, DEFAULT_SCALARS, decodeState, metricsCsv, metricsJson, msg } from './protocol.js';
import { Scene3D } from './scene3d.js';
import { TaskPanel, targetMarker, taskReportRows, withPageMetrics } from './task.js';

const $ = (id) => document.getElementById(id);
const DEG = 180 / Math.PI;
const WEIGHT_NAMES = [['w_collision', 'collision', '#ff7a6b'], ['w_friction', 'friction', '#ffc857'], ['w_blood', 'blood flow', '#4cc9f0'], ['w_viscous', 'viscous', '#b79cff']];

const app = {
  ws: null,
  connected: false,
  scalars: DEFAULT_SCALARS,
  instrumentScalars: DEFAULT_INSTRUMENT_SCALARS,
  scenarios: [],
  scene: null,
  state: null,
  fresh: false,
  metrics: null,
  run: null,
  keys: { push: false, pull: false, ccw: false, cw: false },
  stateFrames: 0,
  serverErrors: 0,
  reportShown: false,
  stopRequested: false,
  deformUntil: 0,
  lastDom: 0,
  lastPlot: 0,
  lastRender: 0,
  retry: 500,
};
// read-only hooks for the end-to-end test (tests/web/e2e.mjs)
window.__af = {
  get stateFrames() { return app.stateFrames; },
  get plotPoints() { return plots.resultant.t.length; },
  get insertionMm() { return app.state ? app.state.insertion * 1000 : NaN; },
  get run() { return app.run; },
  get serverErrors() { return app.serverErrors; },
  get connected() { return app.connected; },
  get timing() { return { ...timing }; },
  get xray() { return fluoro.hooks(); },
  get fluoroView() { return fluoro; },
  get metrics() { return app.metrics; },
  get task() { return app.scene?.task ?? null; },
  get spotsShown() { return view3d.spots.count; },
  // an instrument set: the engine's numbers per instrument and what the views drew
  get instruments() { return instrumentHooks(app.state); },
  get driven() { return app.state?.driven ?? 0; },
  get drawn3d() { return view3d.set.hooks(); },
  get xrayTips() { return fluoro.instrumentTips ?? []; },
};

// worst duration of each part of the page [ms] (read by the browser test)
const timing = {};
function timed(name, f) {
  const t0 = performance.now();
  f();
  timing[name] = Math.max(timing[name] ?? 0, performance.now() - t0);
}

const view3d = new Scene3D($('canvas3d'));
const fluoro = new Fluoro($('fluoro-canvas'), $('fluoro-host'));
const fluoroControls = setupFluoroControls(fluoro, send); // pedals, contrast, collimation, dose
const plots = new Plots($('plot-components'), $('plot-resultant'));
const taskPanel = new TaskPanel($('card-force'));
const instrumentPanel = new InstrumentPanel($('card-instruments'), (k) => send(msg.instrument(k)));
buildWeights();

// ---- connection --------------------------------------------------------------------------

function connect() {
  const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
  ws.binaryType = 'arraybuffer';
  app.ws = ws;
  setConn('connecting', 'pill-wait');
  ws.onopen = () => {
    app.connected = true;
    app.retry = 500;
    setConn('live', 'pill-ok');
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data === 'string') onText(ev.data);
    else onState(ev.data);
  };
  ws.onclose = () => {
    app.connected = false;
    releaseKeys(false);
    // after Stop, the server going away is the end of the session, not a failure
    if (app.stopRequested && app.run !== 'stopped') {
      app.run = 'stopped';
      updateButtons();
      showReport();
    }
    setConn(app.run === 'stopped' ? 'session ended' : 'offline', app.run === 'stopped' ? 'pill-idle' : 'pill-bad');
    // reconnect while the session may still be alive
    if (app.run !== 'stopped') setTimeout(connect, app.retry);
    app.retry = Math.min(5000, app.retry * 2);
  };
}

function send(text) {
  if (app.ws && app.ws.readyState === WebSocket.OPEN) {
    app.ws.send(text);
    return true;
  }
  return false;
}

function onText(text) {
  let m;
  try {
    m = JSON.parse(text);
  } catch {
    return;
  }
  switch (m.type) {
    case 'hello':
      app.scenarios = m.scenarios ?? [];
      if (Array.isArray(m.state_scalars)) app.scalars = m.state_scalars;
      if (Array.isArray(m.instrument_scalars)) app.instrumentScalars = m.instrument_scalars;
      fillScenarios();
      break;
    case 'scene':
      app.scene = m;
      timed('scene3d', () => view3d.setScene(m));
      timed('fluoroScene', () => fluoro.setScene(m));
      taskPanel.setScene(m);
      instrumentPanel.setScene(m);
      view3d.setMarkers(targetMarker(m.task, m.branches), [], 1);
      plots.components.clear();
      plots.resultant.clear();
      fillScenarios();
      break;
    case 'metrics':
      app.metrics = withPageMetrics(m.metrics);
      showLiveMetrics(app.metrics);
      taskPanel.update(app.metrics);
      view3d.setMarkers(targetMarker(app.scene?.task, app.scene?.branches), app.metrics.exceedance_spots, app.metrics.wall_force_limit_N);
      if (m.run === 'stopped') {
        // the session is over (also sent when the server shuts down)
        app.run = 'stopped';
        updateButtons();
        showReport();
      }
      break;
    case 'error':
      app.serverErrors += 1;
      toast(`Server refused a message: ${m.message}`);
      break;
    case 'ack':
      if (!m.queued) toast(`"${m.command}" was not taken: the session is busy, try again`);
      break;
    default:
      break;
  }
}

function onState(buffer) {
  let s;
  try {
    s = decodeState(buffer, app.scalars, app.instrumentScalars);
  } catch (e) {
    toast(`Bad state frame: ${e.message}`);
    return;
  }
  app.state = s;
  app.fresh = true;
  app.stateFrames += 1;
  if (s.excessiveDeformation) app.deformUntil = performance.now() + 1500;
  plots.push(s);
  if (s.run !== app.run) {
    app.run = s.run;
    updateButtons();
    if (s.run === 'stopped' && app.metrics) showReport();
  }
}

// ---- readouts ----------------------------------------------------------------------------

function setConn(text, cls) {
  const el = $('conn');
  el.textContent = text;
  el.className = `pill ${cls}`;
}

function fillScenarios() {
  const sel = $('scenario');
  const names = app.scenarios.length ? app.scenarios : app.scene ? [app.scene.scenario] : [];
  if (sel.options.length !== names.length || [...sel.options].some((o, i) => o.value !== names[i])) {
    sel.replaceChildren(...names.map((n) => new Option(n, n)));
  }
  if (app.scene) sel.value = app.scene.scenario;
}

function buildWeights() {
  const host = $('weights');
  host.replaceChildren(...WEIGHT_NAMES.map(([key, label, color]) => {
    const row = document.createElement('div');
    row.className = 'weight';
    row.innerHTML = `<span class="w-name"></span><span class="w-bar"><i></i></span><span class="w-val">0.000</span>`;
    row.querySelector('.w-name').textContent = label;
    row.querySelector('i').style.background = color;
    row.dataset.key = key;
    return row;
  }));
}

const RUN_PILL = { running: ['RUNNING', 'pill-ok'], paused: ['PAUSED', 'pill-wait'], stopped: ['STOPPED', 'pill-idle'] };
const LINK_PILL = { virtual: ['VIRTUAL', 'pill-info'], handshake: ['HANDSHAKE', 'pill-wait'], connected: ['CONNECTED', 'pill-ok'], 'link-lost': ['LINK LOST', 'pill-bad'] };

function updateDom(s) {
  const [runText, runCls] = RUN_PILL[s.run] ?? ['\u2014', ''];
  $('run-state').textContent = runText;
  $('run-state').className = `pill ${runCls}`;
  const [linkText, linkCls] = LINK_PILL[s.link] ?? ['\u2014', ''];
  $('link-state').textContent = linkText;
  $('link-state').className = `pill ${linkCls}`;
  $('clock').textContent = clock(s.t);

  // the force commanded to the device (what the hand feels) and its gauge against the safe
  // limit; the server's warning flag is computed from the same commanded force
  const f = s.force_command;
  const thr = Number.isFinite(s.force_threshold) && s.force_threshold > 0 ? s.force_threshold : 0.5;
  const full = 2 * thr;
  $('f-command').textContent = fmt(f, 3);
  const u = Math.min(1, Math.abs(f) / full);
  const fill = $('gauge-fill');
  fill.style.width = `${(100 * u).toFixed(1)}%`;
  fill.className = Math.abs(f) >= thr ? 'g-danger' : Math.abs(f) >= 0.7 * thr ? 'g-warn' : 'g-ok';
  $('gauge-threshold').style.left = '50%';
  $('threshold-label').textContent = `limit ${thr.toFixed(2)} N`;
  $('gauge-max').textContent = `${full.toFixed(1)} N`;
  $('scale-max').textContent = `${thr.toFixed(2)} N`;

  // warnings
  const deform = performance.now() < app.deformUntil;
  const lost = s.link === 'link-lost';
  $('warn-force').hidden = !s.forceWarning;
  $('warn-deform').hidden = !deform;
  $('warn-link').hidden = !lost;
  $('ok-msg').hidden = s.forceWarning || deform || lost;
  $('card-force').classList.toggle('danger', s.forceWarning);

  // motion (of the driven instrument of a set)
  instrumentPanel.update(s);
  $('m-instrument').textContent = instrumentPanel.active ? instrumentLabel(app.scene, s.driven) : '';
  $('plot-instrument').textContent = instrumentPanel.active ? instrumentLabel(app.scene, s.driven) : '';
  $('m-insertion').textContent = fmt(s.insertion * 1000, 1);
  $('m-speed').textContent = fmt(s.insertion_speed * 1000, 1);
  $('m-rotation').textContent = fmt(s.rotation * DEG, 0);
  $('m-contacts').textContent = String(s.contacts);
  const branch = app.scene?.branches?.[s.tipBranch];
  $('m-branch').textContent = branch ? prettyName(branch.name) : s.tipBranch >= 0 ? `branch ${s.tipBranch}` : 'in the sheath';
  $('m-arc').textContent = fmt(s.tip_arc_length * 1000, 1);
  $('m-arc-of').textContent = branch && Number.isFinite(branch.length) ? `of ${(branch.length * 1000).toFixed(0)} mm` : '';

  // fusion weights
  let sumW = 0;
  for (const row of $('weights').children) {
    const w = s[row.dataset.key];
    sumW += Number.isFinite(w) ? w : 0;
    row.querySelector('i').style.width = `${(100 * Math.max(0, Math.min(1, w))).toFixed(1)}%`;
    row.querySelector('.w-val').textContent = fmt(w, 3);
  }
  $('fused-label').textContent = `\u03a3 W = ${sumW.toFixed(2)}`;

  // keyboard card: only the virtual device follows the keys
  const virtual = s.link === 'virtual';
  $('card-keys').classList.toggle('disabled', !virtual);
  $('keys-note').textContent = virtual ? 'virtual device' : 'hardware device: keys off';

  // loop telemetry
  const us = (v) => (Number.isFinite(v) ? `${(v * 1e6).toFixed(0)} \u00b5s` : '\u2014');
  $('loop').textContent = `haptic loop \u00b7 ${s.loopTicks} ticks \u00b7 period p99 ${us(s.period_p99)} \u00b7 compute p99 ${us(s.compute_p99)} \u00b7 overruns ${s.overruns} \u00b7 stream ${app.stateFrames} frames`;
}

function showLiveMetrics(m) {
  $('s-time').textContent = `${fmt(m.procedure_time_s, 1)} s`;
  $('s-path').textContent = `${fmt(m.tip_path_length_m * 1000, 0)} mm`;
  $('s-max').textContent = `${fmt(m.max_proximal_force_N, 3)} N`;
  $('s-above').textContent = `${fmt(m.time_above_threshold_s, 1)} s`;
  $('s-contacts').textContent = String(m.wall_contacts ?? '\u2014');
  $('s-deform').textContent = String(m.excessive_deformation_events ?? '\u2014');
}

function updateButtons() {
  const run = app.run;
  $('btn-start').disabled = run === 'running' || run === 'stopped';
  $('btn-pause').disabled = run !== 'running';
  $('btn-reset').disabled = run === 'stopped';
  $('btn-stop').disabled = run === 'stopped';
  $('scenario').disabled = run === 'stopped';
  $('btn-report').hidden = run !== 'stopped';
}

// ---- session report ----------------------------------------------------------------------

function reportRows(m) {
  const thr = app.state?.force_threshold ?? 0.5;
  const pct = m.procedure_time_s > 0 ? ` (${((100 * m.time_above_threshold_s) / m.procedure_time_s).toFixed(0)} %)` : '';
  return [
    ['Procedure time', clock(m.procedure_time_s), 'time in the running state'],
    ['Tip path length', `${fmt(m.tip_path_length_m * 1000, 1)} mm`, 'distance the tip travelled'],
    ['Max proximal force', `${fmt(m.max_proximal_force_N, 3)} N`, 'largest force at the hand'],
    ['Mean proximal force', `${fmt(m.mean_proximal_force_N, 3)} N`, 'average over the procedure'],
    [`Time above ${thr.toFixed(2)} N`, `${fmt(m.time_above_threshold_s, 1)} s${pct}`, 'force over the safe limit'],
    ['Wall contacts', String(m.wall_contacts), 'times the instrument touched the wall'],
    ['Excessive-deformation events', String(m.excessive_deformation_events), 'wall pushed beyond its limit'],
    ...taskReportRows(app.scene?.task, m, app.scene?.branches),
  ];
}

function showReport() {
  if (!app.metrics || app.reportShown) return;
  app.reportShown = true;
  const table = $('report-table');
  table.replaceChildren(...reportRows(app.metrics).map(([k, v, note]) => {
    const tr = document.createElement('tr');
    for (const [text, cls] of [[k, 'r-k'], [v, 'r-v'], [note, 'r-note']]) {
      const td = document.createElement('td');
      td.className = cls;
      td.textContent = text;
      tr.appendChild(td);
    }
    return tr;
  }));
  const name = app.scene?.scenario ?? 'session';
  $('report-sub').textContent = `Scenario ${name} \u00b7 ${new Date().toLocaleString()}`;
  fluoroControls.fillReport(app.metrics);
  $('report').hidden = false;
  updateButtons();
}

function download(text, type, ext) {
  const name = app.scene?.scenario ?? 'session';
  const stamp = new Date().toISOString().slice(0, 19).replace(/[:T]/g, '-');
  const a = document.createElement('a');
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = `angioforce-${name}-${stamp}.${ext}`;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => {
    URL.revokeObjectURL(a.href);
    a.remove();
  }, 1000);
}

// ---- controls ----------------------------------------------------------------------------

$('btn-start').onclick = () => send(msg.command('start'));
$('btn-pause').onclick = () => send(msg.command('pause'));
$('btn-reset').onclick = () => send(msg.command('reset'));
$('btn-stop').onclick = () => {
  fluoroControls.report(); // the final X-ray and contrast totals into the session metrics
  app.stopRequested = send(msg.command('stop'));
};
$('scenario').onchange = (e) => send(msg.scenario(e.target.value));
$('report-close').onclick = () => { $('report').hidden = true; };
$('btn-report').onclick = () => {
  app.reportShown = false;
  showReport();
};
$('dl-json').onclick = () => app.metrics && download(metricsJson(app.metrics, app.scene?.scenario ?? ''), 'application/json', 'json');
$('dl-csv').onclick = () => app.metrics && download(metricsCsv(app.metrics, app.scene?.scenario ?? ''), 'text/csv', 'csv');
$('btn-fit').onclick = () => view3d.fit();
$('btn-follow').onclick = (e) => {
  view3d.follow = !view3d.follow;
  e.target.setAttribute('aria-pressed', String(view3d.follow));
  e.target.classList.toggle('active', view3d.follow);
};

function setAngles() {
  const lao = Number($('lao').value);
  const cra = Number($('cra').value);
  $('lao-label').textContent = laoLabel(lao);
  $('cra-label').textContent = craLabel(cra);
  fluoro.setAngles(lao, cra);
}
$('lao').oninput = setAngles;
$('cra').oninput = setAngles;
for (const b of document.querySelectorAll('[data-preset]')) {
  b.onclick = () => {
    const [lao, cra] = b.dataset.preset.split(',').map(Number);
    $('lao').value = String(lao);
    $('cra').value = String(cra);
    setAngles();
  };
}

// keyboard: arrow keys always drive the virtual device (held state, sent on change)
const KEYMAP = { ArrowUp: ['push', 'key-up'], ArrowDown: ['pull', 'key-down'], ArrowLeft: ['ccw', 'key-left'], ArrowRight: ['cw', 'key-right'] };
function setKey(code, down) {
  const [k, id] = KEYMAP[code];
  $(id).classList.toggle('down', down);
  if (app.keys[k] === down) return;
  app.keys[k] = down;
  if (app.state && app.state.link !== 'virtual') return;
  send(msg.keys(app.keys));
}
function releaseKeys(notify = true) {
  let changed = false;
  for (const code of Object.keys(KEYMAP)) {
    const [k, id] = KEYMAP[code];
    $(id).classList.remove('down');
    if (app.keys[k]) changed = true;
    app.keys[k] = false;
  }
  if (changed && notify) send(msg.keys(app.keys));
}
window.addEventListener('keydown', (e) => {
  // an instrument set: Tab (Shift+Tab) and 1/2/3 choose the driven instrument
  const pick = instrumentPanel.active && !e.repeat && !e.ctrlKey && !e.altKey && !e.metaKey ? instrumentForKey(e, app.scene.instruments.length, app.state?.driven ?? 0) : null;
  if (pick !== null && !(e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement)) {
    e.preventDefault();
    send(msg.instrument(pick));
    return;
  }
  if (!(e.code in KEYMAP) && !(e.key in KEYMAP)) return;
  e.preventDefault();
  setKey(KEYMAP[e.code] ? e.code : e.key, true);
}, { capture: true });
window.addEventListener('keyup', (e) => {
  if (!(e.code in KEYMAP) && !(e.key in KEYMAP)) return;
  e.preventDefault();
  setKey(KEYMAP[e.code] ? e.code : e.key, false);
}, { capture: true });
window.addEventListener('blur', () => releaseKeys());
document.addEventListener('visibilitychange', () => document.hidden && releaseKeys());

// ---- toasts ------------------------------------------------------------------------------

let toastTimer = 0;
function toast(text) {
  const el = $('toast');
  el.textContent = text;
  el.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { el.hidden = true; }, 4000);
}

// ---- frame loop --------------------------------------------------------------------------

function frame(now) {
  const s = app.state;
  if (s && app.fresh) {
    view3d.setState(s, s.force_threshold > 0 ? s.force_threshold : 0.5);
    fluoro.setState(s);
    app.fresh = false;
  }
  if (s && now - app.lastDom > 66) {
    updateDom(s);
    app.lastDom = now;
  }
  if (now - app.lastPlot > 50) {
    plots.redraw();
    app.lastPlot = now;
  }
  // the views at most 30 times a second: smooth enough, and kind to a shared machine
  if (now - app.lastRender > 32) {
    timed('render3d', () => view3d.render());
    app.lastRender = now;
  }
  // the fluoroscopy image changes only at X-ray pulses (fluoro.js)
  timed('renderFluoro', () => fluoro.tick(now));
  requestAnimationFrame(frame);
}

setAngles();
updateButtons();
connect();
requestAnimationFrame(frame);
