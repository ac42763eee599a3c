// Membership functions in the page: the three shapes of core/fuzzy/membership.py, their
// parameter checks (the same rules the server applies, so a draft is judged as it is typed),
// where each changes (server/behaviour_curves.py's spans) and the colours the charts pair
// terms by. The server stays the judge: an edit is also dry-run there before it is applied.

export interface TermShape {
  kind: string;
  params: number[];
}

export const PARAMETER_NAMES: Record<string, readonly string[]> = {
  gaussian: ["c", "a"],
  sigmoid: ["c", "a"],
  triangular: ["l", "c", "r"],
};

const COLORS = ["#e63946", "#2a9d8f", "#1d3557", "#f4a261", "#6a4c93", "#8ab17d", "#b5838d", "#457b9d"];

export const termColor = (i: number): string => COLORS[i % COLORS.length] ?? "#000";

function sigmoid(z: number): number {
  const e = Math.exp(-Math.abs(z));
  return z >= 0 ? 1 / (1 + e) : e / (1 + e);
}

// mu(x) in [0, 1] (NaN for a shape the checks refuse).
export function membership(t: TermShape, x: number): number {
  const p = t.params;
  if (t.kind === "gaussian") {
    const [c = 0, a = 1] = p;
    const z = (x - c) / a;
    return Math.exp(-(z * z));
  }
  if (t.kind === "sigmoid") {
    const [c = 0, a = 1] = p;
    return sigmoid((x - c) / a);
  }
  if (t.kind === "triangular") {
    const [l = 0, c = 0, r = 0] = p;
    const rise = l === c ? 1 : (x - l) / (c - l);
    const fall = c === r ? 1 : (r - x) / (r - c);
    return Math.min(1, Math.max(0, Math.min(rise, fall)));
  }
  return Number.NaN;
}

// What is wrong with a term, in the server's words (core.fuzzy.membership), or null.
export function termProblem(t: TermShape): string | null {
  const names = PARAMETER_NAMES[t.kind];
  if (!names) return `unknown membership kind ${t.kind} (expected one of ${Object.keys(PARAMETER_NAMES).join(", ")})`;
  if (t.params.length !== names.length) return `${t.kind} takes ${names.length} parameters (${names.join(", ")}), got ${t.params.length}`;
  for (const [i, v] of t.params.entries()) {
    if (!Number.isFinite(v)) return `${t.kind} ${names[i] ?? "?"} must be a finite number`;
  }
  const p = t.params;
  if (t.kind === "gaussian" && (p[1] ?? 0) <= 0) return `gaussian width a must be > 0, got a=${p[1]}`;
  if (t.kind === "sigmoid" && p[1] === 0) return "sigmoid slope a must be non-zero (negative for a decreasing curve)";
  if (t.kind === "triangular") {
    const [l = 0, c = 0, r = 0] = p;
    if (l > c) return `triangular l must be <= c, got l=${l} > c=${c}`;
    if (c > r) return `triangular c must be <= r, got c=${c} > r=${r}`;
    if (l === r) return `triangular l < r required (zero width), got l = c = r = ${l}`;
  }
  return null;
}

// Where the term changes (a gaussian c ± 2.5 a, a sigmoid c ± 5 |a|, a triangle [l, r]
// and a tenth of its width beyond), in its input's unit.
export function termSpan(t: TermShape): [number, number] {
  const p = t.params;
  if (t.kind === "gaussian") return [(p[0] ?? 0) - 2.5 * (p[1] ?? 1), (p[0] ?? 0) + 2.5 * (p[1] ?? 1)];
  if (t.kind === "sigmoid") {
    const half = 5 * Math.abs(p[1] ?? 1);
    return [(p[0] ?? 0) - half, (p[0] ?? 0) + half];
  }
  const [l = 0, , r = 1] = p;
  const pad = 0.1 * (r - l);
  return [l - pad, r + pad];
}

// `n` evenly spread points over every term's span (finite terms only).
export function samplesOver(terms: TermShape[], n = 121): number[] {
  let lo = Infinity;
  let hi = -Infinity;
  for (const t of terms) {
    if (termProblem(t) !== null) continue;
    const [a, b] = termSpan(t);
    lo = Math.min(lo, a);
    hi = Math.max(hi, b);
  }
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) [lo, hi] = [-1, 1];
  if (!(hi > lo)) [lo, hi] = [lo - 1, hi + 1];
  return Array.from({ length: n }, (_, i) => lo + ((hi - lo) * i) / (n - 1));
}
