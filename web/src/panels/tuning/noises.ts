// The localiser's filter noises as the form shows them: a number, or a list of numbers
// written "a, b, c"; parsed and checked with the server's rules (finite, >= 0, the same
// shape as the value it replaces) as they are typed.
export type Noise = number | number[];
export type Noises = Record<string, Noise>;

export const formatNoise = (v: Noise): string => (Array.isArray(v) ? v.map(String).join(", ") : String(v));

// The typed text as the value it stands for, or the problem in the server's words.
export function parseNoise(key: string, text: string, like: Noise): { value: Noise } | { problem: string } {
  const parts = text.split(",").map((s) => s.trim());
  const numbers = parts.map((s) => (s === "" ? Number.NaN : Number(s)));
  const shape = Array.isArray(like) ? `a list of ${like.length} numbers` : "a number";
  if (numbers.some((v) => !Number.isFinite(v) || v < 0)) return { problem: `noises.${key}: give finite numbers >= 0 (${shape})` };
  if (Array.isArray(like)) {
    if (numbers.length !== like.length) return { problem: `noises.${key}: give ${shape}` };
    return { value: numbers };
  }
  if (numbers.length !== 1) return { problem: `noises.${key}: give ${shape}` };
  return { value: numbers[0] ?? 0 };
}

export const sameNoise = (a: Noise | undefined, b: Noise | undefined): boolean =>
  JSON.stringify(a) === JSON.stringify(b);

// The noises of `draft` that differ from `base` (a PUT's `noises`).
export const changedNoises = (draft: Noises, base: Noises): Noises =>
  Object.fromEntries(Object.entries(draft).filter(([k, v]) => !sameNoise(v, base[k])));
