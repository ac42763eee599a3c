// The run summary: a card that appears when a run ends (the state's `last_run` changes):
// reached or why not, time, path length, collisions, escapes, speed over time, run again.
import "./history.css";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { el, type Panel } from "../../core/panel";
import { duration, metres, outcome, reached } from "./format";
import { lastRunOf, type RunRecord } from "./types";

export const runSummaryPanel: Panel = (ctx) => {
  const root = ctx.root;
  root.hidden = true;
  const close = el("button", { id: "summary-close", class: "summary-close", title: "hide the summary" }, "×");
  const title = el("h2", {}, "Last run");
  title.append(close);
  const result = el("div", { id: "summary-result", class: "summary-result" });
  const facts = el("div", { id: "summary-facts", class: "readout" });
  const where = el("div", { id: "summary-where", class: "readout" });
  const chart = el("div", { id: "summary-speed", class: "plot" });
  const again = el("button", { id: "summary-again", title: "the same map, start, goal, controller and planner again" }, "Run again");
  root.append(title, result, facts, where, chart, again);
  let plot: uPlot | null = null;
  let shown: RunRecord | null = null;
  let seen: RunRecord["id"] | null | undefined; // undefined: no state yet

  const show = (r: RunRecord): void => {
    shown = r;
    root.hidden = false;
    root.dataset["id"] = String(r.id);
    result.textContent = outcome(r);
    result.classList.toggle("ok", reached(r));
    facts.textContent =
      `time ${duration(r.time_s)} · path ${metres(r.path_length_m)} · ` +
      `collisions ${r.collisions} · escapes ${r.escapes}`;
    where.textContent = `${r.map} · ${r.controller} · plan: ${r.planner}`;
    const data: uPlot.AlignedData = [r.series.t_s, r.series.speed_mps];
    chart.dataset["points"] = String(r.series.t_s.length);
    if (plot === null) {
      plot = new uPlot(
        {
          width: 380,
          height: 110,
          // From 0, and 0.1 m/s tall at least: a run that never moved still reads as one.
          scales: { x: { time: false }, y: { range: (_u, _min, max) => [0, Math.max(0.1, max * 1.1)] } },
          legend: { show: false },
          axes: [{ label: "t (s)", size: 30, labelSize: 14 }, { label: "m/s", size: 40, labelSize: 14 }],
          series: [{}, { label: "speed", stroke: "#2a9d8f", value: (_u, v) => (v == null ? "--" : `${v.toFixed(2)} m/s`) }],
        },
        data,
        chart,
      );
    } else {
      plot.setData(data);
    }
  };
  close.onclick = () => {
    root.hidden = true;
  };
  again.onclick = () => {
    if (shown !== null) ctx.api.send("POST", `/api/runs/${encodeURIComponent(String(shown.id))}/again`);
  };
  const unsub = ctx.store.subscribe((s) => {
    const r = lastRunOf(s.state);
    if (r === undefined) return;
    const id = r === null ? null : r.id;
    // The run that had ended before this page opened is in the history; the card is news.
    if (seen === undefined) {
      seen = id;
      return;
    }
    if (id === seen || r === null) return;
    seen = id;
    show(r);
  });
  return () => {
    unsub();
    plot?.destroy();
    root.replaceChildren();
  };
};
