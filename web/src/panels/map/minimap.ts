// The minimap: the whole map small in a corner, the main view as a rectangle on it; a click
// or a drag on it moves the main view there. Shown only when part of the map is out of view.
import type { View } from "../../core/panel";
import type { WorldMap } from "../../core/store";
import { el } from "../../core/panel";
import { type Ctx2D, drawWorld } from "./layers";

const MAX_W_PX = 200;
const MAX_H_PX = 120;

// The part of the world the main canvas shows, in metres.
export function visibleBounds(v: View, w: number, h: number): { xmin: number; ymin: number; xmax: number; ymax: number } {
  const hw = w / 2 / v.scale;
  const hh = h / 2 / v.scale;
  return { xmin: v.cx - hw, xmax: v.cx + hw, ymin: v.cy - hh, ymax: v.cy + hh };
}

// Whether some of the map lies outside the view (then the minimap helps).
export function mapExceedsView(m: WorldMap, v: View, w: number, h: number): boolean {
  const b = m.bounds;
  const s = visibleBounds(v, w, h);
  const eps = 1e-6;
  return b.xmin < s.xmin - eps || b.xmax > s.xmax + eps || b.ymin < s.ymin - eps || b.ymax > s.ymax + eps;
}

export interface Minimap {
  canvas: HTMLCanvasElement;
  // Redraw for the world and the main view (hidden when the whole map is in view).
  draw: (m: WorldMap | null, main: View, w: number, h: number) => void;
  dispose: () => void;
}

// `moveTo(x, y)` centres the main view on a world point.
export function createMinimap(moveTo: (x: number, y: number) => void): Minimap {
  const canvas = el("canvas", { id: "map-minimap", "data-testid": "minimap", title: "click or drag to move the view" });
  canvas.hidden = true;
  // The minimap's own view: the whole map in the small canvas.
  const mini: View = { cx: 0, cy: 0, scale: 1 };
  let cache: HTMLCanvasElement | null = null;
  let cachedFor: WorldMap | null = null;

  const layout = (m: WorldMap): void => {
    const b = m.bounds;
    const bw = Math.max(1e-3, b.xmax - b.xmin);
    const bh = Math.max(1e-3, b.ymax - b.ymin);
    mini.scale = Math.min(MAX_W_PX / bw, MAX_H_PX / bh);
    mini.cx = (b.xmin + b.xmax) / 2;
    mini.cy = (b.ymin + b.ymax) / 2;
    const w = Math.max(20, Math.round(bw * mini.scale));
    const h = Math.max(20, Math.round(bh * mini.scale));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
      canvas.style.width = `${w}px`;
      canvas.style.height = `${h}px`;
    }
  };

  // The map at minimap size, drawn once per map (a large map has hundreds of obstacles).
  const worldImage = (m: WorldMap): HTMLCanvasElement => {
    if (cache === null) cache = document.createElement("canvas");
    if (cachedFor !== m || cache.width !== canvas.width || cache.height !== canvas.height) {
      cache.width = canvas.width;
      cache.height = canvas.height;
      const g = cache.getContext("2d");
      if (g) {
        g.fillStyle = "#f7f7f2";
        g.fillRect(0, 0, cache.width, cache.height);
        drawWorld(g, mini, cache.width, cache.height, { ...m, starts: [], access_points: [] });
      }
      cachedFor = m;
    }
    return cache;
  };

  const drawView = (g: Ctx2D, main: View, w: number, h: number): void => {
    const s = { hw: w / 2 / main.scale, hh: h / 2 / main.scale };
    const px = (main.cx - s.hw - mini.cx) * mini.scale + canvas.width / 2;
    const py = canvas.height / 2 - (main.cy + s.hh - mini.cy) * mini.scale;
    g.strokeStyle = "#e63946";
    g.lineWidth = 2;
    g.strokeRect(px, py, 2 * s.hw * mini.scale, 2 * s.hh * mini.scale);
    g.fillStyle = "rgba(230, 57, 70, 0.08)";
    g.fillRect(px, py, 2 * s.hw * mini.scale, 2 * s.hh * mini.scale);
  };

  const draw = (m: WorldMap | null, main: View, w: number, h: number): void => {
    const show = m !== null && mapExceedsView(m, main, w, h);
    canvas.hidden = !show;
    if (!show || m === null) return;
    layout(m);
    const g = canvas.getContext("2d");
    if (!g) return;
    g.drawImage(worldImage(m), 0, 0);
    drawView(g, main, w, h);
    const vb = visibleBounds(main, w, h);
    canvas.dataset["view"] = [vb.xmin, vb.ymin, vb.xmax, vb.ymax].map((v) => v.toFixed(2)).join(",");
    canvas.dataset["mini"] = `${mini.cx.toFixed(3)},${mini.cy.toFixed(3)},${mini.scale.toFixed(4)}`;
  };

  let dragging = false;
  const go = (ev: PointerEvent): void => {
    const r = canvas.getBoundingClientRect();
    // CSS pixels to canvas pixels (the same unless the page is zoomed).
    const px = ((ev.clientX - r.left) * canvas.width) / Math.max(1, r.width);
    const py = ((ev.clientY - r.top) * canvas.height) / Math.max(1, r.height);
    moveTo((px - canvas.width / 2) / mini.scale + mini.cx, (canvas.height / 2 - py) / mini.scale + mini.cy);
  };
  const down = (ev: PointerEvent): void => {
    ev.stopPropagation();
    dragging = true;
    canvas.setPointerCapture(ev.pointerId);
    go(ev);
  };
  const move = (ev: PointerEvent): void => {
    if (dragging) go(ev);
  };
  const up = (ev: PointerEvent): void => {
    dragging = false;
    if (canvas.hasPointerCapture(ev.pointerId)) canvas.releasePointerCapture(ev.pointerId);
  };
  canvas.addEventListener("pointerdown", down);
  canvas.addEventListener("pointermove", move);
  canvas.addEventListener("pointerup", up);
  canvas.addEventListener("pointercancel", up);
  return {
    canvas,
    draw,
    dispose: () => canvas.remove(),
  };
}
