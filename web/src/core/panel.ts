// The panel contract: init(ctx) returns a dispose function.
import type { Api } from "./api";
import type { Store } from "./store";

export type Tool = "pan" | "rect" | "polygon" | "wall" | "move" | "delete" | "start" | "goal" | "ap";

export interface View {
  // world metres -> canvas pixels: px = (x - cx) * scale + w/2, py = h/2 - (y - cy) * scale
  cx: number;
  cy: number;
  scale: number;
}

export interface WorldPointer {
  kind: "down" | "move" | "up";
  x: number;
  y: number;
}

export interface PanelContext {
  // The editor's pointer handler on the map (world metres) and its preview polyline.
  mapPointer: { handler: ((e: WorldPointer) => boolean) | null; preview: [number, number][] };
  root: HTMLElement;
  store: Store;
  api: Api;
  tool: { current: Tool; listeners: Set<(t: Tool) => void> };
  message: (text: string) => void;
}

export type Panel = (ctx: PanelContext) => () => void;

export function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Record<string, string> = {},
  text = "",
): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}
