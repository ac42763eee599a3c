// The websocket: subprotocol nfnav.v1, snapshot then deltas, binary grid frames; reconnects.
// Each snapshot and delta is acknowledged once handled ({"type": "ack", "seq"}), so a busy
// tab gets the newest state when it catches up instead of a backlog (server/ws.py).
import type { DeltaMsg, SnapshotMsg, WorldMsg } from "../generated/api";
import { decodeGrid } from "./grid";
import type { Store, WorldMap } from "./store";

export const PROTOCOL = "nfnav.v1";

export function connect(store: Store): () => void {
  let ws: WebSocket | null = null;
  let closed = false;
  let retry: number | undefined;

  const ack = (seq: number): void => {
    if (ws?.readyState === WebSocket.OPEN) ws.send(JSON.stringify({ type: "ack", seq }));
  };

  const open = (): void => {
    const scheme = window.location.protocol === "https:" ? "wss" : "ws";
    // The token, when the page has one, travels in its cookie (see core/api.ts).
    ws = new WebSocket(`${scheme}://${window.location.host}/ws`, [PROTOCOL]);
    ws.binaryType = "arraybuffer";
    ws.onopen = () => store.dispatch({ type: "connected", connected: true });
    ws.onclose = () => {
      store.dispatch({ type: "connected", connected: false });
      if (!closed) retry = window.setTimeout(open, 1000);
    };
    ws.onmessage = (ev: MessageEvent<string | ArrayBuffer>) => {
      if (typeof ev.data !== "string") {
        store.dispatch({ type: "grid", grid: decodeGrid(ev.data, store.value.grid) });
        return;
      }
      const msg = JSON.parse(ev.data) as SnapshotMsg | DeltaMsg | WorldMsg | { type: "pong" };
      if (msg.type === "snapshot") {
        const m = msg as SnapshotMsg;
        store.dispatch({
          type: "snapshot",
          state: m.state,
          world: m.world.map as unknown as WorldMap,
          mapVersion: m.world.map_version,
        });
        ack(m.state.seq);
      } else if (msg.type === "delta") {
        const m = msg as DeltaMsg;
        store.dispatch({ type: "delta", changes: m.changes });
        ack(m.seq);
      } else if (msg.type === "world") {
        const m = msg as WorldMsg;
        store.dispatch({ type: "world", world: m.map as unknown as WorldMap, mapVersion: m.map_version });
      }
    };
  };
  open();
  return () => {
    closed = true;
    if (retry !== undefined) window.clearTimeout(retry);
    ws?.close();
  };
}
