// RSSI against distance (log axis) for every access point of the survey, each with its
// fitted log-distance curve P0 - 10 γ log10(d) drawn at zero walls.
import type { SurveyOut } from "../../generated/api";

const COLOURS = ["#1d4ed8", "#b91c1c", "#15803d", "#a16207", "#7e22ce", "#0f766e", "#be185d", "#334155"];

export function apColour(i: number): string {
  return COLOURS[i % COLOURS.length] ?? "#334155";
}

export function drawRssiPlot(canvas: HTMLCanvasElement, survey: SurveyOut | null): number {
  const g = canvas.getContext("2d");
  if (g === null) return 0;
  const w = canvas.width;
  const h = canvas.height;
  g.fillStyle = "#ffffff";
  g.fillRect(0, 0, w, h);
  const left = 38;
  const bottom = h - 20;
  const top = 8;
  const right = w - 8;
  g.strokeStyle = "#94a3b8";
  g.strokeRect(left, top, right - left, bottom - top);
  g.fillStyle = "#475569";
  g.font = "10px sans-serif";
  if (survey === null || survey.plot.length === 0) {
    g.fillText("no samples yet: start a survey and drive", left + 8, (top + bottom) / 2);
    return 0;
  }
  let dMax = 1;
  let zMin = Infinity;
  let zMax = -Infinity;
  for (const p of survey.plot) {
    for (const d of p.distance_m) dMax = Math.max(dMax, d);
    for (const z of p.rssi_dbm) {
      zMin = Math.min(zMin, z);
      zMax = Math.max(zMax, z);
    }
  }
  const lMin = Math.log10(0.5);
  const lMax = Math.log10(dMax * 1.1);
  zMin = Math.floor(zMin / 10) * 10;
  zMax = Math.ceil(zMax / 10) * 10;
  const X = (d: number): number => left + ((Math.log10(Math.max(d, 0.5)) - lMin) / (lMax - lMin)) * (right - left);
  const Y = (z: number): number => bottom - ((z - zMin) / Math.max(zMax - zMin, 1)) * (bottom - top);
  for (const d of [1, 2, 5, 10, 20, 50]) {
    if (Math.log10(d) > lMax) break;
    g.fillText(`${d}`, X(d) - 3, h - 6);
  }
  g.fillText("m", right - 10, h - 6);
  g.fillText(`${zMax}`, 4, top + 8);
  g.fillText(`${zMin}`, 4, bottom);
  g.fillText("dBm", 4, (top + bottom) / 2);
  let points = 0;
  survey.plot.forEach((p, i) => {
    g.fillStyle = apColour(i);
    g.globalAlpha = 0.35;
    p.distance_m.forEach((d, k) => {
      const z = p.rssi_dbm[k];
      if (z === undefined) return;
      g.fillRect(X(d) - 1, Y(z) - 1, 2, 2);
      points++;
    });
    g.globalAlpha = 1;
    const fit = survey.fits.find((f) => f.name === p.name);
    if (fit === undefined) return;
    g.strokeStyle = apColour(i);
    g.lineWidth = 2;
    g.beginPath();
    for (let s = 0; s <= 40; s++) {
      const d = 10 ** (lMin + ((lMax - lMin) * s) / 40);
      const z = fit.p0_dbm - 10 * fit.gamma * Math.log10(d);
      if (s === 0) g.moveTo(X(d), Y(z));
      else g.lineTo(X(d), Y(z));
    }
    g.stroke();
  });
  return points;
}
