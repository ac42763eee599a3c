// The tuning panel's data, as pure functions: terms maps (network -> input -> label ->
// term), what a draft changes against what the server runs, the handles a term is dragged
// by and what a drag does to its parameters.
import { membership, termProblem, type TermShape } from "../../core/membership";

export type Terms = Record<string, Record<string, Record<string, TermShape>>>;

export const cloneTerms = (t: Terms): Terms => JSON.parse(JSON.stringify(t)) as Terms;

export const sameTerm = (a: TermShape | undefined, b: TermShape | undefined): boolean =>
  a !== undefined && b !== undefined && a.kind === b.kind && a.params.length === b.params.length && a.params.every((v, i) => v === b.params[i]);

// The terms of `draft` that differ from `base`, as a PUT's `terms` (only those).
export function changedTerms(draft: Terms, base: Terms): Terms {
  const out: Terms = {};
  for (const [net, inputs] of Object.entries(draft)) {
    for (const [input, labels] of Object.entries(inputs)) {
      for (const [label, term] of Object.entries(labels)) {
        if (sameTerm(term, base[net]?.[input]?.[label])) continue;
        ((out[net] ??= {})[input] ??= {})[label] = { kind: term.kind, params: [...term.params] };
      }
    }
  }
  return out;
}

export const countTerms = (t: Terms): number =>
  Object.values(t).reduce((n, inputs) => n + Object.values(inputs).reduce((m, labels) => m + Object.keys(labels).length, 0), 0);

// `terms` restricted to the terms `edit` names (the values before an edit: what Undo puts back).
export function pick(terms: Terms, edit: Terms): Terms {
  const out: Terms = {};
  for (const [net, inputs] of Object.entries(edit)) {
    for (const [input, labels] of Object.entries(inputs)) {
      for (const label of Object.keys(labels)) {
        const t = terms[net]?.[input]?.[label];
        if (t) ((out[net] ??= {})[input] ??= {})[label] = { kind: t.kind, params: [...t.params] };
      }
    }
  }
  return out;
}

// Every problem of a draft, "net.input.label: what" (the server's rules, mirrored).
export function draftProblems(edit: Terms): string[] {
  const out: string[] = [];
  for (const [net, inputs] of Object.entries(edit)) {
    for (const [input, labels] of Object.entries(inputs)) {
      for (const [label, term] of Object.entries(labels)) {
        const p = termProblem(term);
        if (p) out.push(`${net}.${input}.${label}: ${p}`);
      }
    }
  }
  return out;
}

export type HandleKind = "centre" | "width" | "left" | "right";

export interface Handle {
  which: HandleKind;
  x: number; // in the input's unit
  mu: number;
}

// Where a term is grabbed: its centre (the peak, or a sigmoid's midpoint) moves the whole
// term; its width handle (gaussian c + a at mu = 1/e, sigmoid c + a at mu = 0.73) or a
// triangle's feet change its width.
export function handles(t: TermShape): Handle[] {
  const p = t.params;
  if (t.kind === "triangular") {
    const [l = 0, c = 0, r = 0] = p;
    return [
      { which: "left", x: l, mu: 0 },
      { which: "centre", x: c, mu: 1 },
      { which: "right", x: r, mu: 0 },
    ];
  }
  const [c = 0, a = 1] = p;
  return [
    { which: "centre", x: c, mu: membership(t, c) },
    { which: "width", x: c + a, mu: membership(t, c + a) },
  ];
}

const round = (v: number): number => Math.round(v * 1000) / 1000;

// The term with handle `which` dragged to `x` (rounded to 0.001 of the unit).
export function dragged(t: TermShape, which: HandleKind, x: number, minWidth: number): TermShape {
  const p = [...t.params];
  if (t.kind === "triangular") {
    const [l = 0, c = 0, r = 0] = p;
    if (which === "centre") {
      const d = round(x) - c;
      return { kind: t.kind, params: [round(l + d), round(c + d), round(r + d)] };
    }
    if (which === "left") return { kind: t.kind, params: [Math.min(round(x), c), c, r === Math.min(round(x), c) ? r + minWidth : r] };
    return { kind: t.kind, params: [l, c, Math.max(round(x), c, l + minWidth)] };
  }
  const [c = 0, a = 1] = p;
  if (which === "centre") return { kind: t.kind, params: [round(x), a] };
  let w = round(x - c);
  if (t.kind === "gaussian") w = Math.max(Math.abs(w), minWidth);
  else if (Math.abs(w) < minWidth) w = a < 0 ? -minWidth : minWidth;
  return { kind: t.kind, params: [c, w] };
}

// Each term's membership degree at `x` (the input the network was fed at the last step).
export const degreesAt = (labels: Record<string, TermShape>, x: number): Record<string, number> =>
  Object.fromEntries(Object.entries(labels).map(([label, t]) => [label, membership(t, x)]));
