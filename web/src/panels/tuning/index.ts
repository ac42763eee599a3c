// Tuning: BBFH's membership functions and the localiser's filter noises, edited live.
// A network selector and one plot per input (GET /api/params/membership); the operator drags
// a term's centre or width, or types its numbers, and the draft is checked as it changes
// (the server's rules mirrored here, then a dry run: PUT ...?dry_run=true). Apply sends the
// changed terms with the version read (a stale one is refused: read again, apply again);
// Undo puts back the terms the last apply replaced, Defaults the package's hand-tuned ones
// (GET .../defaults, drawn dashed where a term differs). The input each network was fed at
// the last step (the state's explain.inputs) is a line on its plot, with each term's degree
// there. Save writes the whole parameter set (POST /api/params/save), the file that
// `nfnav run --params FILE` and `nfnav serve --params FILE` read, and offers it as a download.
import type {
  LocaliserNoiseDefaultsOut,
  LocaliserNoiseOut,
  MembershipDefaultsOut,
  MembershipOut,
  ParamsSaveOut,
} from "../../generated/api";
import { ApiError } from "../../core/api";
import { PARAMETER_NAMES, samplesOver, type TermShape } from "../../core/membership";
import { el, type Panel } from "../../core/panel";
import { changedTerms, cloneTerms, countTerms, draftProblems, dragged, pick, type Terms } from "./model";
import { changedNoises, formatNoise, parseNoise, type Noise, type Noises } from "./noises";
import { inputPlot, type InputPlot } from "./plot";
import "./tuning.css";

const REFRESH_MS = 3000;
const DRY_RUN_DELAY_MS = 250;

interface Check {
  ok: boolean;
  text: string;
}

