// Number and name formatting for the readouts.

export const fmt = (v, digits = 1) => (Number.isFinite(v) ? v.toFixed(digits) : '\u2014');

/** "descending-aorta" -> "Descending aorta" */
export function prettyName(name) {
  if (!name) return '\u2014';
  const s = String(name).replace(/[-_]+/g, ' ').trim();
  return s.charAt(0).toUpperCase() + s.slice(1);
}

/** 83.4 s -> "1:23.4" */
export function clock(t) {
  if (!Number.isFinite(t) || t < 0) return '0:00.0';
  const m = Math.floor(t / 60);
  const s = t - 60 * m;
  return `${m}:${s < 10 ? '0' : ''}${s.toFixed(1)}`;
}

/** Contact-force colour: teal (light touch) -> amber -> red (at and above `max`). */
export function forceColor(f, max) {
  const u = Math.max(0, Math.min(1, Math.abs(f) / Math.max(max, 1e-9)));
  const stops = [
    [0.0, [63, 193, 201]],
    [0.5, [255, 176, 32]],
    [1.0, [255, 64, 64]],
  ];
  for (let i = 1; i < stops.length; ++i) {
    if (u <= stops[i][0]) {
      const [u0, c0] = stops[i - 1];
      const [u1, c1] = stops[i];
      const w = (u - u0) / (u1 - u0);
      return c0.map((c, k) => Math.round(c + w * (c1[k] - c)));
    }
  }
  return stops[stops.length - 1][1];
}
