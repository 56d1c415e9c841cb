// Contrast transport along the centreline tree (docs/training-view.md, "Contrast"): an injection at
// the catheter tip releases a bolus that travels downstream with the local mean blood velocity
// (plug flow: transit time = swept volume / flow), keeps its concentration where the flow splits,
// is diluted where flows join, and washes out once its tail has passed. No DOM: node --test runs it.
//
// Units: SI throughout (m, m^3, m^3/s, s); concentration is the contrast's volume fraction [-].

/** Iodine attenuation per unit concentration and path length [1/m]: a vessel of diameter d
 *  filled at concentration c transmits exp(-MU * c * d). Chosen so that a 25 mm aorta at the
 *  10 % of a 10 mL/s injection is dark (transmission 0.13), not measured. */
export const MU = 800;

/** Opacity [0, 1] of a vessel of diameter d [m] at contrast volume fraction c. */
export function opacity(c, d) {
  return 1 - Math.exp(-MU * Math.max(0, c) * Math.max(0, d));
}

// erf, Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7)
function erf(x) {
  const s = x < 0 ? -1 : 1;
  const a = Math.abs(x);
  const t = 1 / (1 + 0.3275911 * a);
  const y = 1 - ((((1.061405429 * t - 1.453152027) * t + 1.421413741) * t - 0.284496736) * t + 0.254829592) * t * Math.exp(-a * a);
  return s * y;
}

// a rectangular pulse of length D [s] that started tau [s] ago, smoothed by a Gaussian of
// standard deviation sigma [s] (sigma = 0: the sharp plug)
function pulse(tau, D, sigma) {
  if (!(sigma > 0)) return tau >= 0 && tau < D ? 1 : 0;
  const k = 1 / (Math.SQRT2 * sigma);
  return 0.5 * (erf(tau * k) - erf((tau - D) * k));
}

const JOIN_TOL = 1e-4; // [m] attachment points closer than this are one junction

export class ContrastTransport {
  /**
   * @param branches the scene message's branches: points [x,y,z,... m], radius [m per point],
   *   parent, parent_arc_length [m], flow_rate [m^3/s], flow_direction (+1 / -1)
   * @param options.dispersion the bolus edges' spread as a fraction of the transit time [-]
   *   (standard deviation of the Gaussian that smooths the plug; 0 = sharp plug flow)
   */
  constructor(branches, { dispersion = 0.1 } = {}) {
    this.dispersion = dispersion;
    this.injections = [];
    this.branches = branches.map((b, index) => {
      const n = Math.floor((b.points?.length ?? 0) / 3);
      const arc = new Float64Array(n);
      const vol = new Float64Array(n); // [m^3] lumen volume from the first point
      const r = Float64Array.from({ length: n }, (_, i) => Number(b.radius?.[i]) || 0);
      for (let i = 1; i < n; ++i) {
        const dx = b.points[3 * i] - b.points[3 * i - 3];
        const dy = b.points[3 * i + 1] - b.points[3 * i - 2];
        const dz = b.points[3 * i + 2] - b.points[3 * i - 1];
        const ds = Math.hypot(dx, dy, dz);
        arc[i] = arc[i - 1] + ds;
        // truncated cone
        vol[i] = vol[i - 1] + (Math.PI / 3) * ds * (r[i - 1] * r[i - 1] + r[i - 1] * r[i] + r[i] * r[i]);
      }
      const Q = Number.isFinite(b.flow_rate) && b.flow_rate > 0 ? b.flow_rate : 0;
      return { index, n, arc, vol, r, L: n ? arc[n - 1] : 0, Q, dir: b.flow_direction === -1 ? -1 : 1,
        parent: Number.isInteger(b.parent) ? b.parent : -1, pa: Number(b.parent_arc_length) || 0, stations: [] };
    });
    // segments in branch order (the renderers draw them)
    this.segOffset = [];
    let nSeg = 0;
    for (const b of this.branches) {
      this.segOffset.push(nSeg);
      nSeg += Math.max(0, b.n - 1);
    }
    this.nSeg = nSeg;
    this.buildGraph();
  }

