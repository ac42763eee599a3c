// The replay layer (a console started by `nfnav replay`): the recorded path of the file shown
// up to the time shown (the whole path faint), a second recording's path so far and where it
// is, and a legend naming both. The path shown comes from GET /api/trajectory and the second
// recording's from GET /api/replay, each read once: a seek would cut a trail built from the
// deltas, and a path resent with every state would be most of the stream.
import type { ReplayPathOut, ReplayState, TrajectoryOut } from "../../generated/api";
import type { View } from "../../core/panel";
import { OTHER_COLOUR, PRIMARY_COLOUR } from "../replay/colours";
import { type Ctx2D, drawTrail, toScreen } from "./layers";

const FAINT = "rgba(29, 53, 87, 0.22)";

// The recorded path's points at or before `timeS` (the trajectory's times are in order).
export function pathUpTo(t: TrajectoryOut | null, timeS: number): [number, number][] {
  if (t === null) return [];
  const out: [number, number][] = [];
  for (let i = 0; i < t.time_s.length; i++) {
    const ti = t.time_s[i];
    const x = t.x_m[i];
    const y = t.y_m[i];
    if (ti === undefined || x === undefined || y === undefined || ti > timeS + 1e-6) break;
    out.push([x, y]);
  }
  return out;
}

export function allPoints(t: TrajectoryOut | null): [number, number][] {
  if (t === null) return [];
  return t.x_m.map((x, i) => [x, t.y_m[i] ?? 0] as [number, number]);
}

// A second recording's path up to its time `timeS` (its points' times are in order).
export function otherPathUpTo(path: ReplayPathOut | undefined, timeS: number): [number, number][] {
  if (path === undefined) return [];
  const out: [number, number][] = [];
  for (let i = 0; i < path.time_s.length; i++) {
    const ti = path.time_s[i];
    const p = path.xy_m[i];
    if (ti === undefined || p === undefined || ti > timeS + 1e-6) break;
    out.push([p[0] ?? 0, p[1] ?? 0]);
  }
  return out;
}

// Draws the layer; returns [points of the path shown, points of the other recordings].
export function drawReplay(
  g: Ctx2D,
  v: View,
  w: number,
  h: number,
  replay: ReplayState,
  recorded: TrajectoryOut | null,
  paths: ReplayPathOut[],
  controller: string,
): [number, number] {
  drawTrail(g, v, w, h, allPoints(recorded), FAINT);
  const shown = pathUpTo(recorded, replay.time_s);
  drawTrail(g, v, w, h, shown, PRIMARY_COLOUR);
  let others = 0;
  for (const o of replay.others) {
    const pts = otherPathUpTo(
      paths.find((p) => p.file === o.file),
      o.time_s,
    );
    if (o.pose) pts.push([o.pose.x_m, o.pose.y_m]);
    others += pts.length;
    drawTrail(g, v, w, h, pts, OTHER_COLOUR);
    if (o.pose) {
      const [px, py] = toScreen(v, w, h, o.pose.x_m, o.pose.y_m);
      const a = o.pose.heading_rad;
      g.fillStyle = OTHER_COLOUR;
      g.strokeStyle = "#333";
      g.lineWidth = 1;
      g.beginPath();
      g.arc(px, py, 6, 0, 2 * Math.PI);
      g.fill();
      g.stroke();
      g.beginPath();
      g.moveTo(px, py);
      g.lineTo(px + 14 * Math.cos(a), py - 14 * Math.sin(a));
      g.stroke();
    }
  }
  if (replay.others.length > 0) {
    const rows: [string, string][] = [[PRIMARY_COLOUR, `${replay.files[0] ?? ""} (${controller})`]];
    for (const o of replay.others) rows.push([OTHER_COLOUR, `${o.file} (${o.controller})`]);
    drawLegend(g, rows);
  }
  return [shown.length, others];
}

function drawLegend(g: Ctx2D, rows: [string, string][]): void {
  g.font = "12px system-ui, sans-serif";
  const width = Math.max(...rows.map(([, text]) => g.measureText(text).width)) + 40;
  g.fillStyle = "rgba(255, 255, 255, 0.85)";
  g.fillRect(8, 8, width, 8 + 18 * rows.length);
  rows.forEach(([colour, text], i) => {
    const y = 22 + 18 * i;
    g.strokeStyle = colour;
    g.lineWidth = 3;
    g.beginPath();
    g.moveTo(16, y - 4);
    g.lineTo(36, y - 4);
    g.stroke();
    g.fillStyle = "#222";
    g.fillText(text, 42, y);
  });
}
