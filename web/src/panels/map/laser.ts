// The laser layer: the latest scan in the world frame, a faint ray and a dot per echo.
// Beam k ends at origin + r_k (cos a_k, sin a_k); r_k at max_range_m (or null: not finite on
// the wire) means no echo, and such beams are left out. A function of the state's `laser`
// and the view only; null (no laser) draws nothing.
import type { LaserOut } from "../../generated/api";
import type { View } from "../../core/panel";
import { type Ctx2D, toScreen } from "./layers";

const RAY_COLOR = "rgba(214, 40, 160, 0.12)";
const ECHO_COLOR = "rgba(214, 40, 160, 0.9)";
// The wire rounds ranges to 10 um: a range within this of the maximum is "no echo".
const NO_ECHO_TOLERANCE_M = 1e-4;

// The echoes' end points in world metres.
export function laserEchoes(laser: LaserOut | null): [number, number][] {
  if (laser === null) return [];
  const ox = laser.origin_xy_m[0];
  const oy = laser.origin_xy_m[1];
  if (ox === undefined || oy === undefined) return [];
  const out: [number, number][] = [];
  laser.ranges_m.forEach((r, k) => {
    const a = laser.angles_rad[k];
    if (r === null || r === undefined || a === undefined || !Number.isFinite(r)) return;
    if (r >= laser.max_range_m - NO_ECHO_TOLERANCE_M) return;
    out.push([ox + r * Math.cos(a), oy + r * Math.sin(a)]);
  });
  return out;
}

// Draws the echoes; returns how many were drawn.
export function drawLaser(g: Ctx2D, v: View, w: number, h: number, laser: LaserOut | null): number {
  const echoes = laserEchoes(laser);
  if (laser === null || echoes.length === 0) return 0;
  const [px, py] = toScreen(v, w, h, laser.origin_xy_m[0] ?? 0, laser.origin_xy_m[1] ?? 0);
  const ends = echoes.map(([x, y]) => toScreen(v, w, h, x, y));
  g.strokeStyle = RAY_COLOR;
  g.lineWidth = 1;
  g.beginPath();
  for (const [qx, qy] of ends) {
    g.moveTo(px, py);
    g.lineTo(qx, qy);
  }
  g.stroke();
  g.fillStyle = ECHO_COLOR;
  for (const [qx, qy] of ends) g.fillRect(qx - 1.5, qy - 1.5, 3, 3);
  return ends.length;
}
