"""VFH: the vector field histogram (Borenstein & Koren 1991), on the certainty grid.

Per step: the sonar scan updates the same certainty grid as BBFH
(:mod:`core.nav.sonar_grid`); every active-window cell then adds its magnitude
``m = C**2 * (a - b d)`` (``d`` in metres from the robot's cell, ``b = a / d_max`` so that
the window's far corner adds nothing) to the polar-histogram sector holding its bearing.
Sectors are ``sector_deg`` wide in the world frame: sector ``k`` covers bearings
[k alpha, (k + 1) alpha) counter-clockwise from world +x. The histogram is smoothed with
the paper's triangular window of half width ``smoothing_l``; runs of sectors below
``threshold`` are the valleys (candidate openings).

Steering: the valley nearest the goal's sector is chosen. A narrow valley (at most
``s_max_sectors`` wide) is crossed through its middle; in a wide one the robot keeps
``s_max / 2`` sectors from the border nearest the goal, or heads straight for the goal when
it lies deeper inside (the paper's k_n, k_f = k_n +- s_max rule, without turning away from
a goal that is already clear). Speed: ``1 - min(h_c, h_m) / h_m`` where ``h_c`` is the
smoothed density in the direction of travel, floored at ``min_speed_factor``. With no
valley at all the robot turns toward the least dense sector (on the spot for skid-steer).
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

__all__ = [
    "PolarGeometry",
    "VFHNavigator",
    "VFHParams",
    "Valley",
    "choose_direction",
    "find_valleys",
    "finite_or_none",
    "load_vfh_params",
    "smooth_histogram",
]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class VFHParams:
    grid: GridParams = field(default_factory=GridParams)
    sector_deg: float = 5.0
    smoothing_l: int = 5
    threshold: float = 49.0
    s_max_sectors: int = 16
    h_m: float = 49.0
    magnitude_a: float = 10.0
    min_speed_factor: float = 0.15
    max_steering_deg: float = 30.0
    skid_turn_gain: float = 1.5
    goal_tolerance_m: float = 0.3
    range_median_window: int = 3
    comment: str = ""

    def __post_init__(self) -> None:
        n = 360.0 / self.sector_deg
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"sector_deg must divide 360, got {self.sector_deg}")
        if self.smoothing_l < 1 or self.s_max_sectors < 1 or self.h_m <= 0.0:
            raise ValueError("smoothing_l, s_max_sectors and h_m must be positive")


def load_vfh_params(path: str | Path | None = None) -> VFHParams:
    return load_param_file(VFHParams, "vfh.json", "nfnav-vfh", path)


@dataclass(frozen=True, slots=True)
class Valley:
    """Sectors ``start`` .. ``end`` (inclusive, counter-clockwise, may wrap past 0)."""

    start: int
    end: int
    sectors: int

    def as_dict(self) -> dict[str, int]:
        return {"start": self.start, "end": self.end, "sectors": self.sectors}


class PolarGeometry:
    """Per active-window cell: distance from the robot's cell (m) and bearing (rad, world)."""

    def __init__(self, active_cells: int, cell_m: float, sector_deg: float) -> None:
        h = active_cells // 2
        offsets = (np.arange(active_cells, dtype=np.float64) - h) * cell_m
        dy, dx = np.meshgrid(offsets, offsets, indexing="ij")  # rows along world y
        self.dx_m = dx.ravel()
        self.dy_m = dy.ravel()
        self.distance_m = np.hypot(self.dx_m, self.dy_m)
        self.bearing_rad = np.mod(np.arctan2(self.dy_m, self.dx_m), TWO_PI)
        self.max_distance_m = float(self.distance_m.max())
        self.sectors = round(360.0 / sector_deg)
        self.sector_rad = TWO_PI / self.sectors
        self.sector_of_cell = np.minimum(
            (self.bearing_rad / self.sector_rad).astype(np.intp), self.sectors - 1
        )

    def sector_of(self, angle_rad: float) -> int:
        return math.floor((angle_rad % TWO_PI) / self.sector_rad) % self.sectors


