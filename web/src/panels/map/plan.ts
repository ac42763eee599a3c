// The plan layer: the global path the planner hands the local controller (world metres,
// robot first, goal last) and the carrot on it. A function of the state's `plan`, its
// `plan_path_m` (the points, a key of their own) and the view only; null (the planner
// `none`) or a plan without points draws nothing.
import type { PlanOut } from "../../generated/api";
import type { View } from "../../core/panel";
import { type Ctx2D, path, toScreen } from "./layers";

const PLAN_COLOR = "#38b000";
// A path the robot is not driving along (no path any more, stuck, error): dashed and faint.
const IDLE_COLOR = "rgba(56, 176, 0, 0.5)";

function finitePoint(p: (number | null)[] | null | undefined): [number, number] | null {
  const x = p?.[0];
  const y = p?.[1];
  return typeof x === "number" && typeof y === "number" && Number.isFinite(x) && Number.isFinite(y) ? [x, y] : null;
}

// The plan's points that can be drawn (the wire turns non-finite numbers into null).
export function planPoints(points: (number | null)[][] | null): [number, number][] {
  if (points === null) return [];
  const out: [number, number][] = [];
  for (const p of points) {
    const xy = finitePoint(p);
    if (xy) out.push(xy);
  }
  return out;
}

// Draws the path and the carrot; returns the number of path points drawn (0: none).
export function drawPlan(
  g: Ctx2D,
  v: View,
  w: number,
  h: number,
  plan: PlanOut | null,
  points: (number | null)[][] | null,
): number {
  if (plan === null) return 0;
  const pts = planPoints(points);
  const following = plan.status === "following";
  let drawn = 0;
  if (pts.length >= 2) {
    g.strokeStyle = following ? PLAN_COLOR : IDLE_COLOR;
    g.lineWidth = 2.5;
    g.lineJoin = "round";
    if (!following) g.setLineDash([6, 4]);
    path(g, v, w, h, pts, false);
    g.stroke();
    g.setLineDash([]);
    g.lineJoin = "miter";
    drawn = pts.length;
  }
  const carrot = finitePoint(plan.carrot_xy_m);
  if (carrot) {
    const [px, py] = toScreen(v, w, h, carrot[0], carrot[1]);
    g.fillStyle = PLAN_COLOR;
    g.strokeStyle = "#fff";
    g.lineWidth = 1.5;
    g.beginPath();
    g.moveTo(px, py - 5);
    g.lineTo(px + 5, py);
    g.lineTo(px, py + 5);
    g.lineTo(px - 5, py);
    g.closePath();
    g.fill();
    g.stroke();
  }
  return drawn;
}
