// Pure helpers of the editor: hit tests and the shapes tools produce (world metres).
import type { Obstacle } from "../../core/store";

export function rectangle(a: [number, number], b: [number, number]): [number, number][] {
  const [x0, x1] = [Math.min(a[0], b[0]), Math.max(a[0], b[0])];
  const [y0, y1] = [Math.min(a[1], b[1]), Math.max(a[1], b[1])];
  return [
    [x0, y0],
    [x1, y0],
    [x1, y1],
    [x0, y1],
  ];
}

function insidePolygon(pts: [number, number][], x: number, y: number): boolean {
  let inside = false;
  for (let i = 0, j = pts.length - 1; i < pts.length; j = i++) {
    const pi = pts[i];
    const pj = pts[j];
    if (!pi || !pj) continue;
    if (pi[1] > y !== pj[1] > y && x < ((pj[0] - pi[0]) * (y - pi[1])) / (pj[1] - pi[1]) + pi[0]) {
      inside = !inside;
    }
  }
  return inside;
}

function segmentDistance(p: [number, number], a: [number, number], b: [number, number]): number {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const len2 = dx * dx + dy * dy;
  const t = len2 === 0 ? 0 : Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2));
  return Math.hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy));
}

export function obstacleAt(obstacles: Obstacle[], x: number, y: number): Obstacle | null {
  for (let k = obstacles.length - 1; k >= 0; k--) {
    const o = obstacles[k];
    if (!o) continue;
    if (o.type === "circle" && o.center) {
      if (Math.hypot(x - o.center[0], y - o.center[1]) <= (o.radius_m ?? 0)) return o;
    } else if (o.type === "polygon" && o.points) {
      if (insidePolygon(o.points, x, y)) return o;
    } else if (o.points) {
      const half = Math.max(0.1, (o.thickness_m ?? 0.1) / 2);
      for (let i = 1; i < o.points.length; i++) {
        const a = o.points[i - 1];
        const b = o.points[i];
        if (a && b && segmentDistance([x, y], a, b) <= half) return o;
      }
    }
  }
  return null;
}
