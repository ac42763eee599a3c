// The run history (GET /api/runs): every finished run the server keeps, newest first,
// filtered by map, controller, planner, result and start date, each with "run again"
// (POST /api/runs/{id}/again). It reloads when a run ends (the state's `last_run` changes).
import "./history.css";
import { el, type Panel } from "../../core/panel";
import { duration, endedAt, metres, outcome, reached } from "./format";
import { lastRunOf, type RunList, type RunRecord } from "./types";

const LIMIT = 50;
const FILTERS = ["map", "controller", "planner", "result"] as const;
type Filter = (typeof FILTERS)[number];
// Every way a run ends (the server's RunRecord.result).
const RESULTS: RunRecord["result"][] = ["reached", "stopped", "collision", "reset", "map_changed", "fault", "link_lost", "shutdown"];

export const historyPanel: Panel = (ctx) => {
  const h = el("h2", {}, "Run history");
  const bar = el("div", { class: "toolbar history-filters" });
  const selects = new Map<Filter, HTMLSelectElement>();
  // The values seen so far per filter (the server filters; these only fill the menus).
  const known = new Map<Filter, Set<string>>(FILTERS.map((f) => [f, new Set<string>(f === "result" ? RESULTS : [])]));
  for (const f of FILTERS) {
    const s = el("select", { id: `history-${f}`, title: `only runs with this ${f}` });
    s.append(el("option", { value: "" }, `${f}: any`));
    s.onchange = () => void load();
    selects.set(f, s);
    bar.append(s);
  }
  const since = el("input", { id: "history-since", type: "date", title: "only runs started on this day (UTC) or later" });
  since.onchange = () => void load();
  bar.append(since);
  const refresh = el("button", { id: "history-refresh", title: "read the history again" }, "↻");
  refresh.onclick = () => void load();
  bar.append(refresh);
  const total = el("div", { id: "history-total", class: "readout" }, "no runs yet");
  const table = el("table", { id: "history-list", class: "history" });
  ctx.root.append(h, bar, total, table);

  const fillMenus = (): void => {
    for (const f of FILTERS) {
      const s = selects.get(f);
      const values = known.get(f);
      if (!s || !values) continue;
      const have = new Set(Array.from(s.options, (o) => o.value));
      for (const v of [...values].sort()) if (!have.has(v)) s.append(el("option", { value: v }, `${f}: ${v}`));
    }
  };

  const row = (r: RunRecord): HTMLTableRowElement => {
    const tr = el("tr", { "data-id": String(r.id), "data-result": r.result });
    const cell = (text: string, cls = ""): HTMLTableCellElement => el("td", cls ? { class: cls } : {}, text);
    const again = el("button", { class: "history-again", title: "run it again: same map, start, goal, controller, planner" }, "again");
    again.onclick = () => ctx.api.send("POST", `/api/runs/${encodeURIComponent(String(r.id))}/again`);
    const result = cell(outcome(r), reached(r) ? "ok" : "bad");
    result.title = r.reason;
    const act = el("td");
    act.append(again);
    tr.append(
      cell(endedAt(r.ended_utc)),
      cell(r.map),
      cell(`${r.controller}/${r.planner}`),
      result,
      cell(duration(r.time_s)),
      cell(metres(r.path_length_m)),
      cell(`${r.collisions}·${r.escapes}`),
      act,
    );
    return tr;
  };
  const head = (): HTMLTableRowElement => {
    const tr = el("tr");
    for (const t of ["ended", "map", "ctrl/plan", "result", "time", "path", "coll·esc", ""]) tr.append(el("th", {}, t));
    return tr;
  };

  let loading = 0;
  const load = async (): Promise<void> => {
    const q = new URLSearchParams({ limit: String(LIMIT) });
    for (const f of FILTERS) {
      const v = selects.get(f)?.value;
      if (v) q.set(f, v);
    }
    if (since.value) q.set("since", since.value);
    const mine = ++loading;
    try {
      const out = await ctx.api.call<RunList>("GET", `/api/runs?${q.toString()}`);
      if (mine !== loading) return; // a newer request answers instead
      for (const r of out.runs) for (const f of FILTERS) known.get(f)?.add(String(r[f]));
      fillMenus();
      table.replaceChildren(...(out.runs.length ? [head(), ...out.runs.map(row)] : []));
      table.dataset["rows"] = String(out.runs.length);
      total.textContent =
        out.total === 0 ? "no runs match" : `${out.runs.length} of ${out.total} run${out.total === 1 ? "" : "s"}`;
    } catch {
      total.textContent = "the history could not be read (see the status line)";
    }
  };

  let seen: RunRecord["id"] | null | undefined;
  const unsub = ctx.store.subscribe((s) => {
    const r = lastRunOf(s.state);
    if (r === undefined) return;
    const id = r === null ? null : r.id;
    if (id === seen) return;
    seen = id;
    void load();
  });
  return () => {
    unsub();
    ctx.root.replaceChildren();
  };
};
