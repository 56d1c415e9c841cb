// The task panel (target, time left, state, milestones) and the procedure metrics the report
// shows beyond the basic ones (docs/training-view.md "Task" and "Session metrics"). The task
// logic runs in the engine (src/runtime/task.cpp); this module only shows what the metrics
// message says. Pure helpers are exported for tests without a browser.
import { clock, fmt, prettyName } from './format.js';
import { IMAGING_KEYS } from './protocol.js';

/** Metrics the page itself measures (the X-ray and contrast modules). The page reports them to
 *  the server (the "imaging" message), which carries them in its metrics; the page's own values
 *  fill them in between two reports. */
export const PAGE_METRIC_FIELDS = IMAGING_KEYS;

const sources = [];
/** A page module registers a function returning some of PAGE_METRIC_FIELDS (numbers); they are
 *  merged into every metrics message, the report and the downloads. */
export function addMetricsSource(fn) {
  sources.push(fn);
}

/** The server's metrics with the page's own fields filled in from the registered sources. */
export function withPageMetrics(m) {
  const o = { ...m };
  for (const f of sources) {
    let extra;
    try {
      extra = f();
    } catch {
      continue;
    }
    for (const k of PAGE_METRIC_FIELDS) if (Number.isFinite(extra?.[k])) o[k] = extra[k];
  }
  return o;
}

const STATE_TEXT = {
  'in-progress': ['IN PROGRESS', 'pill-info'],
  'in-target': ['IN TARGET \u2014 HOLD', 'pill-wait'],
  succeeded: ['COMPLETED', 'pill-ok'],
  'timed-out': ['TIME OUT', 'pill-bad'],
};

/** {text, cls} of the task state pill. */
export function taskStateLabel(state) {
  return STATE_TEXT[state] ?? ['NO TASK', 'pill-idle'];
}

/** Point [m] at `depth` [m] of arc length along a scene branch (flat xyz list), or null. */
export function pointAlong(branch, depth) {
  const p = branch?.points;
  if (!p || p.length < 6 || !Number.isFinite(depth)) return null;
  let s = 0;
  for (let i = 0; i + 5 < p.length; i += 3) {
    const d = Math.hypot(p[i + 3] - p[i], p[i + 4] - p[i + 1], p[i + 5] - p[i + 2]);
    if (s + d >= depth || i + 6 >= p.length) {
      const u = d > 0 ? Math.max(0, Math.min(1, (depth - s) / d)) : 0;
      return [0, 1, 2].map((k) => p[i + k] + u * (p[i + 3 + k] - p[i + k]));
    }
    s += d;
  }
  return null;
}

/** The target ring for the 3D view: position, lumen radius and tangent at the target depth. */
export function targetMarker(task, branches) {
  const b = branches?.[task?.target_branch_index];
  const p = pointAlong(b, task?.target_depth);
  if (!p) return null;
  const q = pointAlong(b, task.target_depth + 1e-3) ?? p;
  const r = pointAlong(b, task.target_depth - 1e-3) ?? p;
  const t = [0, 1, 2].map((k) => q[k] - r[k]);
  const n = Math.hypot(...t);
  // the radius at the nearest point
  let best = 0;
  let bestD = Infinity;
  for (let i = 0; i < (b.radius?.length ?? 0); ++i) {
    const d = Math.hypot(b.points[3 * i] - p[0], b.points[3 * i + 1] - p[1], b.points[3 * i + 2] - p[2]);
    if (d < bestD) {
      bestD = d;
      best = b.radius[i];
    }
  }
  return { position: p, radius: best, tangent: n > 0 ? t.map((c) => c / n) : [0, 0, 1] };
}

const branchName = (branches, i) => (branches?.[i] ? prettyName(branches[i].name) : i >= 0 ? `branch ${i}` : '\u2014');

/** Report rows [label, value, note] for the task and the procedure metrics (not the imaging). */
export function taskReportRows(task, m, branches) {
  const rows = [];
  const sec = (v, d = 1) => (Number.isFinite(v) ? `${fmt(v, d)} s` : '\u2014');
  if (task) {
    rows.push(['Task', `${task.name}: ${taskStateLabel(m.task_state)[0].toLowerCase()}`,
      `${prettyName(task.target_branch)} ${fmt(task.target_depth * 1000, 0)} \u00b1 ${fmt(task.tolerance * 1000, 0)} mm, hold ${fmt(task.hold_time, 1)} s, ${clock(task.time_allowed)} allowed`]);
    rows.push(['Time to target', Number.isFinite(m.time_to_target_s) ? clock(m.time_to_target_s) : 'not reached', 'running time until the tip entered the target for good']);
    for (const ms of m.milestones ?? []) {
      rows.push([`\u2003reached ${prettyName(ms.branch)}`, Number.isFinite(ms.time_s) ? clock(ms.time_s) : 'not reached', 'milestone on the path']);
    }
  }
  const lim = fmt(m.wall_force_limit_N, 2);
  rows.push([`Wall force above ${lim} N`, `${m.wall_force_exceedances ?? 0} \u00d7, ${sec(m.wall_force_exceedance_time_s, 2)}`, 'exceedances of the wall-force limit, total time']);
  rows.push(['Peak wall force', `${fmt(m.peak_wall_force_N, 3)} N`, 'largest contact force on the wall']);
  const spots = m.exceedance_spots ?? [];
  if (spots.length) {
    const where = spots.slice(0, 4).map((s) => `${branchName(branches, s.branch_index)} ${fmt(s.arc_length_m * 1000, 0)} mm`).join(', ');
    rows.push(['\u2003where', where + (spots.length > 4 ? ', \u2026' : ''), 'branch and distance along it (red marks on the 3D view)']);
  }
  rows.push(['Buckling / prolapse', `${m.buckling_events ?? 0} / ${m.prolapse_events ?? 0}`, 'tip stalled or fell back while pushing']);
  rows.push(['Hand path / rotation', `${fmt(m.hand_path_length_m * 1000, 0)} mm / ${fmt((m.total_rotation_rad * 180) / Math.PI, 0)}\u00b0`, 'insertion and rotation travelled at the hand']);
  // the X-ray and contrast fields have their own table (fluoro.js imagingReportRows)
  return rows;
}

