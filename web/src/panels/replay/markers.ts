// The timeline's event markers as data: where each sits on the track and its colour.
// Pure functions of the replay's events and span, so they are easy to check.
import type { ReplayMarkerOut } from "../../generated/api";

// Colours by kind; kinds not listed (teleop, run, speed, params, ...) are grey.
const COLOURS: Record<string, string> = {
  collision: "#d62828",
  fault: "#d62828",
  estop: "#d62828",
  stop: "#9d0208",
  escape: "#f77f00",
  recovery: "#f77f00",
  replan: "#2a9d8f",
  plan_status: "#2a9d8f",
  goal: "#38b000",
  mode: "#457b9d",
  override: "#457b9d",
  demo: "#7b2cbf",
};

export function markerColour(kind: string): string {
  return COLOURS[kind] ?? "#888";
}

// A time's place along the track, 0 (start) to 1 (end); a span of zero puts it at 0.
export function fraction(timeS: number, startS: number, endS: number): number {
  const span = endS - startS;
  if (!(span > 0)) return 0;
  return Math.min(1, Math.max(0, (timeS - startS) / span));
}

export function markerTitle(m: ReplayMarkerOut): string {
  return `${m.time_s.toFixed(1)} s · ${m.kind}${m.text ? `: ${m.text}` : ""}`;
}
