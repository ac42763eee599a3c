// The planner section of the explain panel as data: a pure function of the state's `plan`.
import type { PlanOut } from "../../generated/api";

export interface PlanSummary {
  status: string; // "none" without a planner, else the planner's status
  lines: string[];
  // Said prominently: why there is no path, why the planner stopped; "" when all is well.
  alert: string;
}

const ALERTS: Record<string, string> = {
  no_path: "no path",
  stuck: "stuck",
  error: "planner error",
};

function metres(v: number | null): string {
  return v === null || !Number.isFinite(v) ? "—" : `${v.toFixed(1)} m`;
}

export function planSummary(plan: PlanOut | null): PlanSummary {
  if (plan === null) {
    return { status: "none", lines: ["planner: none (the controller drives for the goal alone)"], alert: "" };
  }
  const head = ALERTS[plan.status];
  const reason = plan.reason.trim();
  const lines = [
    `planner: ${plan.planner} · ${plan.status.replace("_", " ")}` + (reason && !head ? ` (${reason})` : ""),
    `replans ${plan.replans}` +
      (plan.failures > 0 ? ` (${plan.failures} without a path)` : "") +
      ` · recoveries ${plan.recoveries} · last re-plan: ${plan.last_replan_why || "—"}`,
    `plan ${metres(plan.plan_length_m)} · remaining ${metres(plan.remaining_m)} · ` +
      (plan.carrot_xy_m === null ? "no carrot" : `way to the carrot ${plan.way_clear ? "clear" : "not vouched clear"}`),
  ];
  const alert = head ? `${head}: ${reason || "the planner gave no reason"}` : "";
  return { status: plan.status, lines, alert };
}
