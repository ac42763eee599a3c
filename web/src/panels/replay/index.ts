// The replay's timeline (a console started by `nfnav replay`): play / pause, the speed, a
// slider over the recording's span with its events as markers (a click jumps there), a
// cycle back and forward, the time shown and the files. Every control goes through
// /api/replay; what is shown comes back with the state (state.replay), like everything else,
// but the events, which do not change, come once from GET /api/replay (./summary.ts).
// Keys: space plays or pauses, the left and right arrows step (not while typing or on the
// slider, which has arrows of its own).
import type { ReplayMarkerOut, ReplayState } from "../../generated/api";
import { el, type Panel } from "../../core/panel";
import { OTHER_COLOUR, PRIMARY_COLOUR } from "./colours";
import { fraction, markerColour, markerTitle } from "./markers";
import { replaySummary } from "./summary";

const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 4, 8, 20];
// While the slider is dragged, a seek goes out at most this often (the last one always).
const SEEK_EVERY_MS = 100;

export const replayPanel: Panel = (ctx) => {
  const h = el("h2", {}, "Replay");
  const files = el("div", { class: "readout", id: "replay-files" });
  const bar = el("div", { class: "toolbar" });
  const back = el("button", { id: "replay-back", title: "one cycle back (←)" }, "◀ step");
  const play = el("button", { id: "replay-play", title: "play / pause (space)" }, "▶ Play");
  const forward = el("button", { id: "replay-forward", title: "one cycle forward (→)" }, "step ▶");
  const speed = el("select", { id: "replay-speed", title: "playback speed, × real time" });
  for (const k of SPEEDS) speed.append(el("option", { value: String(k) }, `${k}×`));
  const time = el("span", { class: "readout", id: "replay-time" });
  bar.append(back, play, forward, speed, time);
  const track = el("div", { class: "replay-track" });
  const markers = el("div", { class: "replay-markers", id: "replay-markers" });
  const slider = el("input", { id: "replay-slider", type: "range", min: "0", max: "1", step: "0.1", value: "0" });
  track.append(markers, slider);
  const legend = el("div", { class: "readout", id: "replay-legend" });
  ctx.root.append(h, files, bar, track, legend);

  let shown: ReplayState | null = null;
  const seek = (timeS: number): void => ctx.api.send("PUT", "/api/replay/seek", { time_s: timeS });
  const toggle = (): void => ctx.api.send("POST", shown?.playing ? "/api/replay/pause" : "/api/replay/play");
  const stepBy = (cycles: number): void => ctx.api.send("POST", "/api/replay/step", { cycles });
  play.onclick = toggle;
  back.onclick = () => stepBy(-1);
  forward.onclick = () => stepBy(1);
  speed.onchange = () => ctx.api.send("PUT", "/api/replay/speed", { speed: Number(speed.value) });

  // Dragging: seeks at most every SEEK_EVERY_MS, and the state does not move the thumb
  // under the pointer; the change at the end is always sent.
  let dragging = false;
  let lastSeek = 0;
  slider.addEventListener("pointerdown", () => {
    dragging = true;
  });
  const released = (): void => {
    dragging = false;
  };
  slider.addEventListener("pointerup", released);
  slider.addEventListener("pointercancel", released);
  slider.addEventListener("input", () => {
    const now = performance.now();
    if (now - lastSeek < SEEK_EVERY_MS) return;
    lastSeek = now;
    seek(Number(slider.value));
  });
  slider.addEventListener("change", () => {
    dragging = false;
    lastSeek = performance.now();
    seek(Number(slider.value));
  });

  let markersFor = "";
  let events: ReplayMarkerOut[] | null = null; // from GET /api/replay, once
  let asked = false;
  const showMarkers = (r: ReplayState): void => {
    if (events === null) {
      if (!asked) {
        asked = true;
        replaySummary(ctx.api)
          .then((summary) => {
            events = summary.events;
            if (shown) showMarkers(shown);
          })
          .catch(() => {
            asked = false; // try again with the next state
          });
      }
      return;
    }
    const key = `${r.start_s}:${r.end_s}:${events.length}`;
    if (key === markersFor) return;
    markersFor = key;
    markers.replaceChildren(
      ...events.map((m) => {
        const b = el("button", {
          class: "marker",
          title: markerTitle(m),
          "data-kind": m.kind,
          "data-time": String(m.time_s),
        });
        b.style.left = `${(100 * fraction(m.time_s, r.start_s, r.end_s)).toFixed(3)}%`;
        b.style.background = markerColour(m.kind);
        b.onclick = () => seek(m.time_s);
        return b;
      }),
    );
    markers.dataset["count"] = String(events.length);
  };

  const unsub = ctx.store.subscribe((s) => {
    const r = s.state?.replay ?? null;
    if (r === null) return;
    shown = r;
    const first = r.files[0] ?? "";
    const controller = s.state?.controller ?? "";
    files.textContent = `replaying ${first} (${controller}) · map from ${r.map_from}`;
    play.textContent = r.playing ? "❚❚ Pause" : "▶ Play";
    play.classList.toggle("active", r.playing);
    back.disabled = r.cycle <= 0;
    forward.disabled = r.cycle >= r.cycles - 1;
    slider.min = String(r.start_s);
    slider.max = String(r.end_s);
    slider.step = String(r.period_s > 0 ? r.period_s : 0.1);
    if (!dragging) slider.value = String(r.time_s);
    const sp = String(r.speed);
    if (document.activeElement !== speed && speed.value !== sp) {
      if (![...speed.options].some((o) => o.value === sp)) speed.append(el("option", { value: sp }, `${sp}×`));
      speed.value = sp;
    }
    time.textContent = `t ${r.time_s.toFixed(1)} s of ${r.start_s.toFixed(1)}–${r.end_s.toFixed(1)} s · cycle ${r.cycle + 1}/${r.cycles}`;
    time.dataset["time"] = r.time_s.toFixed(2);
    showMarkers(r);
    const rows: [string, string][] = [[PRIMARY_COLOUR, `${first} (${controller})`]];
    for (const o of r.others) rows.push([OTHER_COLOUR, `${o.file} (${o.controller}) · t ${o.time_s.toFixed(1)} s`]);
    const key = JSON.stringify(rows);
    if (legend.dataset["key"] !== key) {
      legend.dataset["key"] = key;
      legend.replaceChildren(
        ...rows.map(([colour, text]) => {
          const item = el("span", { class: "legend-item" });
          const line = el("span", { class: "legend-line" }, "━");
          line.style.color = colour;
          item.append(line, ` ${text}`);
          return item;
        }),
      );
    }
    legend.dataset["others"] = String(r.others.length);
  });

  const typing = (ev: KeyboardEvent): boolean =>
    ev.target instanceof HTMLInputElement || ev.target instanceof HTMLSelectElement || ev.target instanceof HTMLTextAreaElement;
  const keys = (ev: KeyboardEvent): void => {
    if (typing(ev) || shown === null) return;
    if (ev.key === " ") {
      ev.preventDefault();
      toggle();
    } else if (ev.key === "ArrowLeft" || ev.key === "ArrowRight") {
      ev.preventDefault();
      stepBy(ev.key === "ArrowLeft" ? -1 : 1);
    }
  };
  window.addEventListener("keydown", keys);
  return () => {
    unsub();
    window.removeEventListener("keydown", keys);
    ctx.root.replaceChildren();
  };
};