export const tuningPanel: Panel = (ctx) => {
  const h = el("h2", {}, "Tuning");
  const bar = el("div", { class: "toolbar" });
  const pickNet = el("select", { id: "tun-net", title: "the network whose membership functions are shown" });
  const versionLine = el("span", { class: "readout", id: "tun-version" }, "version —");
  const apply = el("button", { id: "tun-apply", title: "apply the changed terms to the running navigator" }, "Apply");
  const discard = el("button", { id: "tun-discard", title: "drop the changes not applied yet" }, "Discard");
  const undo = el("button", { id: "tun-undo", title: "put back the terms the last apply replaced" }, "Undo apply");
  const toDefaults = el("button", { id: "tun-defaults", title: "apply the package's hand-tuned terms to every network" }, "Defaults");
  bar.append(pickNet, versionLine, apply, discard, undo, toDefaults);
  const status = el("div", { class: "readout", id: "tun-status" });
  const charts = el("div", { id: "tun-charts" });

  const form = el("div", { class: "toolbar", id: "tun-form" });
  const pickTerm = el("select", { id: "tun-term", title: "the term to type numbers for" });
  const kindLine = el("span", { class: "readout", id: "tun-kind" });
  const paramBox = el("span", { id: "tun-params" });
  form.append(pickTerm, kindLine, paramBox);

  const saveBar = el("div", { class: "toolbar", id: "tun-save-bar" });
  const saveName = el("input", { id: "tun-save-name", type: "text", placeholder: "set name", pattern: "[A-Za-z0-9][A-Za-z0-9_-]{0,63}", size: "14" });
  const overwrite = el("input", { id: "tun-overwrite", type: "checkbox" });
  const overwriteLabel = el("label", { class: "readout", title: "replace a set of that name" }, "overwrite ");
  overwriteLabel.append(overwrite);
  const save = el("button", { id: "tun-save", title: "save every parameter (terms, settings, noises) as a set nfnav run/serve --params read" }, "Save set");
  const download = el("a", { id: "tun-download", class: "readout" });
  download.hidden = true;
  const saved = el("span", { class: "readout", id: "tun-saved" });
  saveBar.append(saveName, overwriteLabel, save, download, saved);

  const noiseHead = el("h3", {}, "Localiser noises");
  const noiseTable = el("table", { id: "tun-noises", class: "tun-noises" });
  const noiseBar = el("div", { class: "toolbar" });
  const noiseApply = el("button", { id: "tun-noise-apply" }, "Apply");
  const noiseUndo = el("button", { id: "tun-noise-undo" }, "Undo apply");
  const noiseDefaults = el("button", { id: "tun-noise-defaults", title: "apply the package's filter noises" }, "Defaults");
  noiseBar.append(noiseApply, noiseUndo, noiseDefaults);
  const noiseStatus = el("div", { class: "readout", id: "tun-noise-status" });
  ctx.root.append(h, bar, status, charts, form, saveBar, noiseHead, noiseTable, noiseBar, noiseStatus);

  let version = 0;
  let live: Terms | null = null;
  let defaults: Terms | null = null;
  let draft: Terms | null = null;
  let undoTerms: Terms | null = null;
  let selected: { input: string; label: string } | null = null;
  let plots = new Map<string, InputPlot>();
  let plotsKey = "";
  let dragging = false;
  let pending = 0;
  let check: Check = { ok: true, text: "" };
  let dryTimer = 0;
  let dryAsked = 0;
  let liveNoises: Noises | null = null;
  let defaultNoises: Noises | null = null;
  const noiseDraft: Record<string, { value: Noise } | { problem: string }> = {};
  let noiseUndoValues: Noises | null = null;
  let noiseDryTimer = 0;
  const noiseInputs = new Map<string, HTMLInputElement>();
  let downloadUrl = "";

  const net = (): string => pickNet.value;
  const edit = (): Terms => (draft && live ? changedTerms(draft, live) : {});

  const setVersion = (v: number): void => {
    version = Math.max(version, v);
    versionLine.dataset["version"] = String(version);
    showVersion();
  };
  const showVersion = (): void => {
    const n = countTerms(edit());
    const off = defaults && live ? countTerms(changedTerms(pick(live, defaults), defaults)) : 0;
    versionLine.textContent = `version ${version}` + (n ? ` · ${n} not applied` : "") + (off ? ` · ${off} off the defaults` : " · defaults");
    apply.disabled = n === 0 || !check.ok;
    discard.disabled = n === 0;
    undo.disabled = undoTerms === null;
    toDefaults.disabled = off === 0;
  };
  const setStatus = (c: Check): void => {
    check = c;
    status.textContent = c.text;
    status.classList.toggle("invalid", !c.ok);
    status.dataset["ok"] = String(c.ok);
    showVersion();
  };

  // -- plots ------------------------------------------------------------------------------
  const rebuildPlots = (): void => {
    if (!live) return;
    const inputs = live[net()] ?? {};
    const xs: Record<string, number[]> = {};
    for (const [input, labels] of Object.entries(inputs)) {
      const all: TermShape[] = [...Object.values(labels), ...Object.values(defaults?.[net()]?.[input] ?? {})];
      xs[input] = samplesOver(all);
    }
    const key = JSON.stringify([net(), Object.entries(xs).map(([k, x]) => [k, x[0], x[x.length - 1]])]);
    if (key === plotsKey) return;
    plotsKey = key;
    for (const p of plots.values()) p.destroy();
    plots = new Map();
    for (const [input, labels] of Object.entries(inputs)) {
      plots.set(
        input,
        inputPlot({
          net: net(),
          input,
          labels: Object.keys(labels),
          x: xs[input] ?? [],
          onSelect: (label) => select(input, label),
          onDrag: (label, which, x, done) => {
            const t = draft?.[net()]?.[input]?.[label];
            if (!t || !draft) return;
            dragging = !done;
            const inputs = draft[net()];
            const byLabel = inputs?.[input];
            if (byLabel) byLabel[label] = dragged(t, which, x, ((xs[input]?.at(-1) ?? 1) - (xs[input]?.[0] ?? 0)) / 400);
            showDraft(true);
          },
        }),
      );
    }
    charts.replaceChildren(...[...plots.values()].map((p) => p.box));
  };

  const showPlots = (): void => {
    const inputs = draft?.[net()] ?? {};
    for (const [input, p] of plots) {
      p.show(inputs[input] ?? {}, defaults?.[net()]?.[input] ?? null, selected?.input === input ? selected.label : null);
    }
  };

  // -- the form ---------------------------------------------------------------------------
  const select = (input: string, label: string): void => {
    selected = { input, label };
    pickTerm.value = `${input}/${label}`;
    showForm();
    showPlots();
  };

  const showTermOptions = (): void => {
    const inputs = live?.[net()] ?? {};
    const options = Object.entries(inputs).flatMap(([input, labels]) =>
      Object.keys(labels).map((label) => el("option", { value: `${input}/${label}` }, `${input} · ${label}`)),
    );
    pickTerm.replaceChildren(...options);
    const first = options[0]?.value.split("/");
    if (!selected || !inputs[selected.input]?.[selected.label]) {
      selected = first && first[0] !== undefined && first[1] !== undefined ? { input: first[0], label: first[1] } : null;
    }
    if (selected) pickTerm.value = `${selected.input}/${selected.label}`;
  };

  const showForm = (): void => {
    const t = selected ? draft?.[net()]?.[selected.input]?.[selected.label] : undefined;
    if (!t || !selected) {
      paramBox.replaceChildren();
      kindLine.textContent = "";
      return;
    }
    const { input, label } = selected;
    const d = defaults?.[net()]?.[input]?.[label];
    kindLine.textContent = t.kind + (d ? ` (default ${d.params.join(", ")})` : "");
    const names = PARAMETER_NAMES[t.kind] ?? t.params.map((_, i) => `p${i}`);
    paramBox.replaceChildren(
      ...names.map((name, i) => {
        const wrap = el("label", { class: "readout" }, `${name} `);
        const box = el("input", { id: `tun-param-${i}`, type: "number", step: "any", "data-param": name, size: "7" });
        box.value = String(t.params[i] ?? "");
        box.oninput = () => {
          const term = draft?.[net()]?.[input]?.[label];
          if (!term) return;
          const params = [...term.params];
          params[i] = box.value.trim() === "" ? Number.NaN : Number(box.value);
          const byLabel = draft?.[net()]?.[input];
          if (byLabel) byLabel[label] = { kind: term.kind, params };
          showDraft(false);
        };
        wrap.append(box);
        return wrap;
      }),
    );
  };

  // The draft changed (a drag, a typed number): plots, form, the checks.
  const showDraft = (formToo: boolean): void => {
    showPlots();
    if (formToo) showForm();
    validate();
  };

  const validate = (): void => {
    window.clearTimeout(dryTimer);
    const e = edit();
    const problems = draftProblems(e);
    if (problems.length) {
      setStatus({ ok: false, text: problems.join("; ") });
      return;
    }
    const n = countTerms(e);
    if (n === 0) {
      setStatus({ ok: true, text: "" });
      return;
    }
    setStatus({ ok: true, text: `${n} term(s) changed: checking…` });
    if (dragging) return; // checked when the handle is let go
    const asked = ++dryAsked;
    dryTimer = window.setTimeout(() => {
      ctx.api
        .call<MembershipOut>("PUT", "/api/params/membership?dry_run=true", { version, terms: e }, { quiet: true })
        .then(
          () => {
            if (asked === dryAsked) setStatus({ ok: true, text: `${n} term(s) changed: valid (checked by the server), not applied yet` });
          },
          (err: unknown) => {
            if (asked === dryAsked) setStatus({ ok: false, text: err instanceof Error ? err.message : String(err) });
          },
        );
    }, DRY_RUN_DELAY_MS);
  };

  // -- reading and writing ----------------------------------------------------------------
  const showMembership = (out: MembershipOut): void => {
    const terms = out.terms as Terms;
    const first = live === null;
    const keep = draft && live ? changedTerms(draft, live) : {};
    live = terms;
    setVersion(out.version);
    draft = cloneTerms(terms);
    for (const [n, inputs] of Object.entries(keep)) {
      for (const [input, labels] of Object.entries(inputs)) {
        for (const [label, t] of Object.entries(labels)) {
          const byLabel = draft[n]?.[input];
          if (byLabel?.[label]) byLabel[label] = t; // an edit not applied yet stays
        }
      }
    }
    const names = Object.keys(terms);
    if (pickNet.options.length !== names.length) {
      pickNet.replaceChildren(...names.map((n) => el("option", { value: n }, n.replaceAll("_", " "))));
      if (first) pickNet.value = names[0] ?? "";
    }
    showTermOptions();
    rebuildPlots();
    showPlots();
    showForm();
    showVersion();
  };

  const load = (): void => {
    ctx.api.call<MembershipOut>("GET", "/api/params/membership", undefined, { quiet: true }).then(
      (out) => {
        if (!dragging) showMembership(out);
      },
      (err: unknown) => {
        if (err instanceof ApiError && err.status === 409) {
          setStatus({ ok: false, text: `membership functions: ${err.message}` });
        }
      },
    );
    ctx.api.call<LocaliserNoiseOut>("GET", "/api/params/localiser", undefined, { quiet: true }).then(showNoises, () => undefined);
  };

  const put = (terms: Terms, done: string): void => {
    if (countTerms(terms) === 0) return;
    const before = live ? pick(live, terms) : null;
    pending++;
    ctx.api
      .call<MembershipOut>("PUT", "/api/params/membership", { version, terms })
      .then(
        (out) => {
          undoTerms = before;
          // What was applied is no longer a draft change: start the draft from the answer.
          if (draft && live) for (const [n, inputs] of Object.entries(terms)) for (const [i, labels] of Object.entries(inputs)) for (const l of Object.keys(labels)) {
            const cur = live[n]?.[i]?.[l];
            const byLabel = draft[n]?.[i];
            if (cur && byLabel) byLabel[l] = cur;
          }
          showMembership(out);
          setStatus({ ok: true, text: `${done}: version ${out.version}` });
        },
        (err: unknown) => {
          setStatus({ ok: false, text: err instanceof Error ? err.message : String(err) });
          load();
        },
      )
      .finally(() => pending--);
  };

  apply.onclick = () => put(edit(), `applied ${countTerms(edit())} term(s)`);
  undo.onclick = () => {
    if (undoTerms) put(undoTerms, "put back the terms before the last apply");
  };
  toDefaults.onclick = () => {
    if (defaults && live) put(changedTerms(pick(defaults, live), live), "back to the package's defaults");
  };
  discard.onclick = () => {
    if (live) draft = cloneTerms(live);
    showDraft(true);
  };
  pickNet.onchange = () => {
    selected = null;
    showTermOptions();
    rebuildPlots();
    showPlots();
    showForm();
  };
  pickTerm.onchange = () => {
    const [input, label] = pickTerm.value.split("/");
    if (input !== undefined && label !== undefined) select(input, label);
  };

  save.onclick = () => {
    const name = saveName.value.trim();
    if (!/^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$/.test(name)) {
      saved.textContent = "give the set a name: letters, digits, - and _ (up to 64)";
      return;
    }
    ctx.api.call<ParamsSaveOut>("POST", "/api/params/save", { name, overwrite: overwrite.checked }).then(
      (out) => {
        if (downloadUrl) URL.revokeObjectURL(downloadUrl);
        downloadUrl = URL.createObjectURL(new Blob([JSON.stringify(out.params, null, 2)], { type: "application/json" }));
        download.href = downloadUrl;
        download.download = `${out.name}.json`;
        download.textContent = `download ${out.name}.json`;
        download.hidden = false;
        saved.dataset["path"] = out.path ?? "";
        saved.textContent = out.path
          ? `version ${out.version} saved to ${out.path} (nfnav run/serve --params ${out.path})`
          : `version ${out.version}: the server has no data folder, download the file`;
      },
      (err: unknown) => {
        saved.textContent = err instanceof Error ? err.message : String(err);
      },
    );
  };

  // -- localiser noises -------------------------------------------------------------------
  const noiseEdit = (): Noises | null => {
    if (!liveNoises) return null;
    const out: Noises = {};
    for (const [k, v] of Object.entries(noiseDraft)) {
      if ("problem" in v) return null;
      out[k] = v.value;
    }
    return changedNoises(out, liveNoises);
  };

  const noiseCheck = (): void => {
    window.clearTimeout(noiseDryTimer);
    const problems = Object.values(noiseDraft).flatMap((v) => ("problem" in v ? [v.problem] : []));
    const e = noiseEdit();
    const n = e ? Object.keys(e).length : 0;
    noiseApply.disabled = problems.length > 0 || n === 0;
    noiseUndo.disabled = noiseUndoValues === null;
    noiseDefaults.disabled = !defaultNoises || !liveNoises || Object.keys(changedNoises(defaultNoises, liveNoises)).length === 0;
    for (const [k, box] of noiseInputs) box.classList.toggle("invalid", "problem" in (noiseDraft[k] ?? { value: 0 }));
    const show = (ok: boolean, text: string): void => {
      noiseStatus.textContent = text;
      noiseStatus.classList.toggle("invalid", !ok);
      noiseStatus.dataset["ok"] = String(ok);
    };
    if (problems.length) return show(false, problems.join("; "));
    if (!e || n === 0) return show(true, "");
    show(true, `${n} noise(s) changed: checking…`);
    noiseDryTimer = window.setTimeout(() => {
      ctx.api.call<LocaliserNoiseOut>("PUT", "/api/params/localiser?dry_run=true", { version, noises: e }, { quiet: true }).then(
        () => show(true, `${n} noise(s) changed: valid (checked by the server), not applied yet`),
        (err: unknown) => {
          noiseApply.disabled = true;
          show(false, err instanceof Error ? err.message : String(err));
        },
      );
    }, DRY_RUN_DELAY_MS);
  };

  const showNoises = (out: LocaliserNoiseOut): void => {
    setVersion(out.version);
    const firstTime = liveNoises === null;
    liveNoises = out.noises;
    if (firstTime) {
      noiseTable.replaceChildren(
        el("tr", {}, ""),
        ...Object.keys(out.noises).map((key) => {
          const row = el("tr");
          const box = el("input", { type: "text", "data-key": key, size: "22" });
          box.oninput = () => {
            const like = liveNoises?.[key];
            if (like === undefined) return;
            noiseDraft[key] = parseNoise(key, box.value, like);
            noiseCheck();
          };
          noiseInputs.set(key, box);
          const cell = el("td");
          cell.append(box);
          row.append(el("td", {}, key), cell, el("td", { class: "tun-default", "data-key": key }));
          return row;
        }),
      );
      const head = noiseTable.firstElementChild;
      head?.append(el("th", {}, "noise"), el("th", {}, "value"), el("th", {}, "default"));
    }
    for (const [key, box] of noiseInputs) {
      const v = out.noises[key];
      const d = noiseDraft[key];
      const dirty = d !== undefined && ("problem" in d || formatNoise(d.value) !== formatNoise(v ?? 0));
      if (v !== undefined && document.activeElement !== box && !dirty) {
        box.value = formatNoise(v);
        noiseDraft[key] = { value: v };
      }
    }
    showNoiseDefaults();
    noiseCheck();
  };

  const showNoiseDefaults = (): void => {
    for (const cell of noiseTable.querySelectorAll<HTMLElement>("td.tun-default")) {
      const key = cell.dataset["key"] ?? "";
      const d = defaultNoises?.[key];
      cell.textContent = d === undefined ? "" : formatNoise(d);
    }
  };

  const putNoises = (noises: Noises, done: string): void => {
    if (!liveNoises || Object.keys(noises).length === 0) return;
    const before = Object.fromEntries(Object.keys(noises).map((k) => [k, liveNoises?.[k] ?? 0]));
    ctx.api.call<LocaliserNoiseOut>("PUT", "/api/params/localiser", { version, noises }).then(
      (out) => {
        noiseUndoValues = before;
        for (const [k, v] of Object.entries(noises)) {
          noiseDraft[k] = { value: v };
          const box = noiseInputs.get(k);
          if (box) box.value = formatNoise(out.noises[k] ?? v);
        }
        showNoises(out);
        noiseStatus.textContent = `${done}: version ${out.version}${out.localiser_running ? " (the localiser restarted with them)" : ""}`;
        noiseStatus.classList.remove("invalid");
        noiseStatus.dataset["ok"] = "true";
      },
      (err: unknown) => {
        noiseStatus.textContent = err instanceof Error ? err.message : String(err);
        noiseStatus.classList.add("invalid");
      },
    );
  };
  noiseApply.onclick = () => {
    const e = noiseEdit();
    if (e) putNoises(e, `applied ${Object.keys(e).length} noise(s)`);
  };
  noiseUndo.onclick = () => {
    if (noiseUndoValues) putNoises(noiseUndoValues, "put back the noises before the last apply");
  };
  noiseDefaults.onclick = () => {
    if (defaultNoises && liveNoises) putNoises(changedNoises(defaultNoises, liveNoises), "back to the package's noises");
  };

  // -- the inputs the networks are fed now ------------------------------------------------
  const unsub = ctx.store.subscribe((s) => {
    const ex = s.state?.explain as Record<string, unknown> | undefined;
    const inputs = (ex?.["inputs"] ?? null) as Record<string, Record<string, number>> | null;
    const fed = inputs?.[net()] ?? null;
    for (const [input, p] of plots) {
      const v = fed?.[input];
      p.setValue(typeof v === "number" ? v : null);
    }
  });

  ctx.api.call<MembershipDefaultsOut>("GET", "/api/params/membership/defaults", undefined, { quiet: true }).then(
    (d) => {
      defaults = d.terms as Terms;
      plotsKey = "";
      rebuildPlots();
      showPlots();
      showForm();
      showVersion();
    },
    () => undefined,
  );
  ctx.api.call<LocaliserNoiseDefaultsOut>("GET", "/api/params/localiser/defaults", undefined, { quiet: true }).then(
    (d) => {
      defaultNoises = d.noises;
      showNoiseDefaults();
      noiseCheck();
    },
    () => undefined,
  );
  load();
  const timer = window.setInterval(() => {
    if (document.visibilityState === "visible" && pending === 0 && !dragging) load();
  }, REFRESH_MS);
  return () => {
    window.clearInterval(timer);
    window.clearTimeout(dryTimer);
    window.clearTimeout(noiseDryTimer);
    unsub();
    for (const p of plots.values()) p.destroy();
    if (downloadUrl) URL.revokeObjectURL(downloadUrl);
    ctx.root.replaceChildren();
  };
};