def vfh_primary_histogram(
    window: FloatArray, geometry: PolarGeometry, magnitude_a: float
) -> FloatArray:
    """h_k = sum over the window's cells in sector k of C**2 (a - b d), b = a / d_max."""
    flat = window.ravel()
    nz = np.flatnonzero(flat)
    b = magnitude_a / geometry.max_distance_m
    m = flat[nz] ** 2 * (magnitude_a - b * geometry.distance_m[nz])
    h: FloatArray = np.bincount(
        geometry.sector_of_cell[nz], weights=m, minlength=geometry.sectors
    ).astype(np.float64)
    return h


def smooth_histogram(h: FloatArray, l: int) -> FloatArray:  # noqa: E741 (the paper's l)
    """h'_k = (sum over |i| < l of (l - |i|) h_{k+i}) / (2 l + 1), circular (paper eq. 5)."""
    if l == 1:
        result: FloatArray = h / 3.0
        return result
    # The triangular kernel is symmetric, so convolution is the paper's weighted sum;
    # padding by l - 1 sectors each side makes it circular.
    kernel = (l - np.abs(np.arange(-(l - 1), l))).astype(np.float64)
    padded = np.concatenate((h[-(l - 1) :], h, h[: l - 1]))
    result = np.convolve(padded, kernel, mode="valid") / (2 * l + 1)
    return result


def find_valleys(free: np.ndarray) -> list[Valley]:
    """Maximal circular runs of free sectors; all free is one valley starting at 0."""
    n = int(free.size)
    if n == 0 or not free.any():
        return []
    if free.all():
        return [Valley(0, n - 1, n)]
    first_blocked = int(np.argmin(free))
    valleys: list[Valley] = []
    k = 0
    while k < n:
        s = (first_blocked + k) % n
        if free[s]:
            length = 0
            while k < n and free[(first_blocked + k) % n]:
                length += 1
                k += 1
            valleys.append(Valley(s, (s + length - 1) % n, length))
        else:
            k += 1
    return valleys


def _circular_gap(a: float, b: float, n: int) -> float:
    d = abs(a - b) % n
    return min(d, n - d)


def _valley_gap(v: Valley, target: float, n: int) -> float:
    """Sectors from a (continuous) target sector coordinate to a valley; 0 inside."""
    rel = (target - v.start) % n
    if rel < v.sectors:
        return 0.0
    return min(rel - v.sectors, n - rel)


def choose_direction(
    valleys: list[Valley], target_sector: float, s_max: int, n: int
) -> tuple[float, Valley] | None:
    """Steering direction in sector units (continuous, [0, n)) and the valley it lies in.

    ``target_sector`` is the goal bearing / alpha. See the module docstring for the rule.
    """
    if not valleys:
        return None
    valley = min(valleys, key=lambda v: (_valley_gap(v, target_sector, n), -v.sectors))
    if valley.sectors == n:  # nothing anywhere: straight for the goal
        return target_sector % n, valley
    lo, hi = float(valley.start), float(valley.start + valley.sectors)  # edges, sector units
    if valley.sectors <= s_max:
        return ((lo + hi) / 2.0) % n, valley
    lo, hi = lo + s_max / 2.0, hi - s_max / 2.0
    rel = (target_sector - valley.start) % n + valley.start  # target unwrapped past start
    if lo <= rel <= hi:
        return rel % n, valley
    # Outside the usable band: the band end nearer the goal (circularly).
    pick = lo if _circular_gap(rel, lo, n) <= _circular_gap(rel, hi, n) else hi
    return pick % n, valley


