// The map as an instrument: a scale bar and a metric grid (toggled), the world coordinates
// and the certainty-grid cell under the cursor, follow-the-robot, fit-to-map, and the
// minimap (./minimap.ts). The map panel calls these hooks from its draw; everything here
// reads the panel's one `View` and writes it only to follow, fit or jump to a minimap point.
import "./instrument.css";
import type { ConsoleState } from "../../core/store";
import { el, type PanelContext, type View } from "../../core/panel";
import type { GridFrame } from "../../core/grid";
import { type Ctx2D, toWorld } from "./layers";
import { createMinimap } from "./minimap";
import { drawMetricGrid, formatLength, scaleBarLength, trim } from "./scale";

export interface Instrument {
  // Before drawing: keep the robot centred while following.
  follow: (s: ConsoleState) => void;
  // Under the map: the metric grid (when on).
  drawUnder: (g: Ctx2D, w: number, h: number) => void;
  // After drawing: the scale bar, the minimap, the view for tests.
  drawOver: (s: ConsoleState, w: number, h: number) => void;
  // The operator panned by hand: following stops.
  panned: () => void;
  // Zoom by `factor` keeping the world point under canvas pixel (px, py) where it is (the
  // robot stays in the middle while following).
  zoomAt: (factor: number, px: number, py: number) => void;
  dispose: () => void;
}

// The certainty grid's (row, column) under a world point, or null off the grid.
export function cellAt(grid: GridFrame | null, x: number, y: number): [number, number] | null {
  if (grid === null) return null;
  const c = Math.floor((x - grid.originX) / grid.cellM);
  const r = Math.floor((y - grid.originY) / grid.cellM);
  if (r < 0 || c < 0 || r >= grid.rows || c >= grid.cols) return null;
  return [r, c];
}

export function mountInstrument(
  ctx: PanelContext,
  canvas: HTMLCanvasElement,
  view: View,
  hooks: { fit: () => void; schedule: () => void },
): Instrument {
  let gridOn = true;
  let following = false;
  const bar = el("div", { class: "map-tools", id: "map-tools" });
  const gridButton = el("button", { id: "map-grid", class: "active", title: "metric grid on or off" }, "Grid");
  const followButton = el("button", { id: "map-follow", title: "keep the robot in the middle (panning by hand stops it)" }, "Follow");
  const fitButton = el("button", { id: "map-fit", title: "show the whole map" }, "Fit");
  bar.append(gridButton, followButton, fitButton);
  const setFollow = (on: boolean): void => {
    following = on;
    followButton.classList.toggle("active", on);
    canvas.dataset["follow"] = String(on);
  };
  setFollow(false);
  gridButton.onclick = () => {
    gridOn = !gridOn;
    gridButton.classList.toggle("active", gridOn);
    hooks.schedule();
  };
  followButton.onclick = () => {
    setFollow(!following);
    hooks.schedule();
  };
  fitButton.onclick = () => {
    setFollow(false);
    hooks.fit();
  };

  const scaleBox = el("div", { class: "map-scale", id: "map-scale" });
  const scaleBar = el("div", { class: "map-scale-bar" });
  const scaleText = el("span", { id: "map-scale-text" });
  scaleBox.append(scaleBar, scaleText);
  const cursor = el("div", { class: "map-cursor readout", id: "map-cursor" }, "x — · y —");
  const minimap = createMinimap((x, y) => {
    setFollow(false);
    view.cx = x;
    view.cy = y;
    hooks.schedule();
  });
  ctx.root.classList.add("map-instrument");
  ctx.root.append(bar, scaleBox, cursor, minimap.canvas);

  // The readout under the cursor: world metres and the certainty grid's cell.
  let lastPointer: [number, number] | null = null;
  const showCursor = (): void => {
    if (lastPointer === null) return;
    const [x, y] = toWorld(view, canvas.width, canvas.height, lastPointer[0], lastPointer[1]);
    // The certainty grid is a window around the robot: most of a large map is off it.
    const grid = ctx.store.value.grid;
    const cell = cellAt(grid, x, y);
    const cellText = cell !== null ? ` · cell ${cell[0]}, ${cell[1]}` : grid === null ? "" : " · off the grid";
    cursor.textContent = `x ${x.toFixed(2)} m · y ${y.toFixed(2)} m${cellText}`;
    cursor.dataset["x"] = x.toFixed(3);
    cursor.dataset["y"] = y.toFixed(3);
    cursor.dataset["cell"] = cell === null ? "" : cell.join(",");
  };
  const onMove = (ev: PointerEvent): void => {
    const r = canvas.getBoundingClientRect();
    lastPointer = [ev.clientX - r.left, ev.clientY - r.top];
    showCursor();
  };
  const onLeave = (): void => {
    lastPointer = null;
    cursor.textContent = "x — · y —";
  };
  canvas.addEventListener("pointermove", onMove);
  canvas.addEventListener("pointerleave", onLeave);

  let lastScale = -1;
  return {
    follow: (s) => {
      if (!following || s.state === null) return;
      view.cx = s.state.pose_true.x_m;
      view.cy = s.state.pose_true.y_m;
    },
    drawUnder: (g, w, h) => {
      if (!gridOn) {
        canvas.dataset["gridStep"] = "";
        return;
      }
      const sp = drawMetricGrid(g, view, w, h);
      canvas.dataset["gridStep"] = `${trim(sp.minor_m)},${trim(sp.major_m)}`;
    },
    drawOver: (s, w, h) => {
      if (view.scale !== lastScale) {
        lastScale = view.scale;
        const len = scaleBarLength(view.scale);
        scaleBar.style.width = `${(len * view.scale).toFixed(1)}px`;
        scaleText.textContent = formatLength(len);
        scaleBox.dataset["lengthM"] = trim(len);
      }
      minimap.draw(s.world, view, w, h);
      const gr = s.grid; // where the grid lies, for tests: origin x, y (m), cell (m), rows, cols
      canvas.dataset["gridFrame"] = gr === null ? "" : [gr.originX, gr.originY, gr.cellM, gr.rows, gr.cols].join(",");
      canvas.dataset["view"] = `${view.cx.toFixed(4)},${view.cy.toFixed(4)},${view.scale.toFixed(4)}`;
      showCursor(); // the world moved under a still cursor (zoom, follow)
    },
    panned: () => setFollow(false),
    zoomAt: (factor, px, py) => {
      const [x, y] = toWorld(view, canvas.width, canvas.height, px, py);
      view.scale *= factor;
      if (following) return;
      const [x2, y2] = toWorld(view, canvas.width, canvas.height, px, py);
      view.cx += x - x2;
      view.cy += y - y2;
    },
    dispose: () => {
      canvas.removeEventListener("pointermove", onMove);
      canvas.removeEventListener("pointerleave", onLeave);
      minimap.dispose();
      bar.remove();
      scaleBox.remove();
      cursor.remove();
    },
  };
}
