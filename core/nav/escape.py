"""Escape from traps (thesis fig 3.24 "retro"; the trigger is a design, see EscapeParams).

States: ``idle`` -> (trigger) -> ``reverse`` for ``reverse_steps`` steps -> ``follow``
(after a no-progress trigger only) -> ``idle``. The navigator asks :meth:`update` once per
step and obeys :attr:`reversing` and :attr:`locked_wall_side`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from core.nav.params import EscapeParams
from core.nav.sectors import SectorForces


@dataclass(frozen=True, slots=True)
class EscapeStatus:
    state: str
    trigger: str
    count: int
    steps_left: int
    wall_side: str


class EscapeMonitor:
    def __init__(self, params: EscapeParams) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        self.state = "idle"
        self.trigger = ""
        self.count = 0
        self.steps_left = 0
        self.wall_side = ""
        self.trigger_counts: dict[str, int] = {}
        self._positions: deque[tuple[float, float]] = deque(maxlen=max(2, self.params.stall_steps))
        self._best_distance_m = math.inf
        self._best_time_s = 0.0
        self._trap_distance_m = math.inf
        self._follow_until_s = 0.0
        self._wall_seen_s = 0.0
        self._cooldown_until_s = 0.0

    def suspend(self) -> None:
        """Someone else drives (teleop, stop): end any manoeuvre and forget the motion and
        progress history, keeping the counts. The next :meth:`update` starts afresh."""
        self.state = "idle"
        self.trigger = ""
        self.steps_left = 0
        self.wall_side = ""
        self._positions.clear()
        self._best_distance_m = math.inf
        self._trap_distance_m = math.inf

    @property
    def reversing(self) -> bool:
        return self.state == "reverse"

    @property
    def locked_wall_side(self) -> str:
        """``"left"`` / ``"right"`` while following a wall out of a trap, else ``""``."""
        return self.wall_side if self.state == "follow" else ""

    def status(self) -> EscapeStatus:
        return EscapeStatus(self.state, self.trigger, self.count, self.steps_left, self.wall_side)

    def update(
        self,
        time_s: float,
        x_m: float,
        y_m: float,
        goal_distance_m: float,
        forces: SectorForces,
        commanded_motion: bool,
        planning: bool = False,
        in_control: bool = True,
        vouched: bool = False,
    ) -> None:
        """Advance the state machine by one step.

        ``planning``: a planned detour is being followed, which may lead away from the goal
        for a while, so lack of progress is not a trap then. ``in_control`` False: someone
        else drives (:attr:`core.types.Observation.in_control`), so the monitor
        suspends (:meth:`suspend`) instead. ``vouched``: a planner vouches the way ahead is
        free (:attr:`core.types.Observation.plan_clear`), so heavy forces on every side
        are a door being passed, not a box: the boxed-in trigger waits.
        """
        p = self.params
        if not p.enabled:
            return
        if not in_control:
            self.suspend()
            return
        self._positions.append((x_m, y_m))
        if goal_distance_m < self._best_distance_m - p.progress_min_m or not math.isfinite(
            self._best_distance_m
        ):
            self._best_distance_m = goal_distance_m
            self._best_time_s = time_s

        if self.state == "reverse":
            self.steps_left -= 1
            if self.steps_left <= 0:
                if self.trigger == "no_progress":
                    self.state = "follow"
                    self._follow_until_s = time_s + p.follow_max_s
                    self._wall_seen_s = time_s
                else:
                    self._finish(time_s, goal_distance_m)
            return
        if self.state == "follow":
            side = (
                forces.west + forces.north_west
                if self.wall_side == "left"
                else forces.east + forces.north_east
            )
            if side >= p.lost_wall_force:
                self._wall_seen_s = time_s
            closer = goal_distance_m < self._trap_distance_m - p.follow_release_margin_m
            lost = time_s - self._wall_seen_s >= p.lost_wall_s
            if closer or lost or time_s >= self._follow_until_s:
                self._finish(time_s, goal_distance_m)
            return

        if time_s < self._cooldown_until_s:
            return
        trigger = ""
        if (
            not vouched
            and forces.north >= p.blocked_north_force
            and forces.west >= p.blocked_side_force
            and forces.east >= p.blocked_side_force
        ):
            trigger = "boxed_in"
        elif commanded_motion and len(self._positions) == self._positions.maxlen:
            x0, y0 = self._positions[0]
            if math.hypot(x_m - x0, y_m - y0) < p.stall_distance_m:
                trigger = "stalled"
        if planning:
            self._best_distance_m = min(self._best_distance_m, goal_distance_m)
            self._best_time_s = time_s
        elif not trigger and time_s - self._best_time_s >= p.progress_window_s:
            trigger = "no_progress"
        if trigger:
            self.state = "reverse"
            self.trigger = trigger
            self.count += 1
            self.trigger_counts[trigger] = self.trigger_counts.get(trigger, 0) + 1
            self.steps_left = p.reverse_steps
            self._trap_distance_m = min(self._best_distance_m, goal_distance_m)
            self.wall_side = (
                "left"
                if forces.west + forces.north_west >= (forces.east + forces.north_east)
                else "right"
            )

    def hand_over(self, time_s: float, goal_distance_m: float) -> None:
        """A planner takes over from wall following: the escape is over."""
        self._finish(time_s, goal_distance_m)

    def _finish(self, time_s: float, goal_distance_m: float) -> None:
        self.state = "idle"
        self.steps_left = 0
        self._cooldown_until_s = time_s + self.params.cooldown_s
        self._best_distance_m = goal_distance_m
        self._best_time_s = time_s
        self._positions.clear()