  // junction nodes: every branch's ends and the points where children leave it; each branch is
  // cut there into pieces (edges) that carry its flow in its flow direction
  buildGraph() {
    const nodes = [];
    const newNode = () => {
      nodes.push({ in: [], out: [] });
      return nodes.length - 1;
    };
    const station = (b, s) => {
      for (const st of b.stations) if (Math.abs(st.s - s) < JOIN_TOL) return st.node;
      const node = newNode();
      b.stations.push({ s, node });
      return node;
    };
    for (const b of this.branches) {
      if (b.n < 2) continue;
      station(b, 0);
      station(b, b.L);
    }
    for (const c of this.branches) {
      if (c.n < 2 || c.parent < 0 || c.parent >= this.branches.length || c.parent === c.index) continue;
      const p = this.branches[c.parent];
      if (p.n < 2) continue;
      const at = station(p, Math.min(p.L, Math.max(0, c.pa)));
      // the child's start is that junction
      const own = c.stations.find((st) => st.s === 0);
      own.node = at;
    }
    this.edges = [];
    for (const b of this.branches) {
      b.stations.sort((x, y) => x.s - y.s);
      b.edges = [];
      for (let i = 0; i + 1 < b.stations.length; ++i) {
        const a = b.stations[i];
        const z = b.stations[i + 1];
        const e = { branch: b.index, s0: a.s, s1: z.s, from: b.dir > 0 ? a.node : z.node, to: b.dir > 0 ? z.node : a.node, Q: b.Q };
        this.edges.push(e);
        b.edges.push(e);
        if (e.Q > 0) {
          nodes[e.from].out.push(e);
          nodes[e.to].in.push(e);
        }
      }
    }
    this.nodes = nodes;
  }

  /** Lumen volume [m^3] of branch b from its first point to arc length s [m]. */
  volumeTo(b, s) {
    const br = this.branches[b];
    if (br.n < 2) return 0;
    const x = Math.min(br.L, Math.max(0, s));
    let i = 1;
    while (i < br.n - 1 && br.arc[i] < x) ++i;
    const ds = br.arc[i] - br.arc[i - 1];
    const u = ds > 0 ? (x - br.arc[i - 1]) / ds : 0;
    const r0 = br.r[i - 1];
    const dr = br.r[i] - r0;
    return br.vol[i - 1] + Math.PI * ds * (r0 * r0 * u + r0 * dr * u * u + (dr * dr * u * u * u) / 3);
  }

  /** Mean blood velocity [m/s] in branch b at arc s: Q / (pi r^2). */
  meanVelocity(b, s) {
    const br = this.branches[b];
    let i = 1;
    while (i < br.n - 1 && br.arc[i] < s) ++i;
    const ds = br.arc[i] - br.arc[i - 1];
    const u = ds > 0 ? Math.min(1, Math.max(0, (s - br.arc[i - 1]) / ds)) : 0;
    const r = br.r[i - 1] + u * (br.r[i] - br.r[i - 1]);
    return br.Q / (Math.PI * r * r);
  }

  // the paths from (branch, s) downstream: pieces of edges with the delay at their upstream
  // end [s] and the share k of the source's concentration that reaches them (dilution at joins)
  paths(branch, s) {
    const out = [];
    const br = this.branches[branch];
    if (!br || br.n < 2 || !(br.Q > 0)) return out;
    const x = Math.min(br.L, Math.max(0, s));
    const e0 = br.edges.find((e) => x >= e.s0 - 1e-12 && x <= e.s1 + 1e-12);
    if (!e0) return out;
    const stack = [];
    const push = (e, sFrom, T0, k) => {
      const sEnd = this.branches[e.branch].dir > 0 ? e.s1 : e.s0;
      out.push({ branch: e.branch, s0: Math.min(sFrom, sEnd), s1: Math.max(sFrom, sEnd), V0: this.volumeTo(e.branch, sFrom), T0, k, Q: e.Q });
      const T1 = T0 + Math.abs(this.volumeTo(e.branch, sEnd) - this.volumeTo(e.branch, sFrom)) / e.Q;
      stack.push({ node: e.to, T: T1, k, Qarr: e.Q });
    };
    push(e0, x, 0, 1);
    let guard = 0;
    while (stack.length && ++guard < 10000) {
      const { node, T, k, Qarr } = stack.pop();
      const nd = this.nodes[node];
      const Qin = nd.in.reduce((a, e) => a + e.Q, 0);
      if (!(Qin > 0) || k < 1e-6) continue;
      const k2 = (k * Qarr) / Qin;
      for (const e of nd.out) {
        const sStart = this.branches[e.branch].dir > 0 ? e.s0 : e.s1;
        push(e, sStart, T, k2);
      }
    }
    return out;
  }

