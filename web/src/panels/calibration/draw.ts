// The wizard's scatter: the raw horizontal readings, the fitted ellipse and the corrected
// readings drawn about the same centre with the circle they should lie on. A pure function
// of what GET /api/calibration answered.
import type { CalibrationOut } from "../../generated/api";

const RAW = "#8d99ae";
const ELLIPSE = "#1d3557";
const CORRECTED = "#2a9d8f";

export function drawCalibration(canvas: HTMLCanvasElement, cal: CalibrationOut | null): void {
  const ctx = canvas.getContext("2d");
  if (!ctx) return;
  const w = canvas.width;
  const h = canvas.height;
  ctx.clearRect(0, 0, w, h);
  ctx.fillStyle = "#fafafa";
  ctx.fillRect(0, 0, w, h);
  const raw = cal?.readings_ut ?? [];
  const fit = cal?.fit ?? null;
  if (raw.length === 0) {
    ctx.fillStyle = "#777";
    ctx.font = "12px system-ui";
    ctx.fillText("no readings yet: start a calibration", 10, h / 2);
    return;
  }
  // The view: every raw point and the corrected circle in view, equal scales on x and y.
  const cx = fit ? (fit.hard_iron_ut[0] ?? 0) : mean(raw.map((p) => p[0] ?? 0));
  const cy = fit ? (fit.hard_iron_ut[1] ?? 0) : mean(raw.map((p) => p[1] ?? 0));
  let reach = fit ? fit.field_ut : 1;
  for (const p of raw) reach = Math.max(reach, Math.abs((p[0] ?? 0) - cx), Math.abs((p[1] ?? 0) - cy));
  const scale = (0.45 * Math.min(w, h)) / Math.max(reach, 1e-6);
  // Body x (forward) to the right, body y (right) downwards: the FRD frame seen from above.
  const px = (x: number): number => w / 2 + (x - cx) * scale;
  const py = (y: number): number => h / 2 + (y - cy) * scale;
  ctx.strokeStyle = "#ddd";
  ctx.beginPath();
  ctx.moveTo(0, h / 2);
  ctx.lineTo(w, h / 2);
  ctx.moveTo(w / 2, 0);
  ctx.lineTo(w / 2, h);
  ctx.stroke();
  ctx.fillStyle = RAW;
  for (const p of raw) ctx.fillRect(px(p[0] ?? 0) - 1.5, py(p[1] ?? 0) - 1.5, 3, 3);
  if (!fit) return;
  if (fit.kind === "planar") {
    const [a = 0, b = 0] = fit.semi_axes_ut;
    ctx.strokeStyle = ELLIPSE;
    ctx.lineWidth = fit.passed ? 2 : 1;
    ctx.setLineDash(fit.passed ? [] : [5, 4]);
    ctx.beginPath();
    ctx.ellipse(px(cx), py(cy), a * scale, b * scale, (fit.major_axis_deg * Math.PI) / 180, 0, 2 * Math.PI);
    ctx.stroke();
  }
  ctx.fillStyle = CORRECTED;
  for (const p of cal?.corrected_ut ?? []) ctx.fillRect(px(cx + (p[0] ?? 0)) - 1, py(cy + (p[1] ?? 0)) - 1, 2, 2);
  ctx.strokeStyle = CORRECTED;
  ctx.lineWidth = 1;
  ctx.setLineDash([3, 3]);
  ctx.beginPath();
  ctx.arc(px(cx), py(cy), fit.field_ut * scale, 0, 2 * Math.PI);
  ctx.stroke();
  ctx.setLineDash([]);
  ctx.font = "11px system-ui";
  let x = 6;
  for (const [colour, label] of [
    [RAW, "● raw"],
    [ELLIPSE, "◯ fitted ellipse"],
    [CORRECTED, "● corrected, on the circle"],
  ] as const) {
    ctx.fillStyle = colour;
    ctx.fillText(label, x, 14);
    x += ctx.measureText(label).width + 10;
  }
}

function mean(xs: number[]): number {
  return xs.length ? xs.reduce((s, x) => s + x, 0) / xs.length : 0;
}
