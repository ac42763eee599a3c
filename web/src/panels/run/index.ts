// Run controls: start, pause, step, reset, speed, controller, planner; and the recording.
import type { PlannerOut, RecordOut, RecordStatus } from "../../generated/api";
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
  // Record: starts and stops a recording of every cycle and event on the server (its
  // record folder); shows how long and how big, and links the last recording to download.
  const recBar = el("div", { class: "toolbar record" });
  const record = el("button", { id: "run-record", title: "record the session to an MCAP file on the server" }, "● Record");
  let recording = false;
  record.onclick = () => ctx.api.send("POST", recording ? "/api/record/stop" : "/api/record/start");
  const recLine = el("span", { class: "readout", id: "run-record-state" }, "not recording");
  const recLink = el("a", { id: "run-record-link", class: "readout" });
  recLink.hidden = true;
  const recError = el("div", { class: "readout error", id: "run-record-error" });
  // Demonstrations (while recording): "demo for" a behaviour marks, in the recording, that
  // from now on the operator drives (teleop) to show that behaviour, until "End demo";
  // nfnav train learns from those cycles. The select gives the keyboard back once chosen
  // (teleop ignores keys aimed at a select).
  const demoBox = el("span", { class: "record-demo", id: "run-demo" });
  const demoFor = el("select", { id: "run-demo-for", title: "the behaviour the operator demonstrates (teleop)" });
  const demoButton = el("button", { id: "run-demo-toggle", title: "mark the demonstration's start (or end) in the recording" }, "▶ Start demo");
  demoBox.append(el("label", { for: "run-demo-for" }, "demo for:"), demoFor, demoButton);
  demoBox.hidden = true;
  let demoing: string | null = null;
  const markDemo = (behaviour: string): void => ctx.api.send("POST", "/api/record/demo", { behaviour });
  demoFor.onchange = () => {
    demoFor.blur();
    if (demoing !== null && demoFor.value !== demoing) markDemo(demoFor.value); // switch behaviour
  };
  demoButton.onclick = () => {
    demoButton.blur();
    if (demoing !== null) markDemo("end");
    else if (demoFor.value) markDemo(demoFor.value);
  };
  ctx.api
    .call<RecordOut>("GET", "/api/record")
    .then((r) => demoFor.replaceChildren(...r.demo_behaviours.map((n) => el("option", { value: n }, behaviourWords(n)))))
    .catch(() => undefined);
  recBar.append(record, demoBox, recLine, recLink);
  ctx.root.append(h, bar, line, recBar, recError);
  // The state comes with each cycle: between two (paused) the clock runs on here.
  let shown: { status: RecordStatus; at: number } | null = null;
  const recText = (): void => {
    const r = shown?.status;
    if (!r || !r.recording) {
      recLine.textContent = "not recording";
      return;
    }
    const elapsed = (r.elapsed_s ?? 0) + (performance.now() - (shown?.at ?? 0)) / 1000;
    const demo = r.demo_for ? ` · demo: ${behaviourWords(r.demo_for)}${r.demo_by ? ` (${r.demo_by})` : ""}` : "";
    const extra = `${demo}${r.auto ? " · every run" : ""}${r.dropped_frames ? ` · ${r.dropped_frames} frames dropped` : ""}`;
    recLine.textContent = `REC ${clock(elapsed)} · ${size(r.bytes)}${extra}`;
  };
  const ticker = window.setInterval(recText, 500);
  const showRecord = (r: RecordStatus): void => {
    recording = r.recording;
    record.textContent = r.recording ? "■ Stop recording" : "● Record";
    record.classList.toggle("active", r.recording);
    demoing = r.recording ? r.demo_for : null;
    demoBox.hidden = !r.recording;
    demoFor.disabled = demoButton.disabled = !r.recording;
    demoButton.textContent = demoing !== null ? "■ End demo" : "▶ Start demo";
    demoButton.classList.toggle("active", demoing !== null);
    if (demoing !== null && document.activeElement !== demoFor && demoFor.value !== demoing) demoFor.value = demoing;
    shown = { status: r, at: performance.now() };
    recText();
    const last = r.last_file;
    recLink.hidden = last === null;
    if (last !== null) {
      const href = `/api/recordings/${encodeURIComponent(last)}`;
      if (recLink.getAttribute("href") !== href) {
        recLink.setAttribute("href", href);
        recLink.setAttribute("download", last);
        recLink.textContent = `⤓ ${last}`;
      }
    }
    recError.textContent = r.error;
  };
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
    showRecord(st.record);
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
    window.clearInterval(ticker);
    ctx.root.replaceChildren();
  };
};

// A behaviour network's name in words: "wall_following_left" -> "wall following left".
function behaviourWords(name: string): string {
  return name === "goal_seeking_fr" ? "goal seeking (forward and reverse)" : name.replaceAll("_", " ");
}

// 83 s -> "1:23"; an hour and more -> "1:02:03".
function clock(seconds: number): string {
  const s = Math.floor(seconds);
  const two = (n: number): string => String(n).padStart(2, "0");
  const h = Math.floor(s / 3600);
  const m = Math.floor((s % 3600) / 60);
  return h > 0 ? `${h}:${two(m)}:${two(s % 60)}` : `${m}:${two(s % 60)}`;
}

function size(bytes: number): string {
  if (bytes < 1e3) return `${bytes} B`;
  if (bytes < 1e6) return `${(bytes / 1e3).toFixed(0)} kB`;
  return `${(bytes / 1e6).toFixed(1)} MB`;
}
