// The WiFi survey (server/survey.py): start and stop recording RSSI while the robot is driven
// (a run or teleop), the samples so far, each access point's fitted model (with the
// simulator's planted one beside it there) and an RSSI-against-distance plot with the fitted
// curves; over the map the position-error bound of RSSI localisation as a heat map, the AP
// the server suggests adding (a star), and a candidate AP to drag (a ring) that shows the map
// and the mean bound with it. Export as JSON or CSV.
import type { HeatmapOut, SuggestOut, SurveyApFit, SurveyOut } from "../../generated/api";
import { el, type Panel } from "../../core/panel";
import { surveyLayer } from "../map/heatmap";
import { apColour, drawRssiPlot } from "./plot";

const POLL_ACTIVE_MS = 1000;
const POLL_IDLE_MS = 4000;
const HEAT_ACTIVE_MS = 5000;

const num = (x: number | null | undefined, digits: number): string =>
  x === null || x === undefined || !Number.isFinite(x) ? "–" : x.toFixed(digits);

function fitRow(f: SurveyApFit, i: number, survey: SurveyOut): HTMLTableRowElement {
  const tr = el("tr", { "data-ap": f.name });
  const planted = survey.truth?.aps.find((a) => a.name === f.name);
  const swatch = el("span", {}, "■ ");
  swatch.style.color = apColour(survey.plot.findIndex((p) => p.name === f.name) ?? i);
  const name = el("td");
  name.append(swatch, document.createTextNode(f.name));
  tr.append(
    name,
    el("td", {}, String(f.n_samples)),
    el("td", { title: "P0 (dBm at 1 m) ± standard error" }, `${num(f.p0_dbm, 1)} ± ${num(f.p0_se_db, 1)}`),
    el("td", { title: "path-loss exponent ± standard error" }, `${num(f.gamma, 2)} ± ${num(f.gamma_se, 2)}`),
    el("td", { title: "residual σ (dB)" }, num(f.sigma_db, 2)),
    el("td", { title: "distances sampled (m)" }, `${num(f.min_distance_m, 1)}–${num(f.max_distance_m, 1)}`),
    el(
      "td",
      { title: "the simulator's planted P0 / γ / σ" },
      planted ? `${num(planted.p0_dbm, 1)} / ${num(planted.gamma, 2)} / ${num(planted.sigma_db, 1)}` : "",
    ),
  );
  return tr;
}

