// Behaviours: per network of BBFH, the hand-tuned membership functions beside a learned
// set's (one chart per input: hand-tuned dashed, learned solid), the set it drives on,
// switched live (PUT /api/behaviours/NAME), the fit error its file carries, and a network
// file nfnav train wrote loaded into the running console (POST .../sets). The list is
// read again every few seconds while the page is visible, so a switch made elsewhere shows.
import type { BehaviourOut, BehavioursOut } from "../../generated/api";
import { el, type Panel } from "../../core/panel";
import { membershipChart, type Chart } from "./chart";
import { HAND_TUNED, activeLine, comparedSet, fitLine, handTuned } from "./summary";

const REFRESH_MS = 3000;

export const behavioursPanel: Panel = (ctx) => {
  const h = el("h2", {}, "Behaviours");
  const bar = el("div", { class: "toolbar" });
  const pick = el("select", { id: "beh-name", title: "the network to look at" });
  const compare = el("select", { id: "beh-compare", title: "the learned set drawn beside the hand-tuned one" });
  compare.hidden = true;
  const upload = el("input", { id: "beh-upload", type: "file", accept: ".json,application/json" });
  const uploadLabel = el("label", { class: "readout", title: "load a network file nfnav train wrote, as a set of this network" }, "Load file ");
  uploadLabel.append(upload);
  bar.append(pick, compare, uploadLabel);
  const active = el("div", { class: "readout", id: "beh-active" });
  const sets = el("div", { class: "toolbar", id: "beh-sets" });
  const fit = el("div", { class: "readout", id: "beh-fit" });
  const charts = el("div", { id: "beh-charts" });
  ctx.root.append(h, bar, active, sets, fit, charts);

  let doc: BehavioursOut | null = null;
  let shownKey = "";
  let drawn: Chart[] = [];
  let wanted: string | null = null; // the learned set asked for in the compare selector
  let generation = 0; // bumped by every change made here: an older read is discarded
  let pending = 0;

  const current = (): BehaviourOut | null =>
    doc?.behaviours.find((b) => b.name === pick.value) ?? doc?.behaviours[0] ?? null;

  const drawCharts = (b: BehaviourOut, learnedName: string | null): void => {
    for (const c of drawn) c.destroy();
    const hand = handTuned(b);
    const learned = b.sets.find((s) => s.name === learnedName) ?? null;
    drawn = b.inputs.map((input, k) =>
      membershipChart({
        input: input.name,
        x: input.x,
        hand: hand?.inputs[k]?.terms ?? [],
        learned: learned?.inputs[k]?.terms ?? null,
        learnedName,
      }),
    );
    charts.replaceChildren(...drawn.map((c) => c.box));
  };

  const render = (force = false): void => {
    const b = current();
    if (!b || !doc) return;
    const shown = comparedSet(b, wanted);
    const key = JSON.stringify([b, shown?.name ?? null, doc.controller]);
    if (!force && key === shownKey) return;
    shownKey = key;
    active.textContent = activeLine(b, doc.controller);
    active.dataset["active"] = b.active;
    sets.replaceChildren(
      ...b.sets.map((s) => {
        const title = s.name === HAND_TUNED ? "drive on the hand-tuned network" : `drive on ${s.name}`;
        const button = el("button", { "data-set": s.name, title }, s.name);
        button.classList.toggle("active", s.active);
        button.onclick = () => use(b.name, s.name);
        return button;
      }),
    );
    const learned = b.sets.filter((s) => s.name !== HAND_TUNED);
    compare.hidden = learned.length < 2;
    compare.replaceChildren(...learned.map((s) => el("option", { value: s.name }, `compare: ${s.name}`)));
    if (shown) compare.value = shown.name;
    fit.textContent = fitLine(shown);
    fit.title = shown?.comment ?? "";
    drawCharts(b, shown?.name ?? null);
  };

  const show = (d: BehavioursOut): void => {
    const first = doc === null;
    doc = d;
    const names = d.behaviours.map((b) => b.name);
    if (pick.options.length !== names.length) {
      pick.replaceChildren(...names.map((n) => el("option", { value: n }, n.replaceAll("_", " "))));
    }
    if (first) {
      // Open on a network that has a learned set to compare, if one has.
      pick.value = d.behaviours.find((b) => b.sets.length > 1)?.name ?? names[0] ?? "";
    }
    render();
  };

  const replaceOne = (b: BehaviourOut): void => {
    if (!doc) return;
    doc = { ...doc, behaviours: doc.behaviours.map((x) => (x.name === b.name ? b : x)) };
    render();
  };

  const load = (): void => {
    const asked = generation;
    ctx.api
      .call<BehavioursOut>("GET", "/api/behaviours")
      .then((d) => {
        if (asked === generation) show(d);
      })
      .catch(() => undefined);
  };

  // A change from this page: its answer is the newest state of that network.
  const change = (request: Promise<BehaviourOut>, after?: () => void): void => {
    generation++;
    pending++;
    request
      .then((b) => {
        after?.();
        replaceOne(b);
      }, load)
      .finally(() => pending--);
  };

  const use = (name: string, set: string): void =>
    change(ctx.api.call<BehaviourOut>("PUT", `/api/behaviours/${encodeURIComponent(name)}`, { use: set }));

  upload.onchange = async () => {
    const file = upload.files?.[0];
    const b = current();
    upload.value = "";
    if (!file || !b) return;
    let body: unknown;
    try {
      body = JSON.parse(await file.text());
    } catch {
      ctx.message(`${file.name}: not a JSON file; load a network file nfnav train wrote`);
      return;
    }
    const path = `/api/behaviours/${encodeURIComponent(b.name)}/sets?file=${encodeURIComponent(file.name)}`;
    change(ctx.api.call<BehaviourOut>("POST", path, body), () => {
      wanted = file.name;
    });
  };
  pick.onchange = () => {
    wanted = null;
    render(true);
  };
  compare.onchange = () => {
    wanted = compare.value;
    render(true);
  };

  load();
  const timer = window.setInterval(() => {
    if (document.visibilityState === "visible" && pending === 0) load();
  }, REFRESH_MS);
  return () => {
    window.clearInterval(timer);
    for (const c of drawn) c.destroy();
    ctx.root.replaceChildren();
  };
};
