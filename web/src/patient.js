// The patient frame of the scene: unit vectors, in engine coordinates, towards the patient's
// left, front (anterior) and head (superior). Used by the 3D camera (head up) and by the C-arm
// projection of the fluoroscopy view (docs/training-view.md, "Patient frame").
import * as THREE from 'three';

export const LEFT = new THREE.Vector3(1, 0, 0);
export const ANTERIOR = new THREE.Vector3(0, -1, 0);
export const SUPERIOR = new THREE.Vector3(0, 0, 1);

/**
 * Image axes of the C-arm for LAO (+) / RAO (-) rotation `lao` and cranial (+) / caudal (-)
 * angulation `cra` [deg]. In AP (0, 0) the monitor shows the patient as seen from the front:
 * image right = patient's left, image up = head. `toDetector` points from the X-ray source to
 * the image intensifier. LAO turns the intensifier towards the patient's left, cranial tilts it
 * towards the head.
 */
export function carmAxes(lao, cra) {
  const a = THREE.MathUtils.degToRad(lao);
  const b = THREE.MathUtils.degToRad(cra);
  // rotation about the head-foot axis
  const d = ANTERIOR.clone().multiplyScalar(Math.cos(a)).addScaledVector(LEFT, Math.sin(a));
  const right = LEFT.clone().multiplyScalar(Math.cos(a)).addScaledVector(ANTERIOR, -Math.sin(a));
  // angulation about the image's horizontal axis
  const toDetector = d.clone().multiplyScalar(Math.cos(b)).addScaledVector(SUPERIOR, Math.sin(b));
  const up = SUPERIOR.clone().multiplyScalar(Math.cos(b)).addScaledVector(d, -Math.sin(b));
  return { right, up, toDetector };
}

/** "LAO 30°" / "RAO 20°" / "AP" style labels. */
export function laoLabel(lao) {
  if (lao === 0) return 'AP 0\u00b0';
  return `${lao > 0 ? 'LAO' : 'RAO'} ${Math.abs(lao)}\u00b0`;
}
export function craLabel(cra) {
  if (cra === 0) return 'CRA/CAU 0\u00b0';
  return `${cra > 0 ? 'CRA' : 'CAU'} ${Math.abs(cra)}\u00b0`;
}