export const surveyPanel: Panel = (ctx) => {
  const h = el("h2", {}, "WiFi survey");
  const bar = el("div", { class: "toolbar" });
  const start = el("button", { id: "survey-start", title: "record RSSI every cycle while the robot is driven" }, "Start survey");
  const stop = el("button", { id: "survey-stop" }, "Stop");
  const json = el("a", { id: "survey-export-json", href: "/api/survey/export?format=json", download: "survey.json" }, "JSON");
  const csv = el("a", { id: "survey-export-csv", href: "/api/survey/export?format=csv", download: "survey.csv" }, "CSV");
  bar.append(start, stop, el("span", { class: "readout" }, "export:"), json, csv);
  const state = el("div", { class: "readout", id: "survey-state" }, "no survey");
  const hint = el("div", { class: "readout" }, "drive near every access point and far from it (a run or teleop)");
  const table = el("table", { id: "survey-fits", class: "readout" });
  const head = el("tr");
  for (const c of ["AP", "n", "P0 dBm", "γ", "σ dB", "d m", "planted"]) head.append(el("th", {}, c));
  const body = el("tbody");
  table.append(el("thead"), body);
  table.tHead?.append(head);
  const wall = el("div", { class: "readout", id: "survey-wall" });
  const plot = el("canvas", { id: "survey-plot", width: "390", height: "170" });
  plot.style.width = "100%";

  const heatBar = el("div", { class: "toolbar" });
  const showLabel = el("label", { class: "readout" });
  const show = el("input", { id: "survey-heat", type: "checkbox" });
  show.checked = true;
  showLabel.append(show, document.createTextNode(" bound heat map"));
  const suggest = el("button", { id: "survey-suggest", title: "where one more AP lowers the mean bound most" }, "Suggest an AP");
  const candidate = el("button", { id: "survey-candidate", title: "a candidate AP to drag on the map" }, "Candidate AP");
  heatBar.append(showLabel, suggest, candidate);
  const mean = el("div", { class: "readout", id: "survey-mean" });
  const suggested = el("div", { class: "readout", id: "survey-suggested" });
  const cand = el("div", { class: "readout", id: "survey-candidate-mean" });
  const legend = el("div", { class: "readout", id: "survey-legend" });
  ctx.root.append(h, bar, state, hint, table, wall, plot, heatBar, mean, legend, suggested, cand);

  let last: SurveyOut | null = null;
  let timer: number | undefined;
  let heatTimer: number | undefined;
  let disposed = false;
  let heatBusy = false;
  let heatAgain = false;

  const showSurvey = (s: SurveyOut): void => {
    last = s;
    const where = s.source === "sim" ? "simulator, true pose" : s.source === "hub" ? "sensor hub, estimated pose" : "";
    state.textContent =
      `${s.active ? "recording" : s.n_samples > 0 ? "stopped" : "no survey"}` +
      (s.n_samples > 0 || s.active ? ` · ${s.n_samples} samples · ${s.elapsed_s.toFixed(0)} s` : "") +
      (where ? ` · ${where}` : "") +
      (s.saved ? " · saved" : "");
    state.dataset["samples"] = String(s.n_samples);
    state.dataset["active"] = String(s.active);
    body.replaceChildren(...s.fits.map((f, i) => fitRow(f, i, s)));
    const skipped = s.skipped.map((k) => `${k.ap}: ${k.reason}`).join("; ");
    wall.textContent =
      (s.wall_loss_db !== null ? `wall loss ${num(s.wall_loss_db, 2)} ± ${num(s.wall_loss_se_db, 2)} dB per wall` : "") +
      (s.truth ? ` (planted ${num(s.truth.wall_loss_db, 1)})` : "") +
      (skipped ? ` · not fitted: ${skipped}` : "");
    plot.dataset["points"] = String(drawRssiPlot(plot, s));
    start.disabled = s.active;
    stop.disabled = !s.active;
  };

  const refresh = async (): Promise<void> => {
    try {
      showSurvey(await ctx.api.call<SurveyOut>("GET", "/api/survey", undefined, { quiet: true }));
    } catch {
      // the status line shows a lost server
    }
  };
  const schedule = (): void => {
    if (disposed) return;
    window.clearTimeout(timer);
    timer = window.setTimeout(() => void refresh().finally(schedule), last?.active ? POLL_ACTIVE_MS : POLL_IDLE_MS);
  };

  // The heat map: one request at a time, the newest candidate position wins.
  const heat = async (): Promise<void> => {
    if (heatBusy) {
      heatAgain = true;
      return;
    }
    heatBusy = true;
    try {
      const c = surveyLayer.candidate;
      const q = c ? `?candidate_x_m=${c[0].toFixed(3)}&candidate_y_m=${c[1].toFixed(3)}` : "";
      const out = await ctx.api.call<HeatmapOut>("GET", `/api/survey/heatmap${q}`, undefined, { quiet: true });
      surveyLayer.heat = out;
      if (out.candidate === null) {
        surveyLayer.scaleTopM = Math.max(1, 2 * out.mean_bound_m);
        mean.textContent = `mean bound ${out.mean_bound_m.toFixed(2)} m (${out.aps.length} APs, ${out.rows}×${out.cols} cells of ${out.cell_m} m, ${out.compute_ms.toFixed(1)} ms)`;
        mean.dataset["mean"] = String(out.mean_bound_m);
        cand.textContent = "";
        delete cand.dataset["mean"];
      } else {
        cand.textContent = `with the candidate at (${out.candidate.x_m.toFixed(1)}, ${out.candidate.y_m.toFixed(1)}) m: mean bound ${out.mean_bound_m.toFixed(2)} m`;
        cand.dataset["mean"] = String(out.mean_bound_m);
      }
      legend.textContent = `colours: green 0 m → red ≥ ${surveyLayer.scaleTopM.toFixed(1)} m (RSSI-only position bound, CRLB)`;
      surveyLayer.redraw();
    } catch {
      // a candidate outside the map is refused: the last picture stays
    } finally {
      heatBusy = false;
      if (heatAgain) {
        heatAgain = false;
        void heat();
      }
    }
  };
  const heatLoop = (): void => {
    if (disposed) return;
    window.clearTimeout(heatTimer);
    heatTimer = window.setTimeout(() => {
      if (last?.active && surveyLayer.visible) void heat();
      heatLoop();
    }, HEAT_ACTIVE_MS);
  };

  const act = async (path: string): Promise<void> => {
    try {
      showSurvey(await ctx.api.call<SurveyOut>("POST", path));
    } catch {
      // told by the status line (onError)
    }
    schedule();
    void heat();
  };
  start.onclick = () => void act("/api/survey/start");
  stop.onclick = () => void act("/api/survey/stop");
  show.onchange = () => {
    surveyLayer.visible = show.checked;
    surveyLayer.redraw();
    if (show.checked) void heat();
  };
  suggest.onclick = async () => {
    suggest.disabled = true;
    try {
      const s = await ctx.api.call<SuggestOut>("GET", "/api/survey/suggest");
      surveyLayer.suggested = [s.x_m, s.y_m];
      suggested.textContent =
        `suggested AP at (${s.x_m.toFixed(1)}, ${s.y_m.toFixed(1)}) m: mean bound ` +
        `${s.base_mean_bound_m.toFixed(2)} → ${s.mean_bound_m.toFixed(2)} m (${s.candidates} places tried, ${s.compute_ms.toFixed(0)} ms)`;
      suggested.dataset["mean"] = String(s.mean_bound_m);
      suggested.dataset["base"] = String(s.base_mean_bound_m);
      surveyLayer.redraw();
    } catch {
      // told by the status line
    } finally {
      suggest.disabled = false;
    }
  };
  candidate.onclick = () => {
    if (surveyLayer.candidate !== null) {
      surveyLayer.candidate = null;
      candidate.textContent = "Candidate AP";
    } else {
      const b = ctx.store.value.world?.bounds;
      const at: [number, number] = surveyLayer.suggested ?? (b ? [(b.xmin + b.xmax) / 2, (b.ymin + b.ymax) / 2] : [0, 0]);
      surveyLayer.candidate = [at[0], at[1]];
      candidate.textContent = "Remove candidate";
    }
    void heat();
  };
  surveyLayer.onCandidate = () => void heat();
  stop.disabled = true;
  drawRssiPlot(plot, null);
  void refresh().finally(schedule);
  void heat();
  heatLoop();
  // Another map: its access points make another heat map; the old marks go.
  let mapName = ctx.store.value.world?.name ?? "";
  const unsubscribe = ctx.store.subscribe((s) => {
    const name = s.world?.name ?? "";
    if (name === mapName) return;
    mapName = name;
    surveyLayer.suggested = null;
    surveyLayer.candidate = null;
    candidate.textContent = "Candidate AP";
    suggested.textContent = "";
    void heat();
  });
  return () => {
    disposed = true;
    window.clearTimeout(timer);
    window.clearTimeout(heatTimer);
    surveyLayer.onCandidate = null;
    surveyLayer.heat = null;
    unsubscribe();
  };
};
