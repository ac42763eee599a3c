// How a run reads in the summary card and the history list.
import type { RunRecord } from "./types";

export const reached = (r: RunRecord): boolean => r.result === "reached";

// "reached", or "not reached: timeout (no progress for 30 s)".
export function outcome(r: RunRecord): string {
  if (reached(r)) return "reached";
  const why = r.reason && r.reason !== r.result ? ` (${r.reason})` : "";
  return `not reached: ${r.result}${why}`;
}

export function duration(s: number): string {
  if (!Number.isFinite(s)) return "--";
  if (s < 60) return `${s.toFixed(1)} s`;
  const m = Math.floor(s / 60);
  return `${m}:${String(Math.round(s - 60 * m)).padStart(2, "0")} min`;
}

export const metres = (m: number): string => (Number.isFinite(m) ? `${m.toFixed(2)} m` : "--");

// The local clock time a run ended (the date too when it is not today).
export function endedAt(utc: string): string {
  const d = new Date(utc);
  if (Number.isNaN(d.getTime())) return utc;
  const today = new Date().toDateString() === d.toDateString();
  return today ? d.toLocaleTimeString() : d.toLocaleString();
}