  /**
   * Starts an injection at the catheter tip.
   * @param branch, arc where the tip is (branch index, arc length [m] along it)
   * @param t [s] the page clock at the start
   * @param volume [m^3], rate [m^3/s]
   * @returns the injection: c0 (the plug's volume fraction), duration [s]
   */
  inject({ branch, arc, t, volume, rate }) {
    const br = this.branches[branch];
    if (!br || !(volume > 0) || !(rate > 0)) return null;
    const Q = br.Q;
    // the injected stream replaces blood up to the local flow; faster would reflux (not modelled)
    const c0 = Q > 0 ? Math.min(1, rate / Q) : 1;
    const inj = { branch, arc, t, volume, rate, c0, duration: volume / rate, paths: this.paths(branch, arc) };
    // per segment (midpoint) delay and share, for the renderers
    inj.delay = new Float64Array(this.nSeg).fill(Infinity);
    inj.share = new Float32Array(this.nSeg);
    let tMax = 0;
    for (const p of inj.paths) {
      const b = this.branches[p.branch];
      const off = this.segOffset[p.branch];
      for (let i = 0; i + 1 < b.n; ++i) {
        const mid = 0.5 * (b.arc[i] + b.arc[i + 1]);
        let sm = mid;
        if (b.arc[i + 1] < p.s0 - 1e-12 || b.arc[i] > p.s1 + 1e-12) continue;
        sm = Math.min(p.s1, Math.max(p.s0, mid));
        const T = p.T0 + Math.abs(this.volumeTo(p.branch, sm) - p.V0) / p.Q;
        const j = off + i;
        if (T < inj.delay[j]) inj.delay[j] = T;
        inj.share[j] = Math.min(1, inj.share[j] + p.k);
        tMax = Math.max(tMax, T);
      }
    }
    // gone once the tail has passed the farthest outlet, edges included
    inj.until = t + inj.duration + tMax * (1 + 5 * this.dispersion) + 0.5;
    this.injections.push(inj);
    return inj;
  }

  /** Plug-flow transit time [s] from (fromBranch, fromArc) to (branch, arc); Infinity when it is
   *  not downstream. */
  transitTime(fromBranch, fromArc, branch, arc) {
    let best = Infinity;
    for (const p of this.paths(fromBranch, fromArc)) {
      if (p.branch !== branch || arc < p.s0 - 1e-9 || arc > p.s1 + 1e-9) continue;
      best = Math.min(best, p.T0 + Math.abs(this.volumeTo(branch, arc) - p.V0) / p.Q);
    }
    return best;
  }

  /** Contrast volume fraction [-] at (branch, arc) at page time t [s]. */
  concentrationAt(branch, arc, t) {
    let c = 0;
    for (const inj of this.injections) {
      for (const p of inj.paths) {
        if (p.branch !== branch || arc < p.s0 - 1e-9 || arc > p.s1 + 1e-9) continue;
        const T = p.T0 + Math.abs(this.volumeTo(branch, arc) - p.V0) / p.Q;
        c += inj.c0 * p.k * pulse(t - inj.t - T, inj.duration, this.dispersion * T);
      }
    }
    return Math.min(1, c);
  }

  /** Concentration [-] at every segment's midpoint (branch order, see segOffset), into out. */
  segmentConcentrations(t, out = new Float32Array(this.nSeg)) {
    out.fill(0);
    this.injections = this.injections.filter((inj) => t < inj.until);
    for (const inj of this.injections) {
      const tau0 = t - inj.t;
      for (let j = 0; j < this.nSeg; ++j) {
        const T = inj.delay[j];
        if (T === Infinity || tau0 < T * (1 - 5 * this.dispersion) - 1e-9) continue;
        out[j] += inj.c0 * inj.share[j] * pulse(tau0 - T, inj.duration, this.dispersion * T);
      }
    }
    for (let j = 0; j < this.nSeg; ++j) if (out[j] > 1) out[j] = 1;
    return out;
  }

  /** True while some contrast is still in the tree at time t [s]. */
  active(t) {
    return this.injections.some((inj) => t < inj.until);
  }

  /** Radius [m] at a segment's midpoint (j in segment order). */
  segmentRadius(j) {
    let b = 0;
    while (b + 1 < this.branches.length && this.segOffset[b + 1] <= j) ++b;
    const i = j - this.segOffset[b];
    return 0.5 * (this.branches[b].r[i] + this.branches[b].r[i + 1]);
  }
}
