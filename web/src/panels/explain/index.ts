// Explain: sector force bars, arbiter mode and its strongest rules, behaviour output, escape;
// the planner: status, why there is no path, re-plans, recoveries, lengths, way clear.
import type { PlanOut } from "../../generated/api";
import { el, type Panel } from "../../core/panel";
import { planSummary } from "./plan";

const SECTORS = ["west", "west_north", "north_west", "north", "north_east", "east_north", "east"];

export const explainPanel: Panel = (ctx) => {
  const h = el("h2", {}, "Explain");
  const bars = el("div", { class: "bars", id: "force-bars" });
  const fills = new Map<string, HTMLDivElement>();
  for (const s of SECTORS) {
    const row = el("div", { class: "bar" });
    const fill = el("div", { class: "fill" });
    row.append(el("span", {}, s.replace("_", " ")), fill);
    fills.set(s, fill);
    bars.append(row);
  }
  const info = el("div", { class: "readout", id: "explain-mode" });
  const planAlert = el("div", { class: "alert", id: "explain-plan-alert" });
  planAlert.hidden = true;
  const plan = el("div", { class: "readout", id: "explain-plan" });
  ctx.root.append(h, bars, info, planAlert, plan);
  let shownPlan = "";
  const showPlan = (p: PlanOut | null): void => {
    const sum = planSummary(p);
    const key = JSON.stringify(sum);
    if (key === shownPlan) return;
    shownPlan = key;
    plan.dataset["status"] = sum.status;
    plan.replaceChildren(...sum.lines.map((line) => el("div", {}, line)));
    planAlert.textContent = sum.alert;
    planAlert.hidden = sum.alert === "";
  };
  const unsub = ctx.store.subscribe((s) => {
    if (s.state) showPlan(s.state.plan ?? null);
    const ex = s.state?.explain as Record<string, unknown> | undefined;
    if (!ex) return;
    const forces = (ex["forces"] ?? {}) as Record<string, number>;
    for (const [k, fill] of fills) {
      const f = forces[k] ?? 0;
      fill.style.width = `${Math.min(100, (100 * f) / 10)}%`;
      fill.title = f.toFixed(2);
    }
    const firing = Object.entries((ex["arbiter_firing"] ?? {}) as Record<string, number>)
      .sort((a, b) => b[1] - a[1])
      .slice(0, 3)
      .map(([k, v]) => `${k} ${v.toFixed(2)}`)
      .join(", ");
    const beh = (ex["behaviour"] ?? {}) as Record<string, number>;
    const esc = (ex["escape"] ?? {}) as Record<string, unknown>;
    info.textContent = `arbiter: ${String(ex["mode"] ?? "—")} (${firing}) · steering ${Number(beh["steering_deg"] ?? 0).toFixed(1)}° · speed ${Number(beh["speed_factor"] ?? 0).toFixed(2)} · escape ${String(esc["state"] ?? "—")}`;
  });
  return () => {
    unsub();
    ctx.root.replaceChildren();
  };
};
