// X-ray operation and dose/contrast accounting (docs/training-view.md, "Fluoroscopy as operated"
// and "Dose and contrast accounting"): the pedal and pulse schedule, cine runs, the exposed field
// after collimation, and a dose-area-product PROXY. No DOM: node --test runs it.

/** Pulse rates of pulsed fluoroscopy [pulses/s]. */
export const PULSE_RATES = [7.5, 15, 30];
/** Cine acquisition frame rate [frames/s]. */
export const CINE_RATE = 15;

// ---- the dose proxy's constants (assumed typical orders of magnitude, not calibrated) ----------
/** Reference field diameter [m]: the per-pulse kerma below holds at this field. */
export const D_REF = 0.3;
/** Air kerma per fluoroscopy pulse at the reference field [mGy] (about 15 mGy/min at 15 p/s). */
export const K_PULSE = 0.017;
/** A cine frame costs this many fluoroscopy pulses (cine is acquired at a higher dose). */
export const CINE_FACTOR = 10;
/** The whole-scene overview counts as this detector field diameter [m]. */
export const D_OVERVIEW = 0.48;

/** Share [0, 1] of the round field left open by an iris of radius `iris` (fraction of the
 *  field radius, 0..1] and a pair of parallel shutters at +-`shutter` (fraction of the field
 *  radius from the centre, 0..1]: the area of a disc of radius r clipped to |x| <= a, over pi. */
export function exposedFraction(iris = 1, shutter = 1) {
  const r = Math.min(1, Math.max(0, iris));
  const a = Math.min(1, Math.max(0, shutter));
  if (r <= 0 || a <= 0) return 0;
  if (a >= r) return r * r;
  return (2 * (a * Math.sqrt(r * r - a * a) + r * r * Math.asin(a / r))) / Math.PI;
}

/** Accumulates what the session's imaging cost. Field: { diameter [m], iris, shutter }. */
export class DoseCounter {
  constructor() {
    this.reset();
  }

  reset() {
    this.fluoroTime = 0; // [s] with the fluoroscopy pedal pressed
    this.cineTime = 0; // [s] with the cine pedal pressed
    this.pulses = 0; // fluoroscopy pulses
    this.cineFrames = 0;
    this.cineRuns = 0;
    this.dap = 0; // [mGy cm^2] proxy
    this.kerma = 0; // [mGy] proxy of the reference-point air kerma
    this.contrast = 0; // [m^3] contrast injected
    this.injections = 0;
  }

  /** Dose of one exposure of `kind` ('fluoro' | 'cine') through `field`. */
  static pulseDose(kind, field) {
    const d = Math.max(0.05, field.diameter);
    // electronic magnification: the same detector dose over a smaller field needs (D_REF/d)^2
    const k = K_PULSE * (kind === 'cine' ? CINE_FACTOR : 1) * (D_REF / d) ** 2; // [mGy]
    const area = Math.PI * (50 * d) ** 2 * exposedFraction(field.iris, field.shutter); // [cm^2]
    return { kerma: k, dap: k * area };
  }

  addPulse(kind, field) {
    const { kerma, dap } = DoseCounter.pulseDose(kind, field);
    if (kind === 'cine') this.cineFrames += 1;
    else this.pulses += 1;
    this.kerma += kerma;
    this.dap += dap;
  }

  /** An injection of `volume` [m^3]. */
  addContrast(volume) {
    if (!(volume > 0)) return;
    this.contrast += volume;
    this.injections += 1;
  }

  /** The fields handed to the session metrics (units in the names). */
  metrics() {
    return {
      fluoro_time_s: this.fluoroTime,
      fluoro_pulses: this.pulses,
      cine_runs: this.cineRuns,
      cine_frames: this.cineFrames,
      cine_time_s: this.cineTime,
      dap_proxy_mGy_cm2: this.dap,
      air_kerma_proxy_mGy: this.kerma,
      contrast_volume_mL: this.contrast * 1e6,
      contrast_injections: this.injections,
    };
  }
}

/** Imaging metrics' names, units and meaning (for the page's tables and the downloads). */
export const IMAGING_FIELDS = [
  ['fluoro_time_s', 's', 'Fluoroscopy time', 'time with the fluoroscopy pedal pressed'],
  ['fluoro_pulses', '', 'Fluoroscopy pulses', 'X-ray pulses of pulsed fluoroscopy'],
  ['cine_runs', '', 'Cine runs', 'acquisitions (one per press of the cine pedal)'],
  ['cine_frames', '', 'Cine frames', 'frames acquired in all runs'],
  ['cine_time_s', 's', 'Cine time', 'time with the cine pedal pressed'],
  ['dap_proxy_mGy_cm2', 'mGy cm²', 'Dose-area product (proxy)', 'pulses x field area, not a dosimetric quantity'],
  ['air_kerma_proxy_mGy', 'mGy', 'Air kerma (proxy)', 'pulses x magnification, not a dosimetric quantity'],
  ['contrast_volume_mL', 'mL', 'Contrast volume', 'contrast injected'],
  ['contrast_injections', '', 'Injections', 'number of injections'],
];

