// The map's measuring layer: the scale bar's length and the metric grid's spacing for a zoom
// (pure functions of pixels per metre), and the grid drawn under the map.
import type { View } from "../../core/panel";
import { type Ctx2D, toScreen, toWorld } from "./layers";

// Lengths a person reads at a glance: 1, 2 and 5 times a power of ten, in metres.
const MANTISSAS = [1, 2, 5];

// The longest 1-2-5 length (m) whose bar fits in `maxPx` pixels at `scale` px/m.
export function scaleBarLength(scale: number, maxPx = 120): number {
  const fit = maxPx / scale;
  let best = 0;
  for (let e = Math.floor(Math.log10(fit)) - 1; e <= Math.ceil(Math.log10(fit)); e++) {
    for (const m of MANTISSAS) {
      const len = m * 10 ** e;
      if (len <= fit * (1 + 1e-9)) best = Math.max(best, len);
    }
  }
  return best;
}

export interface GridSpacing {
  minor_m: number; // thin lines
  major_m: number; // labelled lines: 5 × a 1 or 2 minor step, 2 × a 5
}

// The finest 1-2-5 spacing at least `minPx` apart on screen, and its labelled multiple.
export function gridSpacing(scale: number, minPx = 12): GridSpacing {
  const need = minPx / scale;
  let e = Math.floor(Math.log10(need));
  for (;;) {
    for (const m of MANTISSAS) {
      const minor = m * 10 ** e;
      if (minor >= need * (1 - 1e-9)) return { minor_m: minor, major_m: minor * (m === 5 ? 2 : 5) };
    }
    e++;
  }
}

// A length as the bar and the labels show it: "0.5 m", "2 m", "10 m", "1 km".
export function formatLength(m: number): string {
  if (m >= 1000) return `${trim(m / 1000)} km`;
  return `${trim(m)} m`;
}

export function trim(v: number): string {
  return String(Number(v.toFixed(3)));
}

// The corner where the top row's and the left column's labels would overlap.
const LABEL_GAP_PX = 36;

// The metric grid over the visible part of the world; labels on the major lines along the
// top and left edges. Answers the spacing it drew.
export function drawMetricGrid(g: Ctx2D, v: View, w: number, h: number): GridSpacing {
  const sp = gridSpacing(v.scale);
  const [x0, y0] = toWorld(v, w, h, 0, h);
  const [x1, y1] = toWorld(v, w, h, w, 0);
  const isMajor = (k: number): boolean => Math.abs(k * sp.minor_m / sp.major_m - Math.round(k * sp.minor_m / sp.major_m)) < 1e-6;
  g.lineWidth = 1;
  g.font = "10px system-ui, sans-serif";
  g.fillStyle = "rgba(40, 40, 40, 0.7)";
  for (let k = Math.ceil(x0 / sp.minor_m); k * sp.minor_m <= x1; k++) {
    const x = k * sp.minor_m;
    const [px] = toScreen(v, w, h, x, 0);
    const major = isMajor(k);
    g.strokeStyle = major ? "rgba(29, 53, 87, 0.22)" : "rgba(29, 53, 87, 0.08)";
    g.beginPath();
    g.moveTo(Math.round(px) + 0.5, 0);
    g.lineTo(Math.round(px) + 0.5, h);
    g.stroke();
    if (major && px > LABEL_GAP_PX) g.fillText(formatLength(x), px + 3, 11);
  }
  for (let k = Math.ceil(y0 / sp.minor_m); k * sp.minor_m <= y1; k++) {
    const y = k * sp.minor_m;
    const [, py] = toScreen(v, w, h, 0, y);
    const major = isMajor(k);
    g.strokeStyle = major ? "rgba(29, 53, 87, 0.22)" : "rgba(29, 53, 87, 0.08)";
    g.beginPath();
    g.moveTo(0, Math.round(py) + 0.5);
    g.lineTo(w, Math.round(py) + 0.5);
    g.stroke();
    if (major && py > LABEL_GAP_PX / 2) g.fillText(formatLength(y), 3, py - 3);
  }
  return sp;
}
