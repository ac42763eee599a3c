// The client's picture of the session: a pure reducer over typed actions, plus subscribers.
import type { StateOut } from "../generated/api";
import type { GridFrame } from "./grid";

export interface WorldMap {
  name: string;
  bounds: { xmin: number; ymin: number; xmax: number; ymax: number };
  obstacles: Obstacle[];
  starts: { name: string; x: number; y: number; heading_deg: number }[];
  goals: { name: string; x: number; y: number }[];
  access_points: { name: string; x: number; y: number }[];
}

export interface Obstacle {
  id?: string;
  type: "polygon" | "polyline" | "circle";
  points?: [number, number][];
  center?: [number, number];
  radius_m?: number;
  thickness_m?: number;
}

export interface ConsoleState {
  connected: boolean;
  state: StateOut | null;
  world: WorldMap | null;
  mapVersion: number;
  grid: GridFrame | null;
  trail: [number, number][];
  estTrail: [number, number][];
  // The wheels' dead reckoning (simulator with the localiser; on a robot it is the trail).
  odomTrail: [number, number][];
}

export type Action =
  | { type: "connected"; connected: boolean }
  | { type: "snapshot"; state: StateOut; world: WorldMap; mapVersion: number }
  | { type: "delta"; changes: Partial<StateOut> }
  | { type: "world"; world: WorldMap; mapVersion: number }
  | { type: "grid"; grid: GridFrame | null };

const TRAIL_POINTS = 5000;

export const initialState: ConsoleState = {
  connected: false,
  state: null,
  world: null,
  mapVersion: 0,
  grid: null,
  trail: [],
  estTrail: [],
  odomTrail: [],
};

function pushTrail(trail: [number, number][], x: number, y: number): [number, number][] {
  const last = trail[trail.length - 1];
  if (last !== undefined && Math.hypot(last[0] - x, last[1] - y) < 0.02) return trail;
  const out = trail.length >= TRAIL_POINTS ? trail.slice(1) : trail.slice();
  out.push([x, y]);
  return out;
}

export function reduce(s: ConsoleState, a: Action): ConsoleState {
  switch (a.type) {
    case "connected":
      return { ...s, connected: a.connected };
    case "snapshot":
      return { ...s, state: a.state, world: a.world, mapVersion: a.mapVersion, trail: [], estTrail: [], odomTrail: [] };
    case "world":
      return { ...s, world: a.world, mapVersion: a.mapVersion };
    case "grid":
      return { ...s, grid: a.grid };
    case "delta": {
      if (s.state === null) return s;
      const state = { ...s.state, ...a.changes } as StateOut;
      let trail = s.trail;
      let estTrail = s.estTrail;
      let odomTrail = s.odomTrail;
      const jumped = Math.hypot(state.pose_true.x_m - s.state.pose_true.x_m, state.pose_true.y_m - s.state.pose_true.y_m) > 1.0;
      // A reset, a new start or a new map: the old trail belongs to another run.
      if (state.time_s < s.state.time_s || jumped) {
        trail = [];
        estTrail = [];
        odomTrail = [];
      }
      trail = pushTrail(trail, state.pose_true.x_m, state.pose_true.y_m);
      if (state.pose_est) estTrail = pushTrail(estTrail, state.pose_est.x_m, state.pose_est.y_m);
      if (state.pose_odom && state.backend === "sim") {
        odomTrail = pushTrail(odomTrail, state.pose_odom.x_m, state.pose_odom.y_m);
      }
      return { ...s, state, trail, estTrail, odomTrail };
    }
  }
}

export class Store {
  private current: ConsoleState = initialState;
  private listeners = new Set<(s: ConsoleState) => void>();

  get value(): ConsoleState {
    return this.current;
  }

  dispatch(a: Action): void {
    this.current = reduce(this.current, a);
    for (const l of this.listeners) l(this.current);
  }

  subscribe(l: (s: ConsoleState) => void): () => void {
    this.listeners.add(l);
    return () => this.listeners.delete(l);
  }
}
