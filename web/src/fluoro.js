// The fluoroscopy view: an orthographic projection along the C-arm's beam, drawn like an X-ray
// monitor: grey noisy field in a round image intensifier, dark radiopaque instrument, vignette.
// Operated as in the lab (docs/training-view.md, "Fluoroscopy as operated"): the image is made
// only at X-ray pulses while a pedal is held and held (last-image hold) when it is released;
// collimation and field size; cine runs; the vessel is seen only where contrast is
// (contrast.js), and a DSA roadmap is captured from contrast frames. Canvas 2D (no WebGL).
import * as THREE from 'three';

import { ContrastTransport, opacity } from './contrast.js';
import { CINE_RATE, D_OVERVIEW, DoseCounter, XrayControl, imagingReportRows } from './dose.js';
import { MM, branchPoints } from './geometry.js';
import { drawXrayInstruments } from './instruments.js';
import { carmAxes, craLabel, laoLabel } from './patient.js';
import { msg } from './protocol.js';
import { addMetricsSource } from './task.js';

const CINE_MAX_FRAMES = 90; // frames kept of a run (the count goes on)
const CINE_WIDTH = 360; // [px] width of the kept frames
const ROADMAP_MIN = 0.15; // opacity a segment must reach in a contrast frame to enter the roadmap

