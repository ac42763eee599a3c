// One input's membership functions with uPlot: the hand-tuned terms dashed, a learned
// set's solid, a term's colour the same in both so the eye pairs them. The curves are the
// server's samples of the networks' own functions (GET /api/behaviours), not recomputed.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import type { TermCurveOut } from "../../generated/api";
import { termColor as color } from "../../core/membership";
import { membershipOptions } from "../../core/membership_plot";
import { el } from "../../core/panel";

export interface ChartSpec {
  input: string;
  x: number[];
  hand: TermCurveOut[];
  learned: TermCurveOut[] | null;
  learnedName: string | null;
}

export interface Chart {
  box: HTMLElement;
  destroy: () => void;
}

export function membershipChart(spec: ChartSpec): Chart {
  const learned = spec.learned ?? [];
  const box = el("div", {
    class: "beh-chart",
    "data-input": spec.input,
    "data-hand-curves": String(spec.hand.length),
    "data-learned-curves": String(learned.length),
    "data-learned-set": spec.learnedName ?? "",
  });
  const series: uPlot.Series[] = [{ label: spec.input }];
  spec.hand.forEach((t, i) => series.push({ label: `${t.label} hand-tuned`, stroke: color(i), width: 1.5, dash: [6, 4] }));
  learned.forEach((t, i) => series.push({ label: `${t.label} ${spec.learnedName ?? "learned"}`, stroke: color(i), width: 2 }));
  const data = [spec.x, ...spec.hand.map((t) => t.mu), ...learned.map((t) => t.mu)] as uPlot.AlignedData;
  const plot = new uPlot(membershipOptions(spec.input, series), data, box);
  const key = el("div", { class: "readout beh-key" });
  spec.hand.forEach((t, i) => {
    const item = el("span", {}, `${t.label} `);
    item.style.color = color(i);
    key.append(item);
  });
  key.append(el("span", {}, spec.learnedName ? `· dashed: hand-tuned, solid: ${spec.learnedName}` : "· hand-tuned"));
  box.append(key);
  return { box, destroy: () => plot.destroy() };
}
