// Decoding of the server's messages (docs/training-view.md, "Messages"). The binary state frame
// mirrors include/angioforce/web/protocol.hpp; its f64 field names come from the server's hello
// so that the order is defined in one place.

export const STATE_MAGIC = 0x31534641; // "AFS1"
export const PROTOCOL_VERSION = 1;
const SCALARS_AT = 72;

export const RUN_STATES = ['running', 'paused', 'stopped'];
export const LINK_STATES = ['virtual', 'handshake', 'connected', 'link-lost'];

export const FLAG_FORCE_WARNING = 1;
export const FLAG_EXCESSIVE_DEFORMATION = 2;
export const FLAG_NON_FINITE = 4;
export const FLAG_INPUT_REJECTED = 8;
export const FLAG_INSTRUMENT_SET = 16;

// the per-instrument names of an instrument set's part (the server's hello says them too)
export const DEFAULT_INSTRUMENT_SCALARS = [
  'insertion', 'rotation', 'tip_x', 'tip_y', 'tip_z',
  'f_collision', 'f_friction', 'f_blood', 'f_viscous', 'f_sum', 'f_fused', 'f_proximal',
  'torque_proximal', 'max_deformation', 'insertion_speed', 'tip_arc_length',
  'force_command', 'torque_command', 'f_device',
];

// the names the server sent in its hello; this default matches protocol version 1
export const DEFAULT_SCALARS = [
  't', 'insertion', 'rotation', 'tip_x', 'tip_y', 'tip_z',
  'f_collision', 'f_friction', 'f_blood', 'f_viscous', 'f_sum', 'f_fused', 'f_proximal',
  'torque_proximal', 'max_deformation', 'insertion_speed', 'tip_arc_length',
  'w_collision', 'w_friction', 'w_blood', 'w_viscous',
  'force_command', 'torque_command', 'force_threshold',
  'period_p50', 'period_p99', 'period_p999', 'period_max',
  'compute_p50', 'compute_p99', 'compute_p999', 'compute_max',
];

/** Decodes one binary state frame; throws Error naming the problem. */
export function decodeState(buffer, scalars = DEFAULT_SCALARS, instrumentScalars = DEFAULT_INSTRUMENT_SCALARS) {
  const headerBytes = SCALARS_AT + 8 * scalars.length;
  if (buffer.byteLength < headerBytes) throw new Error(`state frame of ${buffer.byteLength} bytes is too short`);
  const dv = new DataView(buffer);
  if (dv.getUint32(0, true) !== STATE_MAGIC) throw new Error('state frame: bad magic');
  const version = dv.getUint16(4, true);
  if (version !== PROTOCOL_VERSION) throw new Error(`state frame: version ${version} not supported`);
  const nNodes = dv.getUint32(8, true);
  const flags = dv.getUint32(12, true);
  const nodesEnd = headerBytes + 16 * nNodes;
  const set = (flags & FLAG_INSTRUMENT_SET) !== 0;
  const perInstrument = 16 + 8 * instrumentScalars.length;
  const nSet = set && buffer.byteLength >= nodesEnd + 8 ? dv.getUint32(nodesEnd, true) : 0;
  if (set ? nSet < 2 || nSet > 3 || buffer.byteLength !== nodesEnd + 8 + nSet * perInstrument : buffer.byteLength !== nodesEnd) {
    throw new Error('state frame: size does not match n_nodes');
  }
  const s = {
    link: LINK_STATES[dv.getUint8(6)] ?? 'unknown',
    run: RUN_STATES[dv.getUint8(7)] ?? 'unknown',
    nNodes,
    flags,
    forceWarning: (flags & FLAG_FORCE_WARNING) !== 0,
    excessiveDeformation: (flags & FLAG_EXCESSIVE_DEFORMATION) !== 0,
    tick: Number(dv.getBigUint64(16, true)),
    sceneGeneration: Number(dv.getBigUint64(24, true)),
    framesDropped: Number(dv.getBigUint64(32, true)),
    deformationEvents: Number(dv.getBigUint64(40, true)),
    loopTicks: Number(dv.getBigUint64(48, true)),
    overruns: Number(dv.getBigUint64(56, true)),
    contacts: dv.getInt32(64, true),
    tipBranch: dv.getInt32(68, true),
  };
  for (let i = 0; i < scalars.length; ++i) s[scalars[i]] = dv.getFloat64(SCALARS_AT + 8 * i, true);
  // node positions [m] and per-node contact force [N]: views into a copy, 4-byte aligned
  const body = buffer.slice(headerBytes);
  s.x = new Float32Array(body, 0, 3 * nNodes);
  s.contactForce = new Float32Array(body, 12 * nNodes, nNodes);
  // every instrument (docs/training-view.md "Instrument sets"): one, or the set's part
  s.driven = 0;
  s.instruments = [{ index: 0, firstNode: 0, nNodes, x: s.x, contactForce: s.contactForce, contacts: s.contacts, tipBranch: s.tipBranch, t: s.t, force_threshold: s.force_threshold }];
  for (const k of instrumentScalars) if (k in s) s.instruments[0][k] = s[k];
  if (nSet > 0) {
    s.driven = dv.getUint32(nodesEnd + 4, true);
    s.instruments = [];
    for (let k = 0, at = nodesEnd + 8; k < nSet; ++k, at += perInstrument) {
      const first = dv.getUint32(at, true);
      const n = dv.getUint32(at + 4, true);
      if (first + n > nNodes) throw new Error('state frame: an instrument\'s nodes lie outside the frame');
      const ins = {
        index: k, firstNode: first, nNodes: n,
        x: s.x.subarray(3 * first, 3 * (first + n)), contactForce: s.contactForce.subarray(first, first + n),
        contacts: dv.getInt32(at + 8, true), tipBranch: dv.getInt32(at + 12, true),
        t: s.t, force_threshold: s.force_threshold,
      };
      for (let i = 0; i < instrumentScalars.length; ++i) ins[instrumentScalars[i]] = dv.getFloat64(at + 16 + 8 * i, true);
      s.instruments.push(ins);
    }
  }
  return s;
}

