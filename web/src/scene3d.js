// The 3D view: the lumen as a semi-transparent surface (the scene's triangles, or tubes built
// from the centreline), the instrument as a tube through the snapshot's nodes, and contact
// points coloured by their force. Orbit / zoom / pan with the mouse.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

import { DynamicTube, MM, branchPoints, sceneBox, tubeGeometry } from './geometry.js';
import { forceColor } from './format.js';
import { InstrumentTubes } from './instruments.js';
import { ANTERIOR, LEFT, SUPERIOR } from './patient.js';

const MAX_NODES = 1024;
const MAX_CONTACTS = 256;
const MAX_SPOTS = 64;

export class Scene3D {
  constructor(host) {
    this.host = host;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, powerPreference: 'high-performance' });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0x070b10, 1);
    host.appendChild(this.renderer.domElement);
    this.renderer.domElement.id = 'canvas3d-gl';

    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.5, 10000);
    this.camera.up.copy(SUPERIOR);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.12;
    this.controls.screenSpacePanning = true;
    this.userMoved = false;  // until the user orbits, resizes re-frame the vessel
    this.controls.addEventListener('start', () => { this.userMoved = true; });

    // lights: a soft sky/ground fill and a key light that moves with the camera
    this.scene.add(new THREE.HemisphereLight(0xdde8f5, 0x1a2230, 1.1));
    this.key = new THREE.DirectionalLight(0xffffff, 1.6);
    this.camera.add(this.key);
    this.key.position.set(0.4, 0.8, 0.2);
    this.scene.add(this.camera);

    this.lumen = new THREE.Group();
    this.scene.add(this.lumen);
    this.grid = null;

    // instrument: a dynamic tube and a bright tip
    this.tube = new DynamicTube(MAX_NODES, 8);
    this.instrument = new THREE.Mesh(
      this.tube.geometry,
      new THREE.MeshStandardMaterial({ color: 0xe9eef5, emissive: 0x3a4654, metalness: 0.3, roughness: 0.35 }),
    );
    this.instrument.frustumCulled = false;
    this.instrument.renderOrder = 1;
    this.scene.add(this.instrument);
    this.tip = new THREE.Mesh(
      new THREE.SphereGeometry(1, 20, 14),
      new THREE.MeshStandardMaterial({ color: 0xffffff, emissive: 0x9ad7ff, emissiveIntensity: 0.6 }),
    );
    this.tip.visible = false;
    this.scene.add(this.tip);
    // an instrument set: one tube per instrument (instruments.js) instead of the one above
    this.set = new InstrumentTubes(this.scene);

    // contacts: instanced spheres coloured by force
    this.contacts = new THREE.InstancedMesh(
      new THREE.SphereGeometry(1, 16, 12),
      new THREE.MeshStandardMaterial({ color: 0xffffff, emissive: 0x000000, roughness: 0.5, toneMapped: false }),
      MAX_CONTACTS,
    );
    this.contacts.count = 0;
    this.contacts.frustumCulled = false;
    this.contacts.renderOrder = 2;
    this.scene.add(this.contacts);
    this.label = document.createElement('div');
    this.label.className = 'contact-label';
    this.label.hidden = true;
    host.appendChild(this.label);

    // the task's target and the map of wall-force exceedance spots (setMarkers)
    this.target = new THREE.Mesh(
      new THREE.TorusGeometry(1, 0.12, 10, 40),
      new THREE.MeshBasicMaterial({ color: 0x5cf2a0, transparent: true, opacity: 0.85, depthTest: false }),
    );
    this.target.visible = false;
    this.target.renderOrder = 3;
    this.scene.add(this.target);
    this.spots = new THREE.InstancedMesh(
      new THREE.SphereGeometry(1, 14, 10),
      new THREE.MeshBasicMaterial({ color: 0xff2d6f, transparent: true, opacity: 0.8, depthTest: false }),
      MAX_SPOTS,
    );
    this.spots.count = 0;
    this.spots.frustumCulled = false;
    this.spots.renderOrder = 3;
    this.scene.add(this.spots);

    this.radius = 0.45; // [mm] drawn instrument radius (never thinner than visible)
    this.follow = false;
    this.box = new THREE.Box3(new THREE.Vector3(-50, -50, -50), new THREE.Vector3(50, 50, 50));
    this.tmp = { m: new THREE.Matrix4(), c: new THREE.Color(), v: new THREE.Vector3() };
    this.maxLabelPos = null;
    this.fit();

    this.resize();
    new ResizeObserver(() => this.resize()).observe(host);
  }

  resize() {
    const w = Math.max(1, this.host.clientWidth);
    const h = Math.max(1, this.host.clientHeight);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = `${w}px`;
    this.renderer.domElement.style.height = `${h}px`;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    if (!this.userMoved) this.fit();
  }

  /** Frames the whole vessel, seen from the front and slightly from the patient's left: the
   *  camera backs off until the bounding sphere fits the narrower of the two fields of view. */
  fit() {
    const center = this.box.getCenter(new THREE.Vector3());
    const radius = Math.max(1, this.box.getSize(new THREE.Vector3()).length() / 2);
    const dir = ANTERIOR.clone().multiplyScalar(0.9).addScaledVector(LEFT, 0.35).addScaledVector(SUPERIOR, 0.15).normalize();
    const vfov = THREE.MathUtils.degToRad(this.camera.fov);
    const hfov = 2 * Math.atan(Math.tan(vfov / 2) * this.camera.aspect);
    const dist = (1.1 * radius) / Math.sin(Math.min(vfov, hfov) / 2);
    this.camera.position.copy(center).addScaledVector(dir, dist);
    this.camera.near = Math.max(0.1, dist / 200);
    this.camera.far = dist * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(center);
    this.controls.update();
  }

  /** Rebuilds the lumen for a new scene message. */
  setScene(scene) {
    for (const child of [...this.lumen.children]) {
      child.geometry?.dispose();
      this.lumen.remove(child);
    }
    const wall = new THREE.MeshPhysicalMaterial({
      color: 0xe0706a, emissive: 0x3a1010, roughness: 0.5, metalness: 0.0,
      transparent: true, opacity: 0.34, side: THREE.DoubleSide, depthWrite: false,
    });
    const v = scene.surface?.vertices ?? [];
    const t = scene.surface?.triangles ?? [];
    if (t.length >= 3 && v.length >= 9) {
      // the scene's own surface (CT-derived meshes)
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(v.map((c) => c * MM)), 3));
      g.setIndex(new THREE.BufferAttribute(new Uint32Array(t), 1));
      g.computeVertexNormals();
      this.lumen.add(new THREE.Mesh(g, wall));
    } else {
      // tubes around each centreline branch, radius per point
      for (const b of scene.branches) {
        const pts = branchPoints(b);
        if (pts.length < 2) continue;
        const radii = b.radius.map((r) => r * MM);
        this.lumen.add(new THREE.Mesh(tubeGeometry(pts, radii, 28), wall));
      }
    }
    // the centreline as a faint guide
    const lineMat = new THREE.LineBasicMaterial({ color: 0x7a3a3a, transparent: true, opacity: 0.55 });
    for (const b of scene.branches) {
      const pts = branchPoints(b);
      if (pts.length >= 2) this.lumen.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), lineMat));
    }

    // a floor grid behind the patient gives depth
    this.box = sceneBox(scene);
    if (this.grid) {
      this.scene.remove(this.grid);
      this.grid.geometry.dispose();
    }
    const size = this.box.getSize(new THREE.Vector3());
    const extent = Math.ceil(Math.max(size.x, size.y, size.z) * 1.4 / 10) * 10;
    this.grid = new THREE.GridHelper(extent, extent / 10, 0x16202b, 0x0f161e);
    this.grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), ANTERIOR);
    const c = this.box.getCenter(new THREE.Vector3());
    const back = Math.abs(size.dot(new THREE.Vector3(Math.abs(ANTERIOR.x), Math.abs(ANTERIOR.y), Math.abs(ANTERIOR.z)))) / 2;
    this.grid.position.copy(c).addScaledVector(ANTERIOR, -back - 5);
    this.scene.add(this.grid);

    // the instrument is drawn at least 1/300 of the scene's size so that it stays visible
    const diag = this.box.getSize(new THREE.Vector3()).length();
    this.radius = Math.max(0.45, diag / 300, (scene.instrument_radius || 0) * MM);
    this.set.setScene(scene, Math.max(0.45, diag / 300));
    if (this.set.active) this.radius = Math.max(0.45, diag / 300);
    this.fit();
  }

  /** The task's target ({position [m], radius [m], tangent}) as a ring, or none; the wall-force
   *  exceedance spots ([{position_m, peak_N}]) as red marks sized by peak / limit [N]. */
  setMarkers(target, spots, limit) {
    this.target.visible = !!target;
    if (target) {
      const [x, y, z] = target.position;
      this.target.position.set(x * MM, y * MM, z * MM);
      this.target.scale.setScalar(Math.max(this.radius * 3, (target.radius || 0) * MM * 1.3));
      const t = target.tangent ?? [0, 0, 1];
      this.target.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), new THREE.Vector3(...t).normalize());
    }
    const { m } = this.tmp;
    let n = 0;
    for (const sp of spots ?? []) {
      const p = sp.position_m;
      if (n >= MAX_SPOTS || !p || !p.every(Number.isFinite)) continue;
      const r = this.radius * (1.6 + Math.min(2, (sp.peak_N ?? 0) / Math.max(limit || 1, 1e-9) - 1));
      m.makeScale(r, r, r).setPosition(p[0] * MM, p[1] * MM, p[2] * MM);
      this.spots.setMatrixAt(n++, m);
    }
    this.spots.count = n;
    this.spots.instanceMatrix.needsUpdate = true;
  }

  /** Updates instrument and contacts from a decoded state frame; `maxForce` [N] is the top of
   *  the colour scale. */
  setState(s, maxForce) {
    const n = s.nNodes;
    // a set: every instrument's tube, the bright tip on the driven one
    const set = this.set.active && s.instruments?.length > 1;
    this.tube.update(s.x, set ? 0 : n, this.radius);
    if (set) this.set.update(s);
    const tipOf = set ? s.instruments[s.driven] ?? s.instruments[0] : s;
    if (tipOf.nNodes > 0) {
      const k = 3 * (tipOf.nNodes - 1);
      this.tip.position.set(tipOf.x[k] * MM, tipOf.x[k + 1] * MM, tipOf.x[k + 2] * MM);
      this.tip.scale.setScalar(this.radius * 1.6);
      this.tip.visible = true;
    } else {
      this.tip.visible = false;
    }

    // contact spheres: size and colour grow with the force
    let count = 0;
    let best = -1;
    let bestF = 0;
    const { m, c, v } = this.tmp;
    for (let i = 0; i < n && count < MAX_CONTACTS; ++i) {
      const f = s.contactForce[i];
      if (!(f > 0)) continue;
      v.set(s.x[3 * i] * MM, s.x[3 * i + 1] * MM, s.x[3 * i + 2] * MM);
      const u = Math.min(1, f / maxForce);
      m.makeScale(1, 1, 1).setPosition(v);
      const r = this.radius * (1.8 + 1.6 * u);
      m.scale(new THREE.Vector3(r, r, r));
      this.contacts.setMatrixAt(count, m);
      const [cr, cg, cb] = forceColor(f, maxForce);
      c.setRGB(cr / 255, cg / 255, cb / 255, THREE.SRGBColorSpace);
      this.contacts.setColorAt(count, c);
      if (f > bestF) {
        bestF = f;
        best = i;
      }
      ++count;
    }
    this.contacts.count = count;
    this.contacts.instanceMatrix.needsUpdate = true;
    if (this.contacts.instanceColor) this.contacts.instanceColor.needsUpdate = true;
    this.maxLabelPos = best >= 0 ? new THREE.Vector3(s.x[3 * best] * MM, s.x[3 * best + 1] * MM, s.x[3 * best + 2] * MM) : null;
    this.maxLabelText = best >= 0 ? `${bestF.toFixed(3)} N` : '';
    if (this.follow && this.tip.visible) this.controls.target.lerp(this.tip.position, 0.15);
  }

  render() {
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    // label of the strongest contact, projected to the canvas
    if (this.maxLabelPos) {
      const p = this.maxLabelPos.clone().project(this.camera);
      const w = this.host.clientWidth;
      const h = this.host.clientHeight;
      this.label.hidden = p.z > 1;
      this.label.style.transform = `translate(${((p.x + 1) / 2) * w + 12}px, ${((1 - p.y) / 2) * h - 12}px)`;
      this.label.textContent = this.maxLabelText;
    } else {
      this.label.hidden = true;
    }
  }
}
