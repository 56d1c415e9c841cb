// Geometry helpers shared by the 3D and fluoroscopy views. Positions are converted from the
// engine's metres to millimetres for display.
import * as THREE from 'three';

export const MM = 1000;

/** Branch points (flat [x,y,z,...] in m) -> array of THREE.Vector3 in mm. */
export function branchPoints(branch) {
  const p = branch.points;
  const out = [];
  for (let i = 0; i + 2 < p.length; i += 3) out.push(new THREE.Vector3(p[i] * MM, p[i + 1] * MM, p[i + 2] * MM));
  return out;
}

/** Unit tangents of a polyline (central differences, one-sided at the ends). */
function tangents(pts, n) {
  const t = [];
  for (let i = 0; i < n; ++i) {
    const a = pts[Math.max(0, i - 1)];
    const b = pts[Math.min(n - 1, i + 1)];
    const d = new THREE.Vector3().subVectors(b, a);
    if (d.lengthSq() < 1e-18) d.set(1, 0, 0);
    t.push(d.normalize());
  }
  return t;
}

/** Fills ring vertices of a tube around a polyline (parallel-transported frame). */
export function fillTube(pts, n, radiusAt, radial, pos, nrm) {
  const t = tangents(pts, n);
  const normal = new THREE.Vector3();
  const helper = Math.abs(t[0].x) < 0.9 ? new THREE.Vector3(1, 0, 0) : new THREE.Vector3(0, 1, 0);
  normal.crossVectors(t[0], helper).normalize();
  const bin = new THREE.Vector3();
  let k = 0;
  for (let i = 0; i < n; ++i) {
    // transport the normal: remove its component along the new tangent
    normal.addScaledVector(t[i], -normal.dot(t[i]));
    if (normal.lengthSq() < 1e-12) normal.crossVectors(t[i], helper);
    normal.normalize();
    bin.crossVectors(t[i], normal);
    const r = radiusAt(i);
    for (let j = 0; j < radial; ++j) {
      const a = (2 * Math.PI * j) / radial;
      const c = Math.cos(a);
      const s = Math.sin(a);
      const nx = c * normal.x + s * bin.x;
      const ny = c * normal.y + s * bin.y;
      const nz = c * normal.z + s * bin.z;
      pos[k] = pts[i].x + r * nx;
      pos[k + 1] = pts[i].y + r * ny;
      pos[k + 2] = pts[i].z + r * nz;
      nrm[k] = nx;
      nrm[k + 1] = ny;
      nrm[k + 2] = nz;
      k += 3;
    }
  }
}

/** Triangle indices joining consecutive rings. */
export function tubeIndices(n, radial) {
  const idx = new Uint32Array(Math.max(0, n - 1) * radial * 6);
  let k = 0;
  for (let i = 0; i + 1 < n; ++i) {
    for (let j = 0; j < radial; ++j) {
      const a = i * radial + j;
      const b = i * radial + ((j + 1) % radial);
      const c = a + radial;
      const d = b + radial;
      idx[k++] = a; idx[k++] = c; idx[k++] = b;
      idx[k++] = b; idx[k++] = c; idx[k++] = d;
    }
  }
  return idx;
}

/** Static tube with a radius per point [mm]. */
export function tubeGeometry(pts, radii, radial = 24) {
  const n = pts.length;
  const pos = new Float32Array(n * radial * 3);
  const nrm = new Float32Array(n * radial * 3);
  fillTube(pts, n, (i) => radii[i], radial, pos, nrm);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  g.setAttribute('normal', new THREE.BufferAttribute(nrm, 3));
  g.setIndex(new THREE.BufferAttribute(tubeIndices(n, radial), 1));
  return g;
}

/** A tube whose centreline changes every frame (the instrument); buffers allocated once. */
export class DynamicTube {
  constructor(maxNodes, radial = 8) {
    this.max = maxNodes;
    this.radial = radial;
    this.pts = Array.from({ length: maxNodes }, () => new THREE.Vector3());
    this.geometry = new THREE.BufferGeometry();
    this.pos = new THREE.BufferAttribute(new Float32Array(maxNodes * radial * 3), 3);
    this.nrm = new THREE.BufferAttribute(new Float32Array(maxNodes * radial * 3), 3);
    this.pos.setUsage(THREE.DynamicDrawUsage);
    this.nrm.setUsage(THREE.DynamicDrawUsage);
    this.geometry.setAttribute('position', this.pos);
    this.geometry.setAttribute('normal', this.nrm);
    this.geometry.setIndex(new THREE.BufferAttribute(tubeIndices(maxNodes, radial), 1));
    this.geometry.setDrawRange(0, 0);
  }

  /** x: Float32Array of node positions [m]; radius [mm]. */
  update(x, n, radius) {
    n = Math.min(n, this.max);
    if (n < 2) {
      this.geometry.setDrawRange(0, 0);
      return;
    }
    for (let i = 0; i < n; ++i) this.pts[i].set(x[3 * i] * MM, x[3 * i + 1] * MM, x[3 * i + 2] * MM);
    fillTube(this.pts, n, () => radius, this.radial, this.pos.array, this.nrm.array);
    this.pos.needsUpdate = true;
    this.nrm.needsUpdate = true;
    this.geometry.setDrawRange(0, (n - 1) * this.radial * 6);
    this.geometry.computeBoundingSphere();
  }
}

/** Bounding box [mm] of every branch of a scene. */
export function sceneBox(scene) {
  const box = new THREE.Box3();
  for (const b of scene.branches) for (const p of branchPoints(b)) box.expandByPoint(p);
  const v = scene.surface?.vertices ?? [];
  for (let i = 0; i + 2 < v.length; i += 3) box.expandByPoint(new THREE.Vector3(v[i] * MM, v[i + 1] * MM, v[i + 2] * MM));
  if (box.isEmpty()) box.set(new THREE.Vector3(-50, -50, -50), new THREE.Vector3(50, 50, 50));
  return box;
}