class VFHNavigator(NavigatorShell):
    """VFH behind the :class:`~core.nav.base.Navigator` interface."""

    name = "vfh"

    def __init__(
        self, robot: RobotSpec, params: VFHParams | None = None, params_path: Path | None = None
    ) -> None:
        self.robot = robot
        self.params = params or load_vfh_params(params_path)
        p = self.params
        self.grid = CertaintyGrid(p.grid)
        self.updater = SonarGridUpdater(SonarRing(robot), self.grid, p.range_median_window)
        self.geometry = PolarGeometry(p.grid.active_cells, p.grid.cell_m, p.sector_deg)
        self.reset()

    def reset(self, world_map: Map | None = None) -> None:
        self.updater.reset()
        self._goal_reached = False
        n = self.geometry.sectors
        self._primary: FloatArray = np.zeros(n)
        self._smoothed: FloatArray = np.zeros(n)
        self._valleys: list[Valley] = []
        self._valley: Valley | None = None
        self._direction_rad: float | None = None
        self._target_sector = 0.0
        self._steering_deg = 0.0
        self._speed_factor = 0.0
        self._goal_distance_m = math.inf
        self._last_error = ""

    def explain(self) -> dict[str, object]:
        p = self.params
        return {
            "controller": self.name,
            "sector_deg": p.sector_deg,
            "threshold": p.threshold,
            "polar_histogram": [round(float(v), 2) for v in self._primary],
            "smoothed_histogram": [round(float(v), 2) for v in self._smoothed],
            "valleys": [v.as_dict() for v in self._valleys],
            "chosen_valley": self._valley.as_dict() if self._valley else None,
            "target_sector": round(self._target_sector, 3),
            "direction_deg": (
                None if self._direction_rad is None else math.degrees(self._direction_rad)
            ),
            "steering_deg": self._steering_deg,
            "speed_factor": self._speed_factor,
            "goal_distance_m": finite_or_none(self._goal_distance_m),
            "goal_reached": self._goal_reached,
            "grid_hits": self.updater.hits,
            "error": self._last_error,
        }

    def _step(self, obs: Observation) -> Command:
        pose = obs.pose
        p = self.params
        self.updater.update(obs)
        window = self.grid.active_window_view(pose.x_m, pose.y_m)
        self._primary = vfh_primary_histogram(window, self.geometry, p.magnitude_a)
        self._smoothed = smooth_histogram(self._primary, p.smoothing_l)
        if obs.goal_xy_m is None:
            return Command.stop()
        gx, gy = obs.goal_xy_m
        self._goal_distance_m = math.hypot(gx - pose.x_m, gy - pose.y_m)
        if self._goal_distance_m <= p.goal_tolerance_m:
            self._goal_reached = True
        if self._goal_reached:
            self._speed_factor = 0.0
            return Command.stop()
        n = self.geometry.sectors
        sector_rad = self.geometry.sector_rad
        self._target_sector = (math.atan2(gy - pose.y_m, gx - pose.x_m) % TWO_PI) / sector_rad
        self._valleys = find_valleys(self._smoothed < p.threshold)
        chosen = choose_direction(self._valleys, self._target_sector, p.s_max_sectors, n)
        heading_density = float(self._smoothed[self.geometry.sector_of(pose.heading_rad)])
        if chosen is None:
            # Blocked all round: face the least dense sector, crawling (skid: on the spot).
            self._valley = None
            direction = (int(np.argmin(self._smoothed)) + 0.5) * sector_rad
            speed = 0.0 if self.robot.drive == "skid" else p.min_speed_factor
        else:
            sector, self._valley = chosen
            direction = sector * sector_rad
            speed = max(p.min_speed_factor, 1.0 - min(heading_density, p.h_m) / p.h_m)
        self._direction_rad = direction
        return self._finish(math.degrees(wrap_angle(direction - pose.heading_rad)), speed)

    def _finish(self, steering_deg: float, speed_factor: float) -> Command:
        limit = self.params.max_steering_deg
        self._steering_deg = max(-limit, min(limit, steering_deg))
        self._speed_factor = speed_factor
        return steering_command(
            self.robot, self._steering_deg, speed_factor, self.params.skid_turn_gain
        )


def finite_or_none(value: float) -> float | None:
    """Strict JSON has no infinity: an unknown distance is null."""
    return value if math.isfinite(value) else None
