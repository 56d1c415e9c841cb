// Instrument sets in the training view (docs/training-view.md "Instrument sets"): a catheter
// over a guidewire (or three nested instruments). The 3D tubes of every instrument (a catheter
// wider, translucent, with a radiopaque marker band at its tip), their fluoroscopy image, the
// instrument selector (which one the keys drive; Tab and 1/2/3), and the helpers the page uses.
import * as THREE from 'three';

import { DynamicTube, MM } from './geometry.js';
import { fmt, prettyName } from './format.js';
import './instruments.css';

const MAX_NODES = 1024;
const MARKER_MM = 2; // [mm] length of a catheter's tip marker band
export const INSTRUMENT_COLORS = ['#6fb7ff', '#ffd166', '#9bf6a8'];

/** True when the scene message describes a set (two or three instruments). */
export function isSet(scene) {
  return (scene?.instruments?.length ?? 0) > 1;
}

/** Short label of instrument k of the scene: "1 · Cobra C2 catheter". */
export function instrumentLabel(scene, k) {
  const ins = scene?.instruments?.[k];
  if (!ins) return `${k + 1}`;
  return `${k + 1} \u00b7 ${prettyName(ins.name)}`;
}

/** The instrument a key chooses, or null: Tab the next one (Shift+Tab the previous), 1/2/3
 *  that one; `n` instruments, `driven` the one driven now. */
export function instrumentForKey(e, n, driven) {
  if (n < 2) return null;
  if (e.key === 'Tab') return (driven + (e.shiftKey ? n - 1 : 1)) % n;
  const d = ['1', '2', '3'].indexOf(e.key);
  return d >= 0 && d < n ? d : null;
}

// the tangent at the tip of an instrument's nodes (flat [m]), into v
function tipTangent(x, n, v) {
  const a = 3 * Math.max(0, n - 3);
  const b = 3 * (n - 1);
  v.set(x[b] - x[a], x[b + 1] - x[a + 1], x[b + 2] - x[a + 2]);
  if (v.lengthSq() < 1e-18) v.set(0, 0, 1);
  return v.normalize();
}

/** The 3D view's instruments of a set: one tube each, and a marker band at a catheter's tip. */
export class InstrumentTubes {
  constructor(scene) {
    this.group = new THREE.Group();
    scene.add(this.group);
    this.items = [];
    this.tmp = { t: new THREE.Vector3(), y: new THREE.Vector3(0, 1, 0) };
  }

  get active() {
    return this.items.length > 1;
  }

  /** Builds the tubes for a scene message; `base` [mm] is the thinnest visible radius. */
  setScene(scene, base) {
    for (const it of this.items) {
      this.group.remove(it.mesh);
      it.tube.geometry.dispose();
      if (it.marker) this.group.remove(it.marker);
    }
    this.items = [];
    if (!isSet(scene)) return;
    scene.instruments.forEach((ins, k) => {
      const catheter = ins.kind === 'catheter';
      const tube = new DynamicTube(MAX_NODES, catheter ? 14 : 8);
      const material = catheter
        ? new THREE.MeshStandardMaterial({ color: INSTRUMENT_COLORS[k % 3], emissive: 0x10253a, metalness: 0.05, roughness: 0.55, transparent: true, opacity: 0.5, depthWrite: false })
        : new THREE.MeshStandardMaterial({ color: 0xe9eef5, emissive: 0x3a4654, metalness: 0.3, roughness: 0.35 });
      const mesh = new THREE.Mesh(tube.geometry, material);
      mesh.frustumCulled = false;
      mesh.renderOrder = catheter ? 2 : 1;
      this.group.add(mesh);
      // a catheter is drawn clearly wider than the wire inside it
      const radius = catheter ? Math.max(1.9 * base, (ins.radius || 0) * MM) : Math.max(base, (ins.radius || 0) * MM);
      let marker = null;
      if (catheter) {
        marker = new THREE.Mesh(
          new THREE.CylinderGeometry(1, 1, 1, 20, 1, false),
          new THREE.MeshStandardMaterial({ color: 0x2a2d31, emissive: 0x5a4a20, metalness: 0.8, roughness: 0.3 }),
        );
        marker.renderOrder = 3;
        marker.visible = false;
        this.group.add(marker);
      }
      this.items.push({ k, catheter, tube, mesh, radius, marker, drawn: 0 });
    });
  }

  /** Updates every tube from a decoded state frame (its `instruments`). */
  update(s) {
    const { t, y } = this.tmp;
    for (const it of this.items) {
      const ins = s.instruments?.[it.k];
      const n = ins ? ins.nNodes : 0;
      it.tube.update(ins ? ins.x : null, n, it.radius);
      it.drawn = n >= 2 ? n : 0;
      if (!it.marker) continue;
      it.marker.visible = n >= 2;
      if (n < 2) continue;
      // the band: MARKER_MM long, just behind the tip, a little wider than the tube
      tipTangent(ins.x, n, t);
      const j = 3 * (n - 1);
      it.marker.position.set(ins.x[j] * MM, ins.x[j + 1] * MM, ins.x[j + 2] * MM).addScaledVector(t, -MARKER_MM / 2);
      it.marker.quaternion.setFromUnitVectors(y, t);
      it.marker.scale.set(it.radius * 1.12, MARKER_MM, it.radius * 1.12);
    }
  }

  /** What is drawn, for the browser test: per instrument its kind, nodes drawn and radius [mm]. */
  hooks() {
    return this.items.map((it) => ({ catheter: it.catheter, drawn: it.drawn, radius: it.radius, marker: !!it.marker?.visible }));
  }
}

