"""Events a recording marks on its own: escapes, replans, recoveries, collisions, the goal.

:class:`EventDetector` compares each frame with the one before (the counters in
``explain()``, the collision count, who drives) and names what changed; the recorder writes
those as events beside the ones its caller reports (teleop, mode changes, map edits, stops).
Each becomes a timeline marker in a replay. The first frame only sets the baseline.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from core.record.frame import RecordFrame

__all__ = ["DetectedEvent", "EventDetector"]


@dataclass(frozen=True, slots=True)
class DetectedEvent:
    """``kind`` (escape, replan, recovery, plan_status, collision, goal, override), words
    for a person in ``detail``, and ``who`` caused it; ``warning`` events (collisions) show
    as warnings in Foxglove's log panel."""

    kind: str
    detail: str
    who: str | None
    warning: bool = False


def _section(explain: Mapping[str, object] | None, key: str) -> Mapping[str, object]:
    value = explain.get(key) if explain is not None else None
    return value if isinstance(value, Mapping) else {}


def _count(section: Mapping[str, object], key: str) -> int:
    value = section.get(key, 0)
    return int(value) if isinstance(value, int | float) else 0


@dataclass(slots=True)
class _Seen:
    escapes: int
    replans: int
    recoveries: int
    plan_status: str
    collisions: int
    goal_reached: bool
    overridden: bool


class EventDetector:
    """See the module docstring; one per recording."""

    def __init__(self) -> None:
        self._seen: _Seen | None = None

    def update(self, frame: RecordFrame) -> list[DetectedEvent]:
        escape = _section(frame.explain, "escape")
        plan = _section(frame.explain, "plan")
        now = _Seen(
            escapes=_count(escape, "count"),
            replans=_count(plan, "replans"),
            recoveries=_count(plan, "recoveries"),
            plan_status=str(plan.get("status", "")),
            collisions=frame.collisions or 0,
            goal_reached=frame.goal_reached,
            overridden=frame.command != frame.nav_command and not frame.goal_reached,
        )
        before, self._seen = self._seen, now
        if before is None:
            return []
        out: list[DetectedEvent] = []
        if now.escapes > before.escapes:
            out.append(DetectedEvent("escape", f"trigger {escape.get('trigger', '')}", "navigator"))
        if now.replans > before.replans:
            why = str(plan.get("last_replan_why", ""))
            out.append(DetectedEvent("replan", why, "planner"))
        if now.recoveries > before.recoveries:
            out.append(DetectedEvent("recovery", f"recovery {now.recoveries}", "planner"))
        if now.plan_status != before.plan_status and before.plan_status:
            reason = str(plan.get("reason", ""))
            detail = f"{before.plan_status} -> {now.plan_status}" + (
                f": {reason}" if reason else ""
            )
            out.append(DetectedEvent("plan_status", detail, "planner"))
        if now.collisions > before.collisions:
            out.append(DetectedEvent("collision", f"contact {now.collisions}", "simulator", True))
        if now.goal_reached and not before.goal_reached:
            out.append(DetectedEvent("goal", "reached", "navigator"))
        if now.overridden != before.overridden:
            out.append(DetectedEvent("override", "started" if now.overridden else "ended", None))
        return out
