"""Obstacle layers: what the sensors say is occupied, on the costmap's frame.

Every layer offers :class:`ObstacleLayer`: ``reset(frame)`` (a new frame, nothing seen),
``update(observation)`` (every range sensor the observation carries: sonar, and the laser
when there is one), ``occupied()`` (a boolean array on the frame) and
``clear_disc(x, y, r)`` (the recovery behaviour "clear the costmap near the robot").

:class:`HistogramLayer` is the thesis's certainty grid (:class:`core.nav.grid.CertaintyGrid`
updated by :class:`core.nav.sonar_grid.SonarGridUpdater`: one increment on the beam's axis
at the echo, clearing along the axis), read with a threshold and copied onto the frame: the
``histogram`` beam model, kept as an option. The default ``cone`` model (log-odds over the
whole cone) is :class:`core.plan.sonar_layer.SonarOccupancyLayer`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from core.nav.grid import CertaintyGrid, GridParams
from core.nav.sonar_grid import SonarGridUpdater, SonarRing
from core.plan.costmap import Frame
from core.robots import RobotSpec
from core.types import BoolArray, Observation

__all__ = ["HistogramLayer", "ObstacleLayer"]


class ObstacleLayer(Protocol):
    def reset_frame(self, frame: Frame) -> None: ...

    def update(self, observation: Observation) -> None: ...

    def occupied(self) -> BoolArray: ...

    def clear_disc(self, x_m: float, y_m: float, radius_m: float) -> None: ...

    def occupied_within(self, x_m: float, y_m: float, radius_m: float) -> bool: ...

    def occupied_box(self, r0: int, r1: int, c0: int, c1: int) -> BoolArray: ...

    def changed_bounds(self) -> tuple[int, int, int, int] | bool | None: ...


class HistogramLayer:
    """The thesis's histogram grid as an obstacle layer (see the module docstring).

    The certainty grid keeps its own world-anchored, recentring 401 x 401 window; each
    :meth:`occupied` copies the cells at or above ``certainty_min`` onto the frame.
    """

    def __init__(
        self,
        robot: RobotSpec,
        grid_params: GridParams | None = None,
        certainty_min: float = 2.0,
        median_window: int = 3,
    ) -> None:
        gp = grid_params or GridParams(clear_decrement=1.0)
        self.grid = CertaintyGrid(gp)
        self.updater = SonarGridUpdater(SonarRing(robot), self.grid, median_window)
        self.certainty_min = certainty_min
        self.frame = Frame((0.0, 0.0), (1, 1), gp.cell_m)

    def reset_frame(self, frame: Frame) -> None:
        if abs(frame.cell_m - self.grid.params.cell_m) > 1e-9:
            raise ValueError(
                f"the histogram layer has {self.grid.params.cell_m} m cells, the frame "
                f"{frame.cell_m} m: give the planner the grid's cell size"
            )
        self.frame = frame
        self.updater.reset()

    def update(self, observation: Observation) -> None:
        self.updater.update(observation)

    def occupied(self) -> BoolArray:
        out = np.zeros(self.frame.shape, dtype=np.bool_)
        g = self.grid
        w = self.frame.cell_m
        dr = round((g.origin_xy_m[1] - self.frame.origin_xy_m[1]) / w)
        dc = round((g.origin_xy_m[0] - self.frame.origin_xy_m[0]) / w)
        n = g.params.global_cells
        r0, c0 = max(dr, 0), max(dc, 0)
        r1, c1 = min(dr + n, self.frame.shape[0]), min(dc + n, self.frame.shape[1])
        if r0 < r1 and c0 < c1:
            out[r0:r1, c0:c1] = g.cells[r0 - dr : r1 - dr, c0 - dc : c1 - dc] >= self.certainty_min
        return out

    def changed_bounds(self) -> bool:
        """The grid recentres and decays on its own: always the whole frame."""
        return True

    def occupied_box(self, r0: int, r1: int, c0: int, c1: int) -> BoolArray:
        """The frame's cells [r0, r1) x [c0, c1) of :meth:`occupied`."""
        return self.occupied()[r0:r1, c0:c1]

    def _square(self, x_m: float, y_m: float, radius_m: float) -> tuple[int, int, int, int, int]:
        """The grid cells' square around a point: (r0, r1, c0, c1) clipped, and its half
        side k in cells; empty (r0 >= r1) off the grid."""
        g = self.grid
        n = g.params.global_cells
        r, c = g.cell_of(x_m, y_m)
        k = int(np.ceil(radius_m / g.params.cell_m))
        return max(r - k, 0), min(r + k + 1, n), max(c - k, 0), min(c + k + 1, n), k

    def occupied_within(self, x_m: float, y_m: float, radius_m: float) -> bool:
        r0, r1, c0, c1, _ = self._square(x_m, y_m, radius_m)
        if r0 >= r1 or c0 >= c1:
            return False
        return bool((self.grid.cells[r0:r1, c0:c1] >= self.certainty_min).any())

    def clear_disc(self, x_m: float, y_m: float, radius_m: float) -> None:
        r0, r1, c0, c1, k = self._square(x_m, y_m, radius_m)
        if r0 >= r1 or c0 >= c1:
            return
        r, c = self.grid.cell_of(x_m, y_m)
        yy, xx = np.mgrid[r0:r1, c0:c1]
        disc = (yy - r) ** 2 + (xx - c) ** 2 <= k * k
        self.grid.cells[r0:r1, c0:c1][disc] = 0.0