/** Page -> server messages (validated strictly by the server). */
export const msg = {
  command: (type) => JSON.stringify({ type }),
  scenario: (name) => JSON.stringify({ type: 'scenario', name }),
  keys: (k) => JSON.stringify({ type: 'keys', push: k.push, pull: k.pull, ccw: k.ccw, cw: k.cw }),
  /** The X-ray and contrast totals (`DoseCounter.metrics()`, IMAGING_KEYS) for the scene of
   *  `generation`; non-finite or negative values are sent as 0 (the server refuses them). */
  imaging: (generation, m) => {
    const o = { type: 'imaging', generation };
    for (const k of IMAGING_KEYS) {
      const v = Number(m?.[k]);
      o[k] = Number.isFinite(v) && v > 0 ? (IMAGING_COUNTS.has(k) ? Math.round(v) : v) : 0;
    }
    return JSON.stringify(o);
  },
  instrument: (index) => JSON.stringify({ type: 'instrument', index }),
};

/** The imaging fields the page measures and the server keeps (dose.js IMAGING_FIELDS), in the
 *  order of the downloads' columns; those in IMAGING_COUNTS are integers. */
export const IMAGING_KEYS = [
  'fluoro_time_s', 'fluoro_pulses', 'cine_runs', 'cine_frames', 'cine_time_s',
  'dap_proxy_mGy_cm2', 'air_kerma_proxy_mGy', 'contrast_volume_mL', 'contrast_injections',
];
const IMAGING_COUNTS = new Set(['fluoro_pulses', 'cine_runs', 'cine_frames', 'contrast_injections']);

/** Metrics as the downloadable JSON and CSV (same fields and CSV columns as GET
 *  /api/metrics[.csv]; the page's own fields filled in). The JSON also holds the lists
 *  (milestones, exceedance_spots, tip_events); the CSV gives milestones as "branch=time;...". */
export const METRIC_FIELDS = [
  'procedure_time_s', 'tip_path_length_m', 'max_proximal_force_N', 'mean_proximal_force_N',
  'time_above_threshold_s', 'wall_contacts', 'excessive_deformation_events', 'task_state',
  'time_to_target_s', 'task_completed_s', 'wall_force_limit_N', 'wall_force_exceedances',
  'wall_force_exceedance_time_s', 'peak_wall_force_N', 'buckling_events', 'prolapse_events',
  'hand_path_length_m', 'total_rotation_rad', ...IMAGING_KEYS, 'milestones',
];
const METRIC_LISTS = ['exceedance_spots', 'tip_events'];

export function metricsJson(m, scenario) {
  const o = {};
  for (const k of [...METRIC_FIELDS, ...METRIC_LISTS]) o[k] = m[k] ?? null;
  o.scenario = scenario;
  return JSON.stringify(o, null, 2) + '\n';
}

const quote = (x) => `"${String(x).replaceAll('"', '""')}"`;

function csvField(v) {
  if (v === null || v === undefined) return '';
  if (typeof v === 'string') return quote(v);
  if (Array.isArray(v)) return quote(v.map((e) => `${e.branch ?? ''}=${Number.isFinite(e.time_s) ? e.time_s : ''}`).join(';'));
  return String(v);
}

export function metricsCsv(m, scenario) {
  const row = METRIC_FIELDS.map((k) => csvField(m[k]));
  return `scenario,${METRIC_FIELDS.join(',')}\n${quote(scenario)},${row.join(',')}\n`;
}
