"""Planning on the certainty grid when reactive navigation is trapped (thesis 3.3.1).

The thesis suggests using the grid BBFH builds for a global planner when the robot is
trapped; this is it. Cells with a count of at least ``occupied_min`` are obstacles, grown by
``inflate_m`` so the robot can be planned as a point; cells never seen are free (an
optimistic plan that is revised as the robot sees more). The grid is pooled to
``cell_m`` cells (max over each block) before A* (core/nav/astar.py), so a plan costs tens
of milliseconds, and it runs only on a trap and every ``replan_s`` while following.

While a plan is followed the navigator steers for a waypoint ``waypoint_ahead_m`` along the
path instead of the goal, with its behaviours (obstacle avoidance included) unchanged. The
plan is dropped when the rest of the path is nearly the straight line to the goal (the way
is open as far as the robot knows), after ``max_follow_s``, or when no path exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from core.nav.astar import OccupancyGrid, astar
from core.nav.grid import CertaintyGrid


@dataclass(frozen=True, slots=True)
class PlannerParams:
    enabled: bool = True
    cell_m: float = 0.2
    occupied_min: float = 1.0
    inflate_m: float = 0.35
    waypoint_ahead_m: float = 1.2
    replan_s: float = 3.0
    max_follow_s: float = 120.0
    straight_ratio: float = 1.15


class GridPlanner:
    def __init__(self, params: PlannerParams) -> None:
        self.params = params
        self.path_m: list[tuple[float, float]] = []
        self.plans = 0
        self.failures = 0
        self._planned_at_s = -math.inf
        self._started_s = 0.0

    @property
    def active(self) -> bool:
        return bool(self.path_m)

    def may_start(self, time_s: float) -> bool:
        """Whether a new plan may be tried now (at most one attempt per ``replan_s``)."""
        return time_s - self._planned_at_s >= self.params.replan_s

    def reset(self) -> None:
        self.path_m = []
        self.plans = 0
        self.failures = 0
        self._planned_at_s = -math.inf

    def start(
        self,
        grid: CertaintyGrid,
        time_s: float,
        xy_m: tuple[float, float],
        goal: tuple[float, float],
    ) -> bool:
        """Plan from ``xy_m`` to ``goal``; returns whether a path was found."""
        self._started_s = time_s
        return self._plan(grid, time_s, xy_m, goal)

    def stop(self) -> None:
        self.path_m = []

    def waypoint(
        self,
        grid: CertaintyGrid,
        time_s: float,
        xy_m: tuple[float, float],
        goal: tuple[float, float],
    ) -> tuple[float, float] | None:
        """The point to steer for now, or ``None`` when the plan is over."""
        p = self.params
        if not self.path_m:
            return None
        if time_s - self._started_s >= p.max_follow_s:
            self.stop()
            return None
        if time_s - self._planned_at_s >= p.replan_s and not self._plan(grid, time_s, xy_m, goal):
            return None
        pts = np.asarray(self.path_m)
        d = np.hypot(pts[:, 0] - xy_m[0], pts[:, 1] - xy_m[1])
        nearest = int(np.argmin(d))
        rest = pts[nearest:]
        seg = np.hypot(np.diff(rest[:, 0]), np.diff(rest[:, 1]))
        remaining = float(seg.sum()) + float(d[nearest])
        straight = math.dist(xy_m, goal)
        if remaining <= p.straight_ratio * straight + p.cell_m:
            self.stop()
            return None
        along = np.concatenate([[0.0], np.cumsum(seg)])
        k = int(np.searchsorted(along, p.waypoint_ahead_m))
        wx, wy = rest[min(k, len(rest) - 1)]
        return (float(wx), float(wy))

    def _plan(
        self,
        grid: CertaintyGrid,
        time_s: float,
        xy_m: tuple[float, float],
        goal: tuple[float, float],
    ) -> bool:
        self._planned_at_s = time_s
        self.plans += 1
        occ = self._occupancy(grid)
        start = occ.cell_of(*xy_m)
        target = _clamp_cell(occ, occ.cell_of(*goal))
        # The robot's own cell and the goal's may be marked by noise: free them.
        for cell in (start, target):
            if occ.inside(cell):
                occ.occupied[
                    max(cell[0] - 1, 0) : cell[0] + 2, max(cell[1] - 1, 0) : cell[1] + 2
                ] = False
        found = astar(occ, start, target)
        if found is None:
            self.failures += 1
            self.path_m = []
            return False
        cells, _ = found
        self.path_m = [occ.cell_centre(r, c) for r, c in cells]
        return True

    def _occupancy(self, grid: CertaintyGrid) -> OccupancyGrid:
        p = self.params
        k = max(1, round(p.cell_m / grid.params.cell_m))
        cells = grid.cells >= p.occupied_min
        n = (cells.shape[0] // k) * k
        pooled = cells[:n, :n].reshape(n // k, k, n // k, k).any(axis=(1, 3))
        radius = max(1, math.ceil(p.inflate_m / (k * grid.params.cell_m)))
        yy, xx = np.mgrid[-radius : radius + 1, -radius : radius + 1]
        disk = (xx * xx + yy * yy) <= radius * radius
        grown = ndimage.binary_dilation(pooled, structure=disk)
        return OccupancyGrid(
            np.asarray(grown, dtype=np.bool_), grid.origin_xy_m, k * grid.params.cell_m
        )


def _clamp_cell(occ: OccupancyGrid, cell: tuple[int, int]) -> tuple[int, int]:
    rows, cols = occ.shape
    return (min(max(cell[0], 0), rows - 1), min(max(cell[1], 0), cols - 1))
