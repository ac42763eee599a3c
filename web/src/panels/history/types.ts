// The run records the server keeps (the state's `last_run`, GET /api/runs), as generated
// from its schema.
import type { RunList, RunRecord, StateOut } from "../../generated/api";

export type { RunList, RunRecord };

// The state's last finished run (null before the first and in a replay); undefined before
// the first state.
export function lastRunOf(st: StateOut | null): RunRecord | null | undefined {
  return st === null ? undefined : st.last_run;
}
