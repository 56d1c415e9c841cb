// Live force plots (uPlot): the four component forces, and the resultant ones (sum, fused,
// proximal reaction, and the force commanded to the device) with the safe-limit lines, over the
// last 10 s. With an instrument set each instrument keeps its own history and the plots show
// the driven one (docs/training-view.md "Instrument sets").
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';

export const WINDOW_S = 10;

export const COMPONENTS = [
  { key: 'f_collision', label: 'collision', stroke: '#ff7a6b' },
  { key: 'f_friction', label: 'friction', stroke: '#ffc857' },
  { key: 'f_blood', label: 'blood flow', stroke: '#4cc9f0' },
  { key: 'f_viscous', label: 'viscous', stroke: '#b79cff' },
];
export const RESULTANTS = [
  { key: 'f_sum', label: 'sum of components', stroke: '#9aa8b6', dash: [6, 4] },
  { key: 'f_fused', label: 'fused (eq. 12)', stroke: '#2ee6a6' },
  { key: 'f_proximal', label: 'proximal reaction', stroke: '#c9d3dd', width: 1.4 },
  { key: 'force_command', label: 'commanded (hand)', stroke: '#ffffff', width: 2.2 },
];

const AXIS = { stroke: '#8795a4', grid: { stroke: '#1b2530', width: 1 }, ticks: { stroke: '#26323f', width: 1 }, font: '11px system-ui, sans-serif' };

class ForcePlot {
  constructor(host, series, withThreshold) {
    this.host = host;
    this.series = series;
    this.bufs = [{ t: [], y: series.map(() => []) }]; // per instrument
    this.shown = 0;
    this.threshold = 0.5;
    this.tNow = 0;
    const self = this;
    const opts = {
      width: Math.max(200, host.clientWidth),
      height: Math.max(100, host.clientHeight - 30),
      pxAlign: 0,
      cursor: { drag: { x: false, y: false }, points: { size: 5 } },
      legend: { live: true },
      scales: {
        x: { time: false, range: () => [self.tNow - WINDOW_S, self.tNow] },
        y: { range: (u, lo, hi) => [Math.min(lo, -0.02, withThreshold ? -0.05 : 0), Math.max(hi, 0.1, withThreshold ? self.threshold * 1.15 : 0)] },
      },
      axes: [
        { ...AXIS, values: (u, splits) => splits.map((v) => `${(v - self.tNow).toFixed(0)} s`) },
        { ...AXIS, size: 52, values: (u, splits) => splits.map((v) => v.toFixed(2)) },
      ],
      series: [
        { label: 't', value: (u, v) => (v == null ? '' : `${(v - self.tNow).toFixed(1)} s`) },
        ...series.map((s) => ({
          label: s.label, stroke: s.stroke, width: s.width ?? 1.5, dash: s.dash, points: { show: false },
          // the value under the cursor, or the newest one when the cursor is away
          value: (u, v, si) => {
            const y = v ?? u.data[si][u.data[si].length - 1];
            return y == null ? '\u2014' : `${y.toFixed(3)} N`;
          },
        })),
      ],
      hooks: withThreshold ? { draw: [(u) => self.drawThreshold(u)] } : {},
    };
    this.plot = new uPlot(opts, [[], ...series.map(() => [])], host);
    new ResizeObserver(() => this.plot.setSize({ width: Math.max(200, host.clientWidth), height: Math.max(100, host.clientHeight - 30) })).observe(host);
  }

  // dashed lines at +/- the safe limit
  drawThreshold(u) {
    const ctx = u.ctx;
    ctx.save();
    ctx.strokeStyle = 'rgba(255,77,79,0.85)';
    ctx.setLineDash([5, 5]);
    ctx.lineWidth = 1.2 * devicePixelRatio;
    for (const yv of [this.threshold, -this.threshold]) {
      const y = u.valToPos(yv, 'y', true);
      if (y < u.bbox.top || y > u.bbox.top + u.bbox.height) continue;
      ctx.beginPath();
      ctx.moveTo(u.bbox.left, y);
      ctx.lineTo(u.bbox.left + u.bbox.width, y);
      ctx.stroke();
    }
    ctx.restore();
  }

  // the shown instrument's history
  // (an instrument without a history yet, e.g. right after a new scene: the first one's)
  get t() {
    return (this.bufs[this.shown] ?? this.bufs[0]).t;
  }

  get y() {
    return (this.bufs[this.shown] ?? this.bufs[0]).y;
  }

  /** Appends the values of `s` (a state frame, or one instrument of it) to instrument k's
   *  history. */
  push(s, k = 0) {
    while (this.bufs.length <= k) this.bufs.push({ t: [], y: this.series.map(() => []) });
    const b = this.bufs[k];
    // time went back: a reset or a new scenario
    if (b.t.length && s.t < b.t[b.t.length - 1]) this.clear();
    b.t.push(s.t);
    this.series.forEach((ser, i) => b.y[i].push(Number.isFinite(s[ser.key]) ? s[ser.key] : null));
    while (b.t.length && b.t[0] < s.t - WINDOW_S - 0.5) {
      b.t.shift();
      for (const a of b.y) a.shift();
    }
    this.tNow = s.t;
    if (Number.isFinite(s.force_threshold)) this.threshold = s.force_threshold;
  }

  clear() {
    this.bufs = [{ t: [], y: this.series.map(() => []) }];
  }

  redraw() {
    this.plot.setData([this.t, ...this.y]);
    this.host.dataset.points = String(this.t.length);
  }
}

export class Plots {
  constructor(componentsHost, resultantHost) {
    this.components = new ForcePlot(componentsHost, COMPONENTS, false);
    this.resultant = new ForcePlot(resultantHost, RESULTANTS, true);
    this.points = 0;
  }

  push(s) {
    if (s.instruments?.length > 1) {
      // a set: every instrument's history, the driven one shown
      s.instruments.forEach((ins, k) => {
        this.components.push(ins, k);
        this.resultant.push(ins, k);
      });
      this.components.shown = s.driven;
      this.resultant.shown = s.driven;
    } else {
      this.components.push(s);
      this.resultant.push(s);
      this.components.shown = 0;
      this.resultant.shown = 0;
    }
    ++this.points;
  }

  redraw() {
    this.components.redraw();
    this.resultant.redraw();
  }
}
