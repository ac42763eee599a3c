"""VFF: the virtual force field (Borenstein & Koren 1989), on the certainty grid.

Per step: the sonar scan updates the same certainty grid as BBFH
(:mod:`core.nav.sonar_grid`). Every active-window cell pushes the robot away with
``F_cr * C / d**2`` along the unit vector from the cell to the robot (``d`` in metres from
the robot's cell, floored at ``min_distance_m``); the goal pulls with a constant
``F_ct`` along the unit vector to it. Forces are world-frame vectors (x east, y north).
The robot steers along the resultant R = F_t + F_r: steering angle
``steering_gain * (angle(R) - heading)`` (wrapped, clamped to ``max_steering_deg``). Speed is
reduced by the repulsion opposing the direction of travel:
``1 - max(0, -F_r . heading) / speed_force_scale``, floored at ``min_speed_factor``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.maps.model import Map
from core.nav.base import NavigatorShell
from core.nav.drive_command import steering_command
from core.nav.grid import CertaintyGrid, GridParams
from core.nav.param_files import load_param_file
from core.nav.sonar_grid import SonarGridUpdater, SonarRing
from core.robots import RobotSpec
from core.types import Command, FloatArray, Observation, wrap_angle

__all__ = ["RepulsionField", "VFFNavigator", "VFFParams", "load_vff_params"]


@dataclass(frozen=True, slots=True)
class VFFParams:
    grid: GridParams = field(default_factory=GridParams)
    repulsive_constant: float = 0.1
    attractive_constant: float = 8.0
    min_distance_m: float = 0.2
    steering_gain: float = 1.0
    speed_force_scale: float = 4.0
    min_speed_factor: float = 0.15
    max_steering_deg: float = 30.0
    skid_turn_gain: float = 1.5
    goal_tolerance_m: float = 0.3
    range_median_window: int = 3
    comment: str = ""


def load_vff_params(path: str | Path | None = None) -> VFFParams:
    return load_param_file(VFFParams, "vff.json", "nfnav-vff", path)


class RepulsionField:
    """Per active-window cell, the repulsion of unit certainty: F_cr (robot - cell) / d**3."""

    def __init__(self, active_cells: int, cell_m: float, constant: float, min_distance_m: float):
        h = active_cells // 2
        offsets = (np.arange(active_cells, dtype=np.float64) - h) * cell_m
        dy, dx = np.meshgrid(offsets, offsets, indexing="ij")  # rows along world y
        d = np.maximum(np.hypot(dx, dy), min_distance_m)
        self._gx = (-constant * dx / d**3).ravel()
        self._gy = (-constant * dy / d**3).ravel()

    def force(self, window: FloatArray) -> tuple[float, float]:
        """Total repulsive force (world x, y) of an active window (rows along world y)."""
        flat = window.ravel()
        return float(flat @ self._gx), float(flat @ self._gy)


class VFFNavigator(NavigatorShell):
    """VFF behind the :class:`~core.nav.base.Navigator` interface."""

    name = "vff"

    def __init__(
        self, robot: RobotSpec, params: VFFParams | None = None, params_path: Path | None = None
    ) -> None:
        self.robot = robot
        self.params = params or load_vff_params(params_path)
        p = self.params
        self.grid = CertaintyGrid(p.grid)
        self.updater = SonarGridUpdater(SonarRing(robot), self.grid, p.range_median_window)
        self.field = RepulsionField(
            p.grid.active_cells, p.grid.cell_m, p.repulsive_constant, p.min_distance_m
        )
        self.reset()

    def reset(self, world_map: Map | None = None) -> None:
        self.updater.reset()
        self._goal_reached = False
        self._repulsive = (0.0, 0.0)
        self._attractive = (0.0, 0.0)
        self._steering_deg = 0.0
        self._speed_factor = 0.0
        self._goal_distance_m = math.inf
        self._last_error = ""

    def explain(self) -> dict[str, object]:
        rx = self._repulsive[0] + self._attractive[0]
        ry = self._repulsive[1] + self._attractive[1]
        return {
            "controller": self.name,
            "forces": {
                "repulsive": list(self._repulsive),
                "attractive": list(self._attractive),
                "resultant": [rx, ry],
                "resultant_direction_deg": math.degrees(math.atan2(ry, rx)),
            },
            "steering_deg": self._steering_deg,
            "speed_factor": self._speed_factor,
            "goal_distance_m": _finite_or_none(self._goal_distance_m),
            "goal_reached": self._goal_reached,
            "grid_hits": self.updater.hits,
            "error": self._last_error,
        }

    def _step(self, obs: Observation) -> Command:
        pose = obs.pose
        p = self.params
        self.updater.update(obs)
        self._repulsive = self.field.force(self.grid.active_window_view(pose.x_m, pose.y_m))
        if obs.goal_xy_m is None:
            return Command.stop()
        gx, gy = obs.goal_xy_m
        dist = math.hypot(gx - pose.x_m, gy - pose.y_m)
        self._goal_distance_m = dist
        if dist <= p.goal_tolerance_m:
            self._goal_reached = True
        if self._goal_reached:
            self._speed_factor = 0.0
            return Command.stop()
        k = p.attractive_constant / dist
        self._attractive = (k * (gx - pose.x_m), k * (gy - pose.y_m))
        rx = self._repulsive[0] + self._attractive[0]
        ry = self._repulsive[1] + self._attractive[1]
        steering = p.steering_gain * math.degrees(wrap_angle(math.atan2(ry, rx) - pose.heading_rad))
        limit = p.max_steering_deg
        self._steering_deg = max(-limit, min(limit, steering))
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        opposing = max(0.0, -(self._repulsive[0] * c + self._repulsive[1] * s))
        self._speed_factor = max(p.min_speed_factor, 1.0 - opposing / p.speed_force_scale)
        return steering_command(
            self.robot, self._steering_deg, self._speed_factor, p.skid_turn_gain
        )


def _finite_or_none(value: float) -> float | None:
    """Strict JSON has no infinity: an unknown distance is null."""
    return value if math.isfinite(value) else None