// seeded generator (mulberry32): the field's texture is the same on every load
function rng(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

function makeCanvas(w, h) {
  const c = document.createElement('canvas');
  c.width = w;
  c.height = h;
  return c;
}

export class Fluoro {
  constructor(canvas, host) {
    this.canvas = canvas;
    this.host = host;
    this.ctx = canvas.getContext('2d');
    this.lao = 0;
    this.cra = 0;
    this.roadmap = true; // the trainee wants the roadmap shown (once there is one)
    this.branches = [];
    this.dose = new DoseCounter();
    this.xray = new XrayControl(this.dose);
    this.contrast = null; // ContrastTransport of the scene
    this.conc = null; // [-] contrast per segment at the last image
    this.segRadius = null; // [mm] per segment
    this.dsa = null; // { peak: Float32Array opacity per segment, lao, cra, fov }
    this.dsaLayer = null;
    this.iris = 1; // collimator iris radius, fraction of the field radius
    this.shutter = 1; // shutters' half gap, fraction of the field radius
    this.images = 0; // X-ray images made (one per render with pulses)
    this.lastImageAt = -Infinity; // [s] page clock of the latest image
    this.opacifiedAt = []; // per branch: page time [s] of the first image showing it opacified
    this.runs = []; // cine runs: { frames: [canvas], count }
    this.review = null; // { run, i, next } while a run is replayed
    this.blank = true; // nothing exposed yet in this scene
    this.center = new THREE.Vector3();
    this.extent = 100; // [mm] radius of the scene
    this.fov = 0; // [mm] field of view diameter; 0 = the whole scene
    this.pan = null; // [mm] centre of the field when it follows the tip
    this.radius = 0.45; // [mm] instrument radius
    this.state = null;
    this.frame = 0;
    this.random = rng(20261212);
    this.noise = [];
    this.layers = null;
    this.resize();
    new ResizeObserver(() => this.resize()).observe(host);
  }

  resize() {
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    const w = Math.max(64, Math.floor(this.host.clientWidth * dpr));
    const h = Math.max(64, Math.floor(this.host.clientHeight * dpr));
    if (w === this.canvas.width && h === this.canvas.height && this.layers) return;
    this.canvas.width = w;
    this.canvas.height = h;
    this.canvas.style.width = `${this.host.clientWidth}px`;
    this.canvas.style.height = `${this.host.clientHeight}px`;
    this.dpr = dpr;
    this.buildLayers();
    // a resized canvas is cleared: show the held image again (scaled), or the empty monitor
    if (this.held) this.ctx.drawImage(this.held, 0, 0, w, h);
    else this.drawBlank();
  }

  // static layers at the canvas size: tissue background, noise frames, vignette
  buildLayers() {
    const { width: w, height: h } = this.canvas;
    const cx = w / 2;
    const cy = h / 2;
    const R = 0.47 * Math.min(w, h);
    this.field = { cx, cy, R };

    // soft tissue: a grey field, brighter in the middle, with faint low-frequency blobs
    const tissue = makeCanvas(w, h);
    const t = tissue.getContext('2d');
    const g = t.createRadialGradient(cx, cy, 0, cx, cy, R);
    g.addColorStop(0, '#a3a7aa');
    g.addColorStop(1, '#7d8185');
    t.fillStyle = g;
    t.fillRect(0, 0, w, h);
    t.filter = `blur(${Math.round(R / 10)}px)`;
    for (let i = 0; i < 40; ++i) {
      const shade = Math.floor(110 + 60 * this.random());
      t.fillStyle = `rgba(${shade},${shade},${shade + 3},0.18)`;
      t.beginPath();
      t.ellipse(cx + (this.random() - 0.5) * 2 * R, cy + (this.random() - 0.5) * 2 * R,
        R * (0.08 + 0.25 * this.random()), R * (0.08 + 0.25 * this.random()), this.random() * Math.PI, 0, 2 * Math.PI);
      t.fill();
    }
    t.filter = 'none';

    // quantum mottle: a few noise frames cycled per render
    this.noise = [];
    const nw = Math.ceil(w / 2);
    const nh = Math.ceil(h / 2);
    for (let k = 0; k < 4; ++k) {
      const c = makeCanvas(nw, nh);
      const cx2 = c.getContext('2d');
      const img = cx2.createImageData(nw, nh);
      for (let i = 0; i < img.data.length; i += 4) {
        const v = Math.floor(255 * this.random());
        img.data[i] = v;
        img.data[i + 1] = v;
        img.data[i + 2] = v;
        img.data[i + 3] = 38;
      }
      cx2.putImageData(img, 0, 0);
      this.noise.push(c);
    }

    // vignette and the round intensifier mask
    const vig = makeCanvas(w, h);
    const v = vig.getContext('2d');
    const vg = v.createRadialGradient(cx, cy, R * 0.55, cx, cy, R);
    vg.addColorStop(0, 'rgba(0,0,0,0)');
    vg.addColorStop(1, 'rgba(0,0,0,0.62)');
    v.fillStyle = vg;
    v.fillRect(0, 0, w, h);
    v.fillStyle = '#000';
    v.beginPath();
    v.rect(0, 0, w, h);
    v.arc(cx, cy, R, 0, 2 * Math.PI, true);
    v.fill('evenodd');
    this.layers = { tissue, vig };
    this.dsaLayer = null;
  }

  setScene(scene) {
    // a reconnect resends the same scene: keep the held image, the bolus, the roadmap, the dose
    const key = `${scene.generation}|${scene.scenario}`;
    if (key === this.sceneKey) return;
    this.sceneKey = key;
    this.generation = scene.generation;
    // a new scene (reset, another scenario) is a new session: its metrics start at zero on the
    // server, and so do the dose and contrast counters and the cine runs
    if (this.hadScene) this.xray.resetCounters(performance.now() / 1000);
    this.hadScene = true;
    this.runs = [];
    this.review = null;
    this.branches = scene.branches.map((b) => ({ pts: branchPoints(b), r: b.radius.map((x) => x * MM) }));
    const box = new THREE.Box3();
    for (const b of this.branches) for (const p of b.pts) box.expandByPoint(p);
    if (box.isEmpty()) box.set(new THREE.Vector3(-50, -50, -50), new THREE.Vector3(50, 50, 50));
    box.getCenter(this.center);
    this.extent = Math.max(10, box.getSize(new THREE.Vector3()).length() / 2);
    this.radius = Math.max(0.35, (scene.instrument_radius || 0) * MM);
    this.instruments = scene.instruments?.length > 1 ? scene.instruments : null; // a set
    this.dsaLayer = null;
    this.sceneBranches = scene.branches; // as sent (the e2e test's own flow prediction reads them)
    this.contrast = new ContrastTransport(scene.branches);
    this.conc = new Float32Array(this.contrast.nSeg);
    this.segRadius = Float32Array.from({ length: this.contrast.nSeg }, (_, j) => this.contrast.segmentRadius(j) * MM);
    this.dsa = null;
    this.dsaLayer = null;
    this.opacifiedAt = scene.branches.map(() => null);
    this.held = null;
    this.blank = true;
    this.drawBlank();
    this.onchange?.();
  }

  /** Starts an injection at the instrument's tip: volume [mL], rate [mL/s]; t [s] page clock. */
  inject(volumeMl, rateMl, t) {
    const s = this.state;
    if (!this.contrast || !(volumeMl > 0) || !(rateMl > 0)) return null;
    const b = this.contrast.branches;
    let branch = s && s.tipBranch >= 0 && s.tipBranch < b.length ? s.tipBranch : 0;
    let arc = s && s.tipBranch >= 0 ? s.tip_arc_length : 0;
    if (!Number.isFinite(arc)) arc = 0;
    arc = Math.min(b[branch].L, Math.max(0, arc));
    this.dose.addContrast(volumeMl * 1e-6);
    const inj = this.contrast.inject({ branch, arc, t, volume: volumeMl * 1e-6, rate: rateMl * 1e-6 });
    this.onchange?.();
    return inj;
  }

  /** The field the dose is accounted for: detector diameter [m] and collimation. */
  doseField() {
    return { diameter: this.fov > 0 ? this.fov / MM : D_OVERVIEW, iris: this.iris, shutter: this.shutter };
  }

  setCollimation(iris, shutter) {
    this.iris = Math.min(1, Math.max(0.2, iris));
    this.shutter = Math.min(1, Math.max(0.1, shutter));
  }

  /** Presses or releases a pedal ('fluoro' | 'cine') at page time t [s]. */
  pedal(which, down, t) {
    const was = this.xray.cineDown;
    this.xray.pedal(which, down, t);
    if (which === 'cine' && down && !was) {
      this.runs.push({ frames: [], count: 0 });
      if (this.runs.length > 3) this.runs.shift();
    }
    if (down) this.review = null;
    if (!this.xray.beamOn) this.hold();
    this.onchange?.();
  }

  /** Replays the latest cine run on the monitor (stops at the next pedal press). */
  reviewRun() {
    const run = this.runs.at(-1);
    if (!run || !run.frames.length || this.xray.beamOn) return false;
    this.review = { run, i: 0, next: 0 };
    return true;
  }

  /** The roadmap can be shown: captured from a contrast frame at the current geometry. */
  get roadmapReady() {
    return !!this.dsa && this.dsa.lao === this.lao && this.dsa.cra === this.cra && this.dsa.fov === this.fov;
  }

  setAngles(lao, cra) {
    this.lao = lao;
    this.cra = cra;
    this.dsaLayer = null;
  }

  /** Field of view diameter [mm]; 0 shows the whole scene, otherwise the field follows the tip
   *  (re-centred in steps, as when the table is moved). */
  setFov(mm) {
    this.fov = mm;
    this.pan = null;
    this.dsaLayer = null;
  }

  setRoadmap(on) {
    this.roadmap = on;
  }

  // the empty monitor before the first exposure of a scene
  drawBlank() {
    if (!this.field || !this.blank) return;
    const ctx = this.ctx;
    const { width: w, height: h } = this.canvas;
    ctx.save();
    ctx.fillStyle = '#000';
    ctx.fillRect(0, 0, w, h);
    ctx.strokeStyle = 'rgba(120,130,140,0.35)';
    ctx.lineWidth = this.dpr;
    ctx.beginPath();
    ctx.arc(this.field.cx, this.field.cy, this.field.R, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.fillStyle = 'rgba(200,210,220,0.75)';
    ctx.font = `${Math.round(13 * this.dpr)}px ui-sans-serif, system-ui, sans-serif`;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText('No image \u2014 hold F (or the X-ray button) for fluoroscopy', this.field.cx, this.field.cy);
    ctx.restore();
  }

  /**
   * Called every animation frame with the page clock now [ms]: makes a new image when X-ray
   * pulses fell due since the last call, replays a cine run, or leaves the held image alone.
   */
  tick(now) {
    const t = now / 1000;
    const pulses = this.xray.advance(t, this.doseField());
    if (pulses > 0) {
      this.render(t);
      this.images += 1;
      this.lastImageAt = t;
      this.blank = false;
      if (this.xray.kind === 'cine') this.keepCineFrame(pulses);
      if (!this.xray.beamOn) this.hold();
      return true;
    }
    if (this.review && t >= this.review.next) {
      const { run } = this.review;
      const f = run.frames[this.review.i];
      const { width: w, height: h } = this.canvas;
      this.ctx.drawImage(f, 0, 0, w, h);
      this.review.i = (this.review.i + 1) % run.frames.length;
      this.review.next = t + 1 / CINE_RATE;
    }
    return false;
  }

  // a downscaled copy of the image into the current cine run
  keepCineFrame(pulses) {
    const run = this.runs.at(-1);
    if (!run) return;
    run.count += pulses;
    if (run.frames.length >= CINE_MAX_FRAMES) return;
    const { width: w, height: h } = this.canvas;
    const c = makeCanvas(CINE_WIDTH, Math.max(1, Math.round((CINE_WIDTH * h) / w)));
    c.getContext('2d').drawImage(this.canvas, 0, 0, c.width, c.height);
    run.frames.push(c);
  }

  // the opacified lumen: runs of consecutive segments of about the same opacity and width are
  // stroked as one path (fewer draw calls, no dark dots where round caps overlap)
  drawContrast(ctx, project) {
    const tr = this.contrast;
    let j = 0;
    ctx.lineCap = 'round';
    ctx.lineJoin = 'round';
    let open = false;
    let key = '';
    const flush = () => {
      if (open) ctx.stroke();
      open = false;
      key = '';
    };
    for (let b = 0; b < tr.branches.length; ++b) {
      const pts = this.branches[b].pts;
      let seen = 0;
      for (let i = 0; i + 1 < pts.length; ++i, ++j) {
        const c = this.conc[j];
        const r = this.segRadius[j];
        const a = c > 0.002 ? opacity(c, (2 * r) / MM) : 0;
        if (a < 0.02) {
          flush();
          continue;
        }
        seen = Math.max(seen, a);
        const [x0, y0, k] = project(pts[i].x, pts[i].y, pts[i].z);
        const [x1, y1] = project(pts[i + 1].x, pts[i + 1].y, pts[i + 1].z);
        const width = Math.max(1.5, 2 * k * r);
        const next = `${Math.round(20 * a)}|${Math.round(width / 1.5)}`;
        if (next !== key) {
          flush();
          // the lumen transmits 1 - a of the beam: the image goes towards the iodine's black
          ctx.strokeStyle = `rgba(12,13,15,${a.toFixed(3)})`;
          ctx.lineWidth = width;
          ctx.beginPath();
          ctx.moveTo(x0, y0);
          open = true;
          key = next;
        }
        ctx.lineTo(x1, y1);
      }
      flush();
      if (seen > 0.3 && this.opacifiedAt[b] === null) this.opacifiedAt[b] = this.renderTime;
    }
  }

  // the DSA roadmap: the peak opacification of the contrast frames, drawn white on the live
  // image under its contrast (subtracted: background and bones removed), cached until it changes
  captureRoadmap() {
    let changed = false;
    const fresh = !this.dsa || this.dsa.lao !== this.lao || this.dsa.cra !== this.cra || this.dsa.fov !== this.fov;
    const peak = fresh ? new Float32Array(this.conc.length) : this.dsa.peak;
    let any = false;
    for (let j = 0; j < this.conc.length; ++j) {
      const a = this.conc[j] > 0 ? opacity(this.conc[j], (2 * this.segRadius[j]) / MM) : 0;
      if (a >= ROADMAP_MIN && a > peak[j] + 0.05) {
        peak[j] = a;
        changed = true;
      }
      if (peak[j] > 0) any = true;
    }
    if (!any) return;
    if (fresh || changed) {
      const had = !!this.dsa;
      this.dsa = { peak, lao: this.lao, cra: this.cra, fov: this.fov, pan: this.pan };
      this.dsaLayer = null;
      if (!had || fresh) this.onchange?.();
    }
  }

  buildRoadmap(project) {
    const { width: w, height: h } = this.canvas;
    const sharp = makeCanvas(w, h);
    const v = sharp.getContext('2d');
    v.lineCap = 'round';
    let j = 0;
    for (const b of this.branches) {
      for (let i = 0; i + 1 < b.pts.length; ++i, ++j) {
        const a = this.dsa.peak[j];
        if (!(a > 0)) continue;
        const [x0, y0, k] = project(b.pts[i].x, b.pts[i].y, b.pts[i].z);
        const [x1, y1] = project(b.pts[i + 1].x, b.pts[i + 1].y, b.pts[i + 1].z);
        v.strokeStyle = `rgba(236,240,244,${a.toFixed(3)})`;
        v.lineWidth = Math.max(1.5, 2 * k * this.segRadius[j]);
        v.beginPath();
        v.moveTo(x0, y0);
        v.lineTo(x1, y1);
        v.stroke();
      }
    }
    const c = makeCanvas(w, h);
    const soft = c.getContext('2d');
    soft.filter = `blur(${Math.max(1, Math.round(1.2 * this.dpr))}px)`;
    soft.globalAlpha = 0.5;
    soft.drawImage(sharp, 0, 0);
    this.dsaLayer = c;
  }

  // black outside the collimated field: iris (circle) and a pair of vertical shutters
  drawCollimation(ctx) {
    if (this.iris >= 1 && this.shutter >= 1) return;
    const { width: w, height: h } = this.canvas;
    const { cx, cy, R } = this.field;
    ctx.save();
    ctx.fillStyle = 'rgba(4,5,6,0.93)';
    ctx.beginPath();
    ctx.rect(0, 0, w, h);
    ctx.arc(cx, cy, this.iris * R, 0, 2 * Math.PI, true);
    ctx.fill('evenodd');
    const a = this.shutter * R;
    ctx.fillRect(0, 0, cx - a, h);
    ctx.fillRect(cx + a, 0, w - cx - a, h);
    ctx.restore();
  }

  /** What the e2e test reads (window.__af.xray). */
  hooks() {
    const m = this.dose.metrics();
    return {
      beamOn: this.xray.beamOn, kind: this.xray.kind, rate: this.xray.rate, images: this.images,
      lastImageAt: this.lastImageAt, roadmapReady: this.roadmapReady, opacifiedAt: [...this.opacifiedAt],
      injections: this.contrast ? this.contrast.injections.map((i) => ({ branch: i.branch, arc: i.arc, t: i.t, c0: i.c0, duration: i.duration })) : [],
      runs: this.runs.map((r) => r.count), metrics: m, iris: this.iris, shutter: this.shutter, fov: this.fov,
    };
  }

  /** Canvas CSS-pixel position of a point at arc fraction u of branch b (for the e2e test). */
  projectBranch(b, u) {
    const pts = this.branches[b]?.pts;
    if (!pts?.length) return null;
    const p = pts[Math.min(pts.length - 1, Math.round(u * (pts.length - 1)))];
    const [x, y] = this.projector()(p.x, p.y, p.z);
    return { x: x / this.dpr, y: y / this.dpr };
  }

  setState(s) {
    this.state = s;
    if (this.fov > 0 && s.nNodes > 0) {
      const j = 3 * (s.nNodes - 1);
      const tip = new THREE.Vector3(s.x[j] * MM, s.x[j + 1] * MM, s.x[j + 2] * MM);
      if (!this.pan || tip.distanceTo(this.pan) > 0.3 * this.fov) {
        this.pan = tip;
        this.dsaLayer = null;
      }
    }
  }

  // world [mm] -> canvas px for the current C-arm angles (fixed magnification: the whole
  // scene fits at any angle)
  projector() {
    const { right, up } = carmAxes(this.lao, this.cra);
    const { cx, cy, R } = this.field;
    const follow = this.fov > 0 && this.pan;
    const k = follow ? R / (this.fov / 2) : (0.92 * R) / this.extent;
    const c = follow ? this.pan : this.center;
    return (x, y, z) => [cx + k * ((x - c.x) * right.x + (y - c.y) * right.y + (z - c.z) * right.z),
      cy - k * ((x - c.x) * up.x + (y - c.y) * up.y + (z - c.z) * up.z), k];
  }

  /** Draws one X-ray image at page time t [s] (called at pulses). */
  render(t = performance.now() / 1000) {
    const ctx = this.ctx;
    const { width: w, height: h } = this.canvas;
    const { cx, cy, R } = this.field;
    const project = this.projector();
    this.renderTime = t;
    ctx.save();
    ctx.fillStyle = '#000';
    ctx.fillRect(0, 0, w, h);
    ctx.drawImage(this.layers.tissue, 0, 0);
    // contrast where the bolus is now; its frames feed the DSA roadmap
    const flowing = this.contrast && this.contrast.active(t);
    if (flowing) {
      this.contrast.segmentConcentrations(t, this.conc);
      this.captureRoadmap();
    }
    // the roadmap (white, subtracted) under the live image: live contrast stays dark on it
    const showRoadmap = this.roadmap && this.roadmapReady;
    if (showRoadmap) {
      if (!this.dsaLayer) this.buildRoadmap(project);
      ctx.drawImage(this.dsaLayer, 0, 0);
    }
    if (flowing) this.drawContrast(ctx, project);

    // the instrument: radiopaque, darkest at the tip marker
    const s = this.state;
    if (s && this.instruments && s.instruments?.length > 1) {
      // an instrument set: every instrument, a catheter with its tip marker (instruments.js)
      this.instrumentTips = drawXrayInstruments(ctx, project, s, this.instruments, this.dpr, 0.35);
    } else if (s && s.nNodes >= 2) {
      ctx.lineCap = 'round';
      ctx.lineJoin = 'round';
      ctx.strokeStyle = 'rgba(6,7,8,0.96)';
      ctx.beginPath();
      let k = 1;
      for (let i = 0; i < s.nNodes; ++i) {
        const [x, y, kk] = project(s.x[3 * i] * MM, s.x[3 * i + 1] * MM, s.x[3 * i + 2] * MM);
        k = kk;
        if (i === 0) ctx.moveTo(x, y);
        else ctx.lineTo(x, y);
      }
      ctx.lineWidth = Math.max(2.6 * this.dpr, 2.6 * k * this.radius);
      ctx.stroke();
      const j = 3 * (s.nNodes - 1);
      const [tx, ty] = project(s.x[j] * MM, s.x[j + 1] * MM, s.x[j + 2] * MM);
      ctx.fillStyle = 'rgba(5,5,6,0.95)';
      ctx.beginPath();
      ctx.arc(tx, ty, Math.max(3.4 * this.dpr, 2.4 * k * this.radius), 0, 2 * Math.PI);
      ctx.fill();
    }

    // noise (cine: a higher dose per frame, less mottle), vignette, collimation, mask
    const n = this.noise[this.frame++ % this.noise.length];
    if (this.xray.kind === 'cine') ctx.globalAlpha = 0.45;
    ctx.drawImage(n, 0, 0, w, h);
    ctx.globalAlpha = 1;
    this.drawCollimation(ctx);
    ctx.drawImage(this.layers.vig, 0, 0);
    ctx.strokeStyle = 'rgba(120,130,140,0.35)';
    ctx.lineWidth = this.dpr;
    ctx.beginPath();
    ctx.arc(cx, cy, R, 0, 2 * Math.PI);
    ctx.stroke();

    // annotations in the monitor's corners
    ctx.fillStyle = 'rgba(225,232,238,0.9)';
    ctx.font = `${Math.round(12 * this.dpr)}px ui-monospace, "DejaVu Sans Mono", monospace`;
    ctx.textBaseline = 'top';
    const pad = 8 * this.dpr;
    ctx.fillText(laoLabel(this.lao), pad, pad);
    ctx.fillText(craLabel(this.cra), pad, pad + 16 * this.dpr);
    ctx.textAlign = 'right';
    ctx.fillText(this.fov > 0 ? `FOV ${Math.round(this.fov / 10)} cm` : 'FOV overview', w - pad, pad);
    ctx.fillText(this.xray.kind === 'cine' ? `CINE ${CINE_RATE} f/s` : `${this.xray.rate} p/s`, w - pad, pad + 16 * this.dpr);
    if (showRoadmap) {
      ctx.fillStyle = 'rgba(120,200,255,0.9)';
      ctx.fillText('DSA ROADMAP', w - pad, pad + 32 * this.dpr);
    }
    ctx.textAlign = 'left';
    ctx.textBaseline = 'bottom';
    // 10 mm scale bar
    const [, , k] = project(0, 0, 0);
    const bar = 10 * k;
    ctx.fillStyle = 'rgba(225,232,238,0.9)';
    ctx.fillRect(pad, h - pad - 18 * this.dpr, bar, 2 * this.dpr);
    ctx.fillText('10 mm', pad, h - pad);
    // orientation markers: what lies at the image's right edge, and the head at the top
    const side = Math.abs(this.lao) <= 45 ? 'L' : this.lao > 0 ? 'P' : 'A';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.font = `bold ${Math.round(13 * this.dpr)}px ui-monospace, "DejaVu Sans Mono", monospace`;
    ctx.fillStyle = 'rgba(225,232,238,0.75)';
    ctx.fillText(side, cx + R - 14 * this.dpr, cy);
    ctx.fillText('H', cx, cy - R + 14 * this.dpr);
    ctx.restore();
    // the monitor's last image, for last-image hold across a resize
    this.held = null;
  }

  /** Keeps a copy of the image on screen (called when the beam goes off). */
  hold() {
    if (this.blank) return;
    const c = makeCanvas(this.canvas.width, this.canvas.height);
    c.getContext('2d').drawImage(this.canvas, 0, 0);
    this.held = c;
  }
}

/**
 * Wires the fluoroscopy controls of index.html to `fluoro`: the pedals (keys F and C, or the
 * buttons held down), the pulse rate, cine review, the injection (key I or the button, volume
 * and rate from the inputs), collimation, field size and the roadmap; keeps the X-ray & contrast
 * readouts, the monitor's status and the report's imaging table up to date.
 */
export function setupFluoroControls(fluoro, send = () => false) {
  const $ = (id) => document.getElementById(id);
  // the counters go into the session metrics: the page's values between two reports, and a
  // report to the server whenever they changed (at most 4 a second, and every 2 s regardless)
  addMetricsSource(() => fluoro.dose.metrics());
  let sent = '';
  let sentAt = -Infinity;
  const report = (force = false) => {
    if (!Number.isInteger(fluoro.generation)) return false;
    fluoro.xray.sync(nowS()); // pulses and pedal time up to now (the monitor draws them next)
    const text = msg.imaging(fluoro.generation, fluoro.dose.metrics());
    if (!force && text === sent && nowS() - sentAt < 2) return false;
    if (!send(text)) return false;
    sent = text;
    sentAt = nowS();
    return true;
  };
  const nowS = () => performance.now() / 1000;
  const pedal = (which, down) => {
    if ((which === 'cine' ? fluoro.xray.cineDown : fluoro.xray.fluoroDown) === down) return;
    fluoro.pedal(which, down, nowS());
  };
  const holdButton = (id, which) => {
    const b = $(id);
    b.addEventListener('pointerdown', (e) => {
      e.preventDefault();
      b.setPointerCapture?.(e.pointerId);
      pedal(which, true);
    });
    for (const ev of ['pointerup', 'pointercancel', 'lostpointercapture']) b.addEventListener(ev, () => pedal(which, false));
  };
  holdButton('btn-xray', 'fluoro');
  holdButton('btn-cine', 'cine');

  const inject = () => {
    const clamp = (el, lo, hi) => {
      const v = Math.min(hi, Math.max(lo, Number(el.value) || lo));
      el.value = String(v);
      return v;
    };
    const inj = fluoro.inject(clamp($('inj-volume'), 1, 50), clamp($('inj-rate'), 0.5, 25), nowS());
    const b = $('btn-inject');
    b.classList.add('active');
    setTimeout(() => b.classList.remove('active'), inj ? Math.min(4000, 1000 * inj.duration) : 300);
    update();
  };
  $('btn-inject').onclick = inject;

  const KEYS = { KeyF: 'fluoro', KeyC: 'cine' };
  window.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement && e.target.type === 'number') return;
    if (e.code in KEYS) {
      e.preventDefault();
      pedal(KEYS[e.code], true);
    } else if (e.code === 'KeyI' && !e.repeat) {
      e.preventDefault();
      inject();
    }
  });
  window.addEventListener('keyup', (e) => {
    if (!(e.code in KEYS)) return;
    e.preventDefault();
    pedal(KEYS[e.code], false);
  });
  // the beam never stays on when the page loses the keyboard
  const releaseAll = () => {
    pedal('fluoro', false);
    pedal('cine', false);
  };
  window.addEventListener('blur', releaseAll);
  document.addEventListener('visibilitychange', () => document.hidden && releaseAll());

  $('pulse-rate').onchange = (e) => fluoro.xray.setRate(Number(e.target.value));
  $('btn-review').onclick = () => fluoro.reviewRun() && update();
  $('roadmap').onchange = (e) => fluoro.setRoadmap(e.target.checked);
  $('fov').onchange = (e) => fluoro.setFov(Number(e.target.value));
  const collimate = () => {
    const iris = Number($('iris').value) / 100;
    const shutter = Number($('shutter').value) / 100;
    fluoro.setCollimation(iris, shutter);
    $('iris-label').textContent = iris >= 1 ? 'open' : `${Math.round(100 * iris)} %`;
    $('shutter-label').textContent = shutter >= 1 ? 'open' : `${Math.round(100 * shutter)} %`;
  };
  $('iris').oninput = collimate;
  $('shutter').oninput = collimate;
  collimate();

  const num = (v, d) => (Number.isFinite(v) ? v.toFixed(d) : '\u2014');
  let lastStatus = '';
  function update() {
    const x = fluoro.xray;
    const run = fluoro.runs.at(-1);
    let text = 'NO IMAGE';
    let cls = '';
    if (x.kind === 'cine') [text, cls] = [`\u25cf CINE ${CINE_RATE} f/s \u00b7 run ${fluoro.dose.cineRuns}`, 'on'];
    else if (x.kind === 'fluoro') [text, cls] = [`\u25cf FLUORO ${x.rate} p/s`, 'on'];
    else if (fluoro.review) [text, cls] = [`REVIEW run ${fluoro.dose.cineRuns} \u00b7 ${fluoro.review.run.frames.length} frames`, 'lih'];
    else if (!fluoro.blank) [text, cls] = ['LIH \u00b7 last image hold', 'lih'];
    const status = `${text}|${cls}`;
    if (status !== lastStatus) {
      const el = $('xray-status');
      el.textContent = text;
      el.className = `xray-status ${cls}`;
      lastStatus = status;
    }
    $('btn-xray').classList.toggle('on', x.kind === 'fluoro');
    $('btn-cine').classList.toggle('on', x.kind === 'cine');
    $('btn-review').disabled = !run || !run.frames.length;
    const ready = fluoro.roadmapReady;
    $('roadmap').disabled = !ready;
    $('roadmap-label').classList.toggle('disabled', !ready);
    const m = fluoro.dose.metrics();
    $('x-fluoro-time').textContent = `${num(m.fluoro_time_s, 1)} s`;
    $('x-pulses').textContent = String(m.fluoro_pulses);
    $('x-cine').textContent = `${m.cine_runs} runs \u00b7 ${m.cine_frames} fr`;
    $('x-contrast').textContent = `${num(m.contrast_volume_mL, 0)} mL`;
    $('x-dap').textContent = `${num(m.dap_proxy_mGy_cm2, 0)} mGy\u00b7cm\u00b2`;
    $('x-kerma').textContent = `${num(m.air_kerma_proxy_mGy, 1)} mGy`;
  }
  fluoro.onchange = update;
  setInterval(() => {
    update();
    report();
  }, 250);

  return {
    update,
    /** Sends the counters to the server now (before Stop, so that its metrics are final). */
    report: () => report(true),
    /** Fills the report's imaging table from the session metrics `m` (called when the report
     *  is shown); the page's own counters without them. */
    fillReport(m = fluoro.dose.metrics()) {
      $('report-imaging').replaceChildren(...imagingReportRows(m).map(([label, text, note]) => {
        const tr = document.createElement('tr');
        for (const [t, c] of [[label, 'r-k'], [text, 'r-v'], [note, 'r-note']]) {
          const td = document.createElement('td');
          td.className = c;
          td.textContent = t;
          tr.appendChild(td);
        }
        return tr;
      }));
    },
  };
}
