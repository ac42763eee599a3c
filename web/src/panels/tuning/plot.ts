// One input's membership functions, editable: the draft's curves solid, the package's
// defaults dashed where a term differs from them, a handle at each term's centre and width
// to drag (absolutely placed elements over the plot, so a pointer or a test grabs them),
// and the input the network was fed at the last step as a vertical line with a dot on each
// curve; the key says each term's degree there (the terms firing now stand out).
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { membership, termColor, type TermShape } from "../../core/membership";
import { membershipOptions } from "../../core/membership_plot";
import { el } from "../../core/panel";
import { degreesAt, handles, sameTerm, type HandleKind } from "./model";

export interface PlotSpec {
  net: string;
  input: string;
  labels: string[];
  x: number[];
  onSelect: (label: string) => void;
  // A handle moved to `x` (in the input's unit); `done` when it is let go.
  onDrag: (label: string, which: HandleKind, x: number, done: boolean) => void;
}

export interface InputPlot {
  box: HTMLElement;
  show: (terms: Record<string, TermShape>, defaults: Record<string, TermShape> | null, selected: string | null) => void;
  setValue: (x: number | null) => void;
  destroy: () => void;
}

const FIRING = 0.05; // a degree above this counts as firing (the key shows it bold)

export function inputPlot(spec: PlotSpec): InputPlot {
  const box = el("div", { class: "tun-chart", "data-net": spec.net, "data-input": spec.input });
  let terms: Record<string, TermShape> = {};
  let defaults: Record<string, TermShape> | null = null;
  let selected: string | null = null;
  let value: number | null = null;
  const lo = spec.x[0] ?? -1;
  const hi = spec.x[spec.x.length - 1] ?? 1;
  const minWidth = (hi - lo) / 400;

  const series: uPlot.Series[] = [{ label: spec.input }];
  spec.labels.forEach((label, i) => series.push({ label, stroke: termColor(i), width: 2 }));
  spec.labels.forEach((label, i) => series.push({ label: `${label} default`, stroke: termColor(i), width: 1, dash: [5, 4] }));

  const curves = (): uPlot.AlignedData => {
    const ys = spec.labels.map((l) => spec.x.map((x) => (terms[l] ? membership(terms[l], x) : null)));
    const ds = spec.labels.map((l) => {
      const d = defaults?.[l];
      return spec.x.map((x) => (d && !sameTerm(d, terms[l]) ? membership(d, x) : null));
    });
    return [spec.x, ...ys, ...ds] as uPlot.AlignedData;
  };

  const handleEls = new Map<string, HTMLDivElement>(); // `${label}/${which}`
  const placeHandles = (u: uPlot): void => {
    const width = u.over.clientWidth;
    for (const label of spec.labels) {
      const t = terms[label];
      if (!t) continue;
      for (const h of handles(t)) {
        const e = handleEls.get(`${label}/${h.which}`);
        if (!e) continue;
        const left = u.valToPos(h.x, "x");
        e.hidden = !(left >= -2 && left <= width + 2);
        e.style.left = `${left}px`;
        e.style.top = `${u.valToPos(h.mu, "y")}px`;
        e.classList.toggle("selected", label === selected);
      }
    }
  };

  const drawValue = (u: uPlot): void => {
    if (value === null || !Number.isFinite(value)) return;
    const ctx = u.ctx;
    const px = u.valToPos(Math.min(hi, Math.max(lo, value)), "x", true);
    ctx.save();
    ctx.strokeStyle = "#111";
    ctx.lineWidth = 1.5 * devicePixelRatio;
    ctx.setLineDash([2 * devicePixelRatio, 2 * devicePixelRatio]);
    ctx.beginPath();
    ctx.moveTo(px, u.bbox.top);
    ctx.lineTo(px, u.bbox.top + u.bbox.height);
    ctx.stroke();
    ctx.setLineDash([]);
    spec.labels.forEach((label, i) => {
      const t = terms[label];
      if (!t || value === null) return;
      ctx.fillStyle = termColor(i);
      ctx.beginPath();
      ctx.arc(px, u.valToPos(membership(t, value), "y", true), 3.5 * devicePixelRatio, 0, 2 * Math.PI);
      ctx.fill();
    });
    ctx.restore();
  };

  const plot = new uPlot(
    membershipOptions(spec.input, series, { hooks: { draw: [placeHandles, drawValue] } }),
    curves(),
    box,
  );

  // Handles: a pointer pressed on one drags it (captured, so it may leave the handle).
  spec.labels.forEach((label, i) => {
    const kinds: HandleKind[] = ["centre", "width", "left", "right"];
    for (const which of kinds) {
      const e = el("div", { class: `tun-handle tun-${which}`, "data-term": label, "data-which": which, title: `${label}: drag the ${which}` });
      e.style.borderColor = termColor(i);
      e.hidden = true;
      let dragging = false;
      const at = (ev: PointerEvent): number => plot.posToVal(ev.clientX - plot.over.getBoundingClientRect().left, "x");
      e.addEventListener("pointerdown", (ev) => {
        ev.preventDefault();
        ev.stopPropagation();
        dragging = true;
        e.setPointerCapture(ev.pointerId);
        spec.onSelect(label);
      });
      e.addEventListener("pointermove", (ev) => {
        if (dragging) spec.onDrag(label, which, at(ev), false);
      });
      const end = (ev: PointerEvent): void => {
        if (!dragging) return;
        dragging = false;
        spec.onDrag(label, which, at(ev), true);
      };
      e.addEventListener("pointerup", end);
      e.addEventListener("pointercancel", end);
      handleEls.set(`${label}/${which}`, e);
      plot.over.append(e);
    }
  });

  const key = el("div", { class: "readout tun-key" });
  const keyItems = spec.labels.map((label, i) => {
    const item = el("span", { "data-term": label, class: "tun-term" }, label);
    item.style.color = termColor(i);
    item.onclick = () => spec.onSelect(label);
    key.append(item);
    return item;
  });
  const note = el("span", { class: "tun-note" });
  key.append(note);
  box.append(key);

  const showKey = (): void => {
    const degrees = value === null ? null : degreesAt(terms, value);
    let strongest: string | null = null;
    if (degrees) for (const [l, d] of Object.entries(degrees)) if (strongest === null || d > (degrees[strongest] ?? 0)) strongest = l;
    spec.labels.forEach((label, i) => {
      const item = keyItems[i];
      if (!item) return;
      const d = degrees?.[label];
      item.textContent = d === undefined ? label : `${label} ${d.toFixed(2)}`;
      item.dataset["degree"] = d === undefined ? "" : d.toFixed(3);
      item.classList.toggle("firing", d !== undefined && d > FIRING);
      item.classList.toggle("strongest", label === strongest && (d ?? 0) > FIRING);
      item.classList.toggle("selected", label === selected);
      item.classList.toggle("changed", defaults !== null && !sameTerm(defaults[label], terms[label]));
    });
    box.dataset["inputValue"] = value === null ? "" : value.toFixed(3);
    note.textContent = value === null ? "· no input yet" : `· input now ${value.toFixed(2)}`;
  };

  // Handles are shown for the kinds a term has (a triangle's feet, a width otherwise).
  const showHandles = (): void => {
    for (const label of spec.labels) {
      const present = new Set(terms[label] ? handles(terms[label]).map((h) => h.which) : []);
      for (const which of ["centre", "width", "left", "right"] as HandleKind[]) {
        const e = handleEls.get(`${label}/${which}`);
        if (e && !present.has(which)) e.hidden = true;
        if (e) e.dataset["present"] = String(present.has(which));
      }
    }
  };

  return {
    box,
    show: (t, d, s) => {
      terms = t;
      defaults = d;
      selected = s;
      showHandles();
      plot.setData(curves(), false); // redraws: the handles are placed by the draw hook
      showKey();
    },
    setValue: (x) => {
      if (x === value) return;
      value = x;
      plot.redraw(false, false);
      showKey();
    },
    destroy: () => plot.destroy(),
  };
}