/** Report rows [label, value, note] of the imaging fields of metrics `m` (the server's, which
 *  carries what the page reported; IMAGING_FIELDS' order). */
export function imagingReportRows(m) {
  return IMAGING_FIELDS.map(([key, unit, label, note]) => {
    const v = Number(m?.[key]);
    let text = '\u2014';
    if (Number.isFinite(v)) text = !unit ? String(Math.round(v)) : `${v.toFixed(key.startsWith('dap') ? 0 : 1)} ${unit}`;
    return [label, text, note];
  });
}

/**
 * The pedals and the pulse schedule. Pressing a pedal fires a pulse at once and then one every
 * 1/rate s while it is held; releasing it stops the pulses (the monitor holds the last image).
 * Cine takes precedence over fluoroscopy while both are held. Times [s] on one clock.
 */
export class XrayControl {
  constructor(dose = new DoseCounter()) {
    this.dose = dose;
    this.rate = 15; // [pulses/s] fluoroscopy
    this.fluoroDown = false;
    this.cineDown = false;
    this.kind = null; // 'fluoro' | 'cine' | null: what is exposing now
    this.start = 0; // [s] start of the exposure
    this.k = 0; // pulses of this exposure so far
    this.next = 0; // [s] time of the next pulse
    this.last = -Infinity; // [s] time of the last pulse
    this.since = 0; // [s] accounting of the pedal time up to here
    this.pending = 0; // pulses fired since the last advance() by a pedal change
    this.field = { diameter: D_REF, iris: 1, shutter: 1 }; // the field of the latest advance()
  }

  /** Starts the counters again at time t (a new scene: reset or another scenario): what was
   *  exposed up to t is accounted and then forgotten; a pedal still held goes on exposing, and a
   *  cine run in progress counts as the first of the new counters. */
  resetCounters(t) {
    // (the pulses stay pending for the monitor: the next advance() still draws them)
    this.pending = this.advance(t);
    this.dose.reset();
    if (this.cineDown) this.dose.cineRuns = 1;
  }

  /** Counts the pulses and the pedal time up to time t without taking the pulses from the
   *  monitor (the next advance() still reports them), so that a report between two animation
   *  frames has pulses and time of the same moment. */
  sync(t) {
    this.pending += this.fire(t);
    this.accountTime(t);
  }

  setRate(r) {
    if (PULSE_RATES.includes(r)) this.rate = r;
  }

  get beamOn() {
    return this.kind !== null;
  }

  /** Presses or releases a pedal ('fluoro' | 'cine') at time t. */
  pedal(which, down, t) {
    // the pulses of the exposure so far, up to (not including) t
    this.pending += this.fire(t, false);
    this.accountTime(t);
    if (which === 'cine') {
      if (down && !this.cineDown) this.dose.cineRuns += 1;
      this.cineDown = down;
    } else {
      this.fluoroDown = down;
    }
    const kind = this.cineDown ? 'cine' : this.fluoroDown ? 'fluoro' : null;
    if (kind !== this.kind) {
      this.kind = kind;
      this.start = t; // a new exposure starts with a pulse, then one every 1/rate
      this.k = 0;
      this.next = t;
    }
  }

  accountTime(t) {
    // never backwards: an animation frame's time can be older than a sync() made before it
    if (!(t > this.since)) return;
    const dt = t - this.since;
    if (this.kind === 'cine') this.dose.cineTime += dt;
    else if (this.kind === 'fluoro') this.dose.fluoroTime += dt;
    this.since = t;
  }

  /** Advances to time t: counts the pulses due in (last call, t] through `field` and returns
   *  how many there were (0: the image stays as it is). */
  advance(t, field) {
    if (field) this.field = field;
    this.accountTime(t);
    const n = this.pending + this.fire(t);
    this.pending = 0;
    return n;
  }

  // counts the pulses due up to time t (inclusive: at t too)
  fire(t, inclusive = true) {
    if (!this.kind) return 0;
    const rate = this.kind === 'cine' ? CINE_RATE : this.rate;
    const field = this.field;
    let n = 0;
    while (inclusive ? this.next <= t + 1e-9 : this.next < t - 1e-9) {
      this.dose.addPulse(this.kind, field);
      this.last = this.next;
      this.k += 1;
      this.next = this.start + this.k / rate;
      ++n;
    }
    return n;
  }
}
