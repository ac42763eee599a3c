// What a replay does not change while it plays (the events, a second recording's whole
// path) comes once from GET /api/replay, not with every state; asked for once per page and
// shared by the timeline and the map (again after a failure).
import type { Api } from "../../core/api";
import type { ReplayOut } from "../../generated/api";

let pending: Promise<ReplayOut> | null = null;

export function replaySummary(api: Api): Promise<ReplayOut> {
  if (pending === null) {
    pending = api.call<ReplayOut>("GET", "/api/replay");
    pending.catch(() => {
      pending = null;
    });
  }
  return pending;
}
