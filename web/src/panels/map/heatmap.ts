// The WiFi survey's layer on the map (server/survey.py): the position-error bound of RSSI
// localisation per cell as a heat map (green where the bound is small, red where large,
// clear beyond the scale's top), the suggested access point (a star) and the candidate AP
// the operator drags (a ring; dragging it asks the survey panel for the new map).
// The survey panel owns the data (`surveyLayer`); the map panel draws it and routes the
// pointer here first (mountHeatmap), so a drag on the candidate does not pan the map.
import type { HeatmapOut } from "../../generated/api";
import type { View } from "../../core/panel";
import { toScreen, toWorld, type Ctx2D } from "./layers";

export interface SurveyLayer {
  heat: HeatmapOut | null;
  visible: boolean;
  // The bound shown at the red end of the colour scale (m).
  scaleTopM: number;
  suggested: [number, number] | null;
  candidate: [number, number] | null;
  // The candidate moved (final: the drag ended); set by the survey panel.
  onCandidate: ((x: number, y: number, final: boolean) => void) | null;
  redraw: () => void;
}

export const surveyLayer: SurveyLayer = {
  heat: null,
  visible: true,
  scaleTopM: 5,
  suggested: null,
  candidate: null,
  onCandidate: null,
  redraw: () => undefined,
};

const GRAB_PX = 12;

// Bound (m) -> RGBA: green (0) through yellow to red (scaleTopM and beyond).
export function boundColour(boundM: number, topM: number): [number, number, number, number] {
  const t = Math.max(0, Math.min(1, boundM / topM));
  const r = t < 0.5 ? Math.round(510 * t) : 255;
  const g = t < 0.5 ? 200 : Math.round(200 * (2 - 2 * t));
  return [r, g, 40, 130];
}

let image: HTMLCanvasElement | null = null;
let imageFor: HeatmapOut | null = null;
let imageTop = 0;

function heatImage(heat: HeatmapOut, topM: number): HTMLCanvasElement | null {
  if (image === null) image = document.createElement("canvas");
  if (imageFor === heat && imageTop === topM) return image;
  image.width = heat.cols;
  image.height = heat.rows;
  const g = image.getContext("2d");
  if (g === null) return null;
  const img = g.createImageData(heat.cols, heat.rows);
  for (let r = 0; r < heat.rows; r++) {
    // Row 0 of the data is the southern edge; row 0 of an image is its top.
    const out = (heat.rows - 1 - r) * heat.cols;
    for (let c = 0; c < heat.cols; c++) {
      const [R, G, B, A] = boundColour(heat.bound_m[r * heat.cols + c] ?? heat.max_bound_m, topM);
      const k = 4 * (out + c);
      img.data[k] = R;
      img.data[k + 1] = G;
      img.data[k + 2] = B;
      img.data[k + 3] = A;
    }
  }
  g.putImageData(img, 0, 0);
  imageFor = heat;
  imageTop = topM;
  return image;
}

function star(g: Ctx2D, x: number, y: number, r: number): void {
  g.beginPath();
  for (let i = 0; i < 10; i++) {
    const a = -Math.PI / 2 + (i * Math.PI) / 5;
    const rr = i % 2 === 0 ? r : r * 0.45;
    if (i === 0) g.moveTo(x + rr * Math.cos(a), y + rr * Math.sin(a));
    else g.lineTo(x + rr * Math.cos(a), y + rr * Math.sin(a));
  }
  g.closePath();
}

export function drawHeatmap(g: Ctx2D, v: View, w: number, h: number): number {
  const L = surveyLayer;
  if (!L.visible) return 0;
  let cells = 0;
  if (L.heat !== null) {
    const pic = heatImage(L.heat, L.scaleTopM);
    if (pic !== null) {
      const x1 = L.heat.x0_m + L.heat.cols * L.heat.cell_m;
      const y1 = L.heat.y0_m + L.heat.rows * L.heat.cell_m;
      const [px0, py1] = toScreen(v, w, h, L.heat.x0_m, y1);
      const [px1, py0] = toScreen(v, w, h, x1, L.heat.y0_m);
      g.save();
      g.imageSmoothingEnabled = false;
      g.drawImage(pic, px0, py1, px1 - px0, py0 - py1);
      g.restore();
      cells = L.heat.rows * L.heat.cols;
    }
  }
  if (L.suggested !== null) {
    const [x, y] = toScreen(v, w, h, L.suggested[0], L.suggested[1]);
    star(g, x, y, 10);
    g.fillStyle = "#f4a261";
    g.strokeStyle = "#7c2d12";
    g.lineWidth = 1.5;
    g.fill();
    g.stroke();
  }
  if (L.candidate !== null) {
    const [x, y] = toScreen(v, w, h, L.candidate[0], L.candidate[1]);
    g.canvas.dataset["candidatePx"] = `${x.toFixed(1)},${y.toFixed(1)}`; // for tests: where to grab it
    g.beginPath();
    g.arc(x, y, 9, 0, 2 * Math.PI);
    g.strokeStyle = "#1d4ed8";
    g.lineWidth = 3;
    g.stroke();
    g.beginPath();
    g.arc(x, y, 2.5, 0, 2 * Math.PI);
    g.fillStyle = "#1d4ed8";
    g.fill();
  }
  return cells;
}

// Pointer handling on the map canvas, ahead of the map's own (capture phase): a press on the
// candidate drags it. Returns the dispose function.
export function mountHeatmap(canvas: HTMLCanvasElement, v: View, schedule: () => void): () => void {
  surveyLayer.redraw = schedule;
  let dragging = false;
  const world = (ev: PointerEvent): [number, number] => {
    const r = canvas.getBoundingClientRect();
    return toWorld(v, canvas.width, canvas.height, ev.clientX - r.left, ev.clientY - r.top);
  };
  const onCandidate = (ev: PointerEvent): boolean => {
    const c = surveyLayer.candidate;
    if (c === null || !surveyLayer.visible) return false;
    const r = canvas.getBoundingClientRect();
    const [px, py] = toScreen(v, canvas.width, canvas.height, c[0], c[1]);
    return Math.hypot(ev.clientX - r.left - px, ev.clientY - r.top - py) <= GRAB_PX;
  };
  const down = (ev: PointerEvent): void => {
    if (ev.button !== 0 || !onCandidate(ev)) return;
    dragging = true;
    canvas.setPointerCapture?.(ev.pointerId);
    ev.stopImmediatePropagation();
  };
  const move = (ev: PointerEvent): void => {
    if (!dragging) return;
    ev.stopImmediatePropagation();
    const [x, y] = world(ev);
    surveyLayer.candidate = [x, y];
    surveyLayer.onCandidate?.(x, y, false);
    schedule();
  };
  const up = (ev: PointerEvent): void => {
    if (!dragging) return;
    dragging = false;
    ev.stopImmediatePropagation();
    const [x, y] = world(ev);
    surveyLayer.candidate = [x, y];
    surveyLayer.onCandidate?.(x, y, true);
    schedule();
  };
  const opts = { capture: true };
  canvas.addEventListener("pointerdown", down, opts);
  canvas.addEventListener("pointermove", move, opts);
  canvas.addEventListener("pointerup", up, opts);
  return () => {
    canvas.removeEventListener("pointerdown", down, opts);
    canvas.removeEventListener("pointermove", move, opts);
    canvas.removeEventListener("pointerup", up, opts);
    surveyLayer.redraw = () => undefined;
  };
}
