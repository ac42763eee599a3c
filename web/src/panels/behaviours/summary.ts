// The behaviours panel's words as data: pure functions of GET /api/behaviours' answer.
import type { BehaviourOut, NetworkSetOut, RmseOut } from "../../generated/api";

export const HAND_TUNED = "hand-tuned";

const ORIGINS: Record<NetworkSetOut["origin"], string> = {
  "hand-tuned": "hand-tuned",
  "command-line": "learned, from serve --behaviour-params",
  upload: "learned, loaded into the console",
};

// The learned set the charts draw beside the hand-tuned one: the one asked for, else the
// one in use when it is learned, else the last loaded; null when none is loaded.
export function comparedSet(b: BehaviourOut, wanted: string | null): NetworkSetOut | null {
  const learned = b.sets.filter((s) => s.name !== HAND_TUNED);
  return (
    learned.find((s) => s.name === wanted) ??
    learned.find((s) => s.active) ??
    learned[learned.length - 1] ??
    null
  );
}

export function handTuned(b: BehaviourOut): NetworkSetOut | null {
  return b.sets.find((s) => s.name === HAND_TUNED) ?? null;
}

// "drives on: wf.json (learned, ...)"; says so when the running controller has no networks.
export function activeLine(b: BehaviourOut, controller: string): string {
  const s = b.sets.find((x) => x.active);
  const origin = s ? ORIGINS[s.origin] : "";
  const head = s && s.name !== HAND_TUNED ? `drives on: ${b.active} (${origin})` : `drives on: ${b.active}`;
  return b.in_use ? head : `${head} · not in use: ${controller} has no behaviour networks`;
}

function rmse(r: RmseOut, outputs: string[]): string {
  const n = (v: number | null | undefined): string => (v === null || v === undefined ? "—" : v.toFixed(2));
  return outputs.map((o, i) => `${o} ${n(r.before[i])} → ${n(r.after[i])}`).join(", ");
}

// How the compared set was fitted (its file's "fit"), in one line.
export function fitLine(s: NetworkSetOut | null): string {
  if (s === null) return "no learned network: load a file nfnav train wrote (or serve --behaviour-params)";
  const f = s.fit;
  if (f === null) return `${s.name} (v${s.version}): its file carries no fit report`;
  const pairs = f.pairs === null ? "" : `, ${f.pairs} pairs`;
  return `${s.name} (v${s.version}, ${f.method}${pairs}): held-out RMSE ${rmse(f.held_out, f.outputs)}; training ${rmse(f.train, f.outputs)}`;
}
