// The fluoroscopy view: an orthographic projection along the C-arm's beam, drawn like an X-ray
// monitor: grey noisy field in a round image intensifier, dark radiopaque instrument, vignette,
// and optionally the contrast-filled vessel as a roadmap. Canvas 2D (no WebGL needed).
import * as THREE from 'three';

import { MM, branchPoints } from './geometry.js';
import { carmAxes, craLabel, laoLabel } from './patient.js';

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
    this.roadmap = true;
    this.branches = [];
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
    this.vessel = null;
  }

  setScene(scene) {
    this.branches = scene.branches.map((b) => ({ pts: branchPoints(b), r: b.radius.map((x) => x * MM) }));
    const box = new THREE.Box3();
    for (const b of this.branches) for (const p of b.pts) box.expandByPoint(p);
    if (box.isEmpty()) box.set(new THREE.Vector3(-50, -50, -50), new THREE.Vector3(50, 50, 50));
    box.getCenter(this.center);
    this.extent = Math.max(10, box.getSize(new THREE.Vector3()).length() / 2);
    this.radius = Math.max(0.35, (scene.instrument_radius || 0) * MM);
    this.vessel = null;
  }

  setAngles(lao, cra) {
    this.lao = lao;
    this.cra = cra;
    this.vessel = null;
  }

  /** Field of view diameter [mm]; 0 shows the whole scene, otherwise the field follows the tip
   *  (re-centred in steps, as when the table is moved). */
  setFov(mm) {
    this.fov = mm;
    this.pan = null;
    this.vessel = null;
  }

  setRoadmap(on) {
    this.roadmap = on;
  }

  setState(s) {
    this.state = s;
    if (this.fov > 0 && s.nNodes > 0) {
      const j = 3 * (s.nNodes - 1);
      const tip = new THREE.Vector3(s.x[j] * MM, s.x[j + 1] * MM, s.x[j + 2] * MM);
      if (!this.pan || tip.distanceTo(this.pan) > 0.3 * this.fov) {
        this.pan = tip;
        this.vessel = null;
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

  // the contrast-filled vessel, redrawn only when the scene, the angles or the field change:
  // opaque strokes on one layer (no per-stroke filter: that costs seconds on a CPU rasteriser),
  // then one blur while it is copied to the layer that is drawn, translucent
  buildVessel(project) {
    const { width: w, height: h } = this.canvas;
    const sharp = makeCanvas(w, h);
    const v = sharp.getContext('2d');
    v.lineCap = 'round';
    v.lineJoin = 'round';
    v.strokeStyle = 'rgb(38,40,44)';
    for (const b of this.branches) {
      for (let i = 0; i + 1 < b.pts.length; ++i) {
        const [x0, y0, k] = project(b.pts[i].x, b.pts[i].y, b.pts[i].z);
        const [x1, y1] = project(b.pts[i + 1].x, b.pts[i + 1].y, b.pts[i + 1].z);
        v.lineWidth = Math.max(1.5, 2 * k * 0.5 * (b.r[i] + b.r[i + 1]));
        v.beginPath();
        v.moveTo(x0, y0);
        v.lineTo(x1, y1);
        v.stroke();
      }
    }
    const c = makeCanvas(w, h);
    const soft = c.getContext('2d');
    soft.filter = `blur(${Math.max(1, Math.round(1.2 * this.dpr))}px)`;
    soft.globalAlpha = 0.45;
    soft.drawImage(sharp, 0, 0);
    this.vessel = c;
  }

  render() {
    const ctx = this.ctx;
    const { width: w, height: h } = this.canvas;
    const { cx, cy, R } = this.field;
    const project = this.projector();
    ctx.save();
    ctx.fillStyle = '#000';
    ctx.fillRect(0, 0, w, h);
    ctx.drawImage(this.layers.tissue, 0, 0);
    if (this.roadmap && this.branches.length) {
      if (!this.vessel) this.buildVessel(project);
      ctx.drawImage(this.vessel, 0, 0);
    }

    // the instrument: radiopaque, darkest at the tip marker
    const s = this.state;
    if (s && s.nNodes >= 2) {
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

    // noise, vignette, mask
    const n = this.noise[this.frame++ % this.noise.length];
    ctx.drawImage(n, 0, 0, w, h);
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
    ctx.fillText(this.fov > 0 ? `FOV ${Math.round(this.fov / 10)} cm` : 'FOV full', w - pad, pad);
    if (this.roadmap) {
      ctx.fillStyle = 'rgba(120,200,255,0.9)';
      ctx.fillText('ROADMAP', w - pad, pad + 16 * this.dpr);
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
  }
}