/** Draws a set's instruments in the X-ray image, outer first: a catheter as a wider, fainter
 *  (less radiopaque) band with a dark marker band at its tip, a wire as a thin dark line with
 *  its tip. `looks` are the scene's instruments, `project` maps mm to canvas px. Returns, per
 *  instrument, the canvas position of its tip (for the browser test). */
export function drawXrayInstruments(ctx, project, s, looks, dpr, minRadius) {
  const tips = [];
  ctx.lineCap = 'round';
  ctx.lineJoin = 'round';
  for (const ins of s.instruments) {
    const n = ins.nNodes;
    if (n < 2) {
      tips.push(null);
      continue;
    }
    const look = looks?.[ins.index] ?? {};
    const catheter = look.kind === 'catheter';
    const r = Math.max(minRadius, (look.radius || 0) * MM);
    ctx.beginPath();
    let k = 1;
    const x = ins.x;
    for (let i = 0; i < n; ++i) {
      const [px, py, kk] = project(x[3 * i] * MM, x[3 * i + 1] * MM, x[3 * i + 2] * MM);
      k = kk;
      if (i === 0) ctx.moveTo(px, py);
      else ctx.lineTo(px, py);
    }
    const j = 3 * (n - 1);
    const [tx, ty] = project(x[j] * MM, x[j + 1] * MM, x[j + 2] * MM);
    if (catheter) {
      const w = Math.max(5 * dpr, 2 * k * r);
      ctx.strokeStyle = 'rgba(18,20,22,0.5)';
      ctx.lineWidth = w;
      ctx.stroke();
      // the marker band: the last MARKER_MM of the catheter, nearly opaque
      let i0 = n - 1;
      let len = 0;
      while (i0 > 0 && len < MARKER_MM / MM) {
        const a = 3 * i0;
        const b = 3 * (i0 - 1);
        len += Math.hypot(x[a] - x[b], x[a + 1] - x[b + 1], x[a + 2] - x[b + 2]);
        --i0;
      }
      ctx.beginPath();
      for (let i = i0; i < n; ++i) {
        const [px, py] = project(x[3 * i] * MM, x[3 * i + 1] * MM, x[3 * i + 2] * MM);
        if (i === i0) ctx.moveTo(px, py);
        else ctx.lineTo(px, py);
      }
      ctx.strokeStyle = 'rgba(3,3,4,0.97)';
      ctx.lineWidth = w * 1.15;
      ctx.lineCap = 'butt';
      ctx.stroke();
      ctx.lineCap = 'round';
    } else {
      ctx.strokeStyle = 'rgba(6,7,8,0.96)';
      ctx.lineWidth = Math.max(2.2 * dpr, 2.6 * k * r);
      ctx.stroke();
      ctx.fillStyle = 'rgba(5,5,6,0.95)';
      ctx.beginPath();
      ctx.arc(tx, ty, Math.max(3 * dpr, 2.2 * k * r), 0, 2 * Math.PI);
      ctx.fill();
    }
    tips.push({ x: tx / dpr, y: ty / dpr });
  }
  return tips;
}

/** The instrument selector: one button per instrument with its insertion and commanded force;
 *  the driven one pressed. Hidden for a single instrument. */
export class InstrumentPanel {
  constructor(host, onSelect) {
    this.host = host;
    this.onSelect = onSelect;
    this.rows = [];
    this.scene = null;
  }

  get active() {
    return this.rows.length > 1;
  }

  setScene(scene) {
    this.scene = scene;
    this.rows = [];
    this.host.hidden = !isSet(scene);
    if (!isSet(scene)) {
      this.host.replaceChildren();
      return;
    }
    const title = document.createElement('div');
    title.className = 'card-title';
    title.innerHTML = 'Instruments <span class="unit">Tab \u00b7 1 2 3: drive</span>';
    const list = document.createElement('div');
    list.className = 'instruments';
    scene.instruments.forEach((ins, k) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'inst';
      b.dataset.index = String(k);
      b.setAttribute('aria-pressed', 'false');
      b.innerHTML = '<i class="inst-swatch"></i><span class="inst-name"></span><span class="inst-kind"></span><span class="inst-ins"></span><span class="inst-f"></span>';
      b.querySelector('.inst-swatch').style.background = ins.kind === 'catheter' ? INSTRUMENT_COLORS[k % 3] : '#e9eef5';
      b.querySelector('.inst-name').textContent = instrumentLabel(scene, k);
      b.querySelector('.inst-kind').textContent = ins.kind;
      b.onclick = () => this.onSelect(k);
      list.appendChild(b);
      this.rows.push(b);
    });
    this.host.replaceChildren(title, list);
  }

  /** Refreshes the readouts from a decoded state frame. */
  update(s) {
    if (!this.active) return;
    this.rows.forEach((b, k) => {
      const ins = s.instruments?.[k];
      b.setAttribute('aria-pressed', String(k === s.driven));
      b.classList.toggle('driven', k === s.driven);
      if (!ins) return;
      b.querySelector('.inst-ins').textContent = `${fmt(ins.insertion * 1000, 1)} mm`;
      b.querySelector('.inst-f').textContent = `${fmt(ins.force_command, 3)} N`;
    });
  }
}

/** Per-instrument numbers for the browser test's hooks. */
export function instrumentHooks(s) {
  if (!s) return [];
  return s.instruments.map((i) => ({ insertionMm: i.insertion * 1000, rotation: i.rotation, nNodes: i.nNodes, forceCommand: i.force_command, tip: [i.tip_x, i.tip_y, i.tip_z] }));
}
