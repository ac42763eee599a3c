// Run controls: start, pause, step, reset, speed, controller, planner.
import type { PlannerOut } from "../../generated/api";
import { el, type Panel } from "../../core/panel";

export const runPanel: Panel = (ctx) => {
  const h = el("h2", {}, "Run");
  const bar = el("div", { class: "toolbar" });
  const actions: [string, string][] = [
    ["start", "Start"],
    ["pause", "Pause"],
    ["step", "Step"],
    ["reset", "Reset"],
  ];
  const buttons = new Map<string, HTMLButtonElement>();
  for (const [path, label] of actions) {
    const b = el("button", { id: `run-${path}` }, label);
    b.onclick = () => ctx.api.send("POST", `/api/run/${path}`);
    buttons.set(path, b);
    bar.append(b);
  }
  const speed = el("select", { id: "run-speed", title: "simulator pace" });
  for (const s of ["1", "2", "4", "8", "max"]) speed.append(el("option", { value: s }, s === "max" ? "max" : `${s}×`));
  speed.onchange = () => ctx.api.send("PUT", "/api/run/speed", { speed: speed.value });
  const controller = el("select", { id: "run-controller" });
  controller.onchange = () => ctx.api.send("PUT", "/api/controller", { name: controller.value });
  // The planning layer under the controller (none / grid / map), switched live. A refused
  // switch is reported like every control (the status line) and the selector shows what
  // the server runs again.
  const planner = el("select", { id: "run-planner", title: "planner: none, grid (what the sonars saw) or map" });
  let plannerPending = 0;
  const showPlanner = (p: PlannerOut): void => {
    if (planner.options.length !== p.available.length) {
      planner.replaceChildren(...p.available.map((n) => el("option", { value: n }, `plan: ${n}`)));
    }
    planner.value = p.planner;
  };
  const loadPlanner = (): Promise<void> =>
    ctx.api.call<PlannerOut>("GET", "/api/planner").then(showPlanner).catch(() => undefined);
  planner.onchange = () => {
    plannerPending++;
    ctx.api
      .call<PlannerOut>("PUT", "/api/planner", { planner: planner.value })
      .then(showPlanner, loadPlanner)
      .finally(() => plannerPending--);
  };
  const line = el("div", { class: "readout", id: "run-state" });
  bar.append(speed, controller, planner);
  ctx.root.append(h, bar, line);
  void loadPlanner();
  ctx.api
    .call<{ name: string; available: string[] }>("GET", "/api/controller")
    .then((c) => {
      controller.replaceChildren(...c.available.map((n) => el("option", { value: n }, n)));
      controller.value = c.name;
    })
    .catch(() => undefined);
  const unsub = ctx.store.subscribe((s) => {
    const st = s.state;
    if (!st) return;
    // A robot moves in real time: single steps and the pace are simulator settings.
    const robot = st.backend !== "sim";
    const step = buttons.get("step");
    if (step) step.disabled = robot;
    speed.disabled = robot;
    const contact = robot ? (st.link?.stalled ? "stalled" : "no stall") : `collisions ${st.collisions}`;
    line.textContent = `${st.run_state} · t = ${st.time_s.toFixed(1)} s · ${st.goal_reached ? "goal reached" : "en route"} · ${contact}`;
    const sp = String(st.speed);
    if (document.activeElement !== speed && speed.value !== sp) speed.value = sp;
    if (document.activeElement !== controller && controller.value !== st.controller) controller.value = st.controller;
    // The state carries the plan only under a planner: no plan is the planner "none".
    const running = st.plan?.planner ?? "none";
    if (plannerPending === 0 && document.activeElement !== planner && planner.value !== running && planner.options.length > 0) {
      planner.value = running;
    }
  });
  return () => {
    unsub();
    ctx.root.replaceChildren();
  };
};