/** The task card in the side panel, inserted after `after`. */
export class TaskPanel {
  constructor(after) {
    const card = document.createElement('div');
    card.className = 'card card-task';
    card.id = 'card-task';
    card.hidden = true;
    card.innerHTML = `<div class="card-title">Task <span id="task-state" class="pill pill-idle">NO TASK</span></div>
      <div class="task-name" id="task-name"></div>
      <div class="task-target" id="task-target"></div>
      <div class="task-bars"><span>time</span><span class="t-bar"><i id="task-time-bar"></i></span><b id="task-time">\u2014</b>
        <span>hold</span><span class="t-bar"><i id="task-hold-bar"></i></span><b id="task-hold">\u2014</b></div>
      <div class="task-dist">to target <b id="task-dist">\u2014</b> \u00b7 wall limit <b id="task-limit">\u2014</b> \u00b7 exceedances <b id="task-exc">0</b></div>
      <ol class="milestones" id="task-milestones"></ol>`;
    after.after(card);
    this.card = card;
    this.task = null;
    this.branches = [];
  }

  setScene(scene) {
    this.task = scene.task ?? null;
    this.branches = scene.branches ?? [];
    this.card.hidden = !this.task;
    if (!this.task) return;
    const t = this.task;
    this.card.querySelector('#task-name').textContent = t.name + (t.description ? ` \u2014 ${t.description}` : '');
    this.card.querySelector('#task-target').textContent =
      `Target: ${prettyName(t.target_branch)}, ${fmt(t.target_depth * 1000, 0)} \u00b1 ${fmt(t.tolerance * 1000, 0)} mm in, hold ${fmt(t.hold_time, 1)} s`;
    this.card.querySelector('#task-limit').textContent = `${fmt(t.wall_force_limit, 2)} N`;
    const ol = this.card.querySelector('#task-milestones');
    ol.replaceChildren(...(t.path ?? []).map((i) => {
      const li = document.createElement('li');
      li.innerHTML = '<span></span><b>\u2014</b>';
      li.firstChild.textContent = branchName(this.branches, i);
      return li;
    }));
    this.update({});
  }

  update(m) {
    if (!this.task) return;
    const t = this.task;
    const [text, cls] = taskStateLabel(m.task_state ?? 'in-progress');
    const pill = this.card.querySelector('#task-state');
    pill.textContent = text;
    pill.className = `pill ${cls}`;
    this.card.dataset.state = m.task_state ?? 'in-progress';
    const used = Number.isFinite(m.task_completed_s) ? m.task_completed_s : m.procedure_time_s ?? 0;
    const left = Math.max(0, t.time_allowed - used);
    this.card.querySelector('#task-time').textContent = clock(left);
    this.card.querySelector('#task-time-bar').style.width = `${(100 * Math.min(1, used / t.time_allowed)).toFixed(1)}%`;
    const hold = m.task_state === 'succeeded' ? t.hold_time : m.time_in_target_s ?? 0;
    this.card.querySelector('#task-hold').textContent = `${fmt(hold, 1)} s`;
    this.card.querySelector('#task-hold-bar').style.width = `${(100 * Math.min(1, hold / t.hold_time)).toFixed(1)}%`;
    const d = m.distance_to_target_m;
    this.card.querySelector('#task-dist').textContent = Number.isFinite(d) ? `${fmt(d * 1000, 0)} mm` : '\u2014';
    this.card.querySelector('#task-exc').textContent = String(m.wall_force_exceedances ?? 0);
    const items = this.card.querySelectorAll('#task-milestones li');
    (m.milestones ?? []).forEach((ms, k) => {
      if (!items[k]) return;
      items[k].classList.toggle('done', Number.isFinite(ms.time_s));
      items[k].querySelector('b').textContent = Number.isFinite(ms.time_s) ? clock(ms.time_s) : '\u2014';
    });
  }
}
