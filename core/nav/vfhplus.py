"""VFH+: the enhanced vector field histogram (Ulrich & Borenstein 1998), on the certainty grid.

Per step, after the sonar scan has updated the same certainty grid as BBFH:

1. Primary polar histogram: every active-window cell adds ``m = C**2 (a - b d**2)``
   (``d`` in metres from the robot's cell, ``a - b d_max**2 = 1``) to every sector within
   its enlargement angle ``gamma = asin(r / d)`` of its bearing, ``r`` = robot radius +
   ``safety_distance_m``: obstacles are grown by the robot's size, so the robot is a point.
2. Binary histogram with hysteresis: a sector is blocked above ``tau_high``, free below
   ``tau_low``, and keeps its previous state in between (no flicker near a threshold).
3. Masked histogram (car-like robots): the robot cannot turn tighter than its minimum
   turning radius ``R = wheelbase / tan(max steering)``. An occupied cell (certainty at
   least ``mask_certainty_min``) within ``R + r`` of the left (right) turning centre at
   (0, +-R) in the robot frame blocks every direction left (right) of its bearing. Skid-steer
   robots turn on the spot: no mask.
4. Openings (runs of free sectors in the masked histogram) give candidate directions: the
   middle of a narrow one (at most ``s_max_sectors``), and in a wide one the directions
   ``s_max / 2`` sectors inside each border plus the goal direction when it lies between.
5. The candidate with the least cost ``mu1 D(c, goal) + mu2 D(c, heading) + mu3 D(c,
   previous choice)`` wins (D = circular distance in sectors).

Sector ``k`` covers world bearings [k alpha, (k + 1) alpha) counter-clockwise from +x.
Speed: ``1 - min(h_c, h_m) / h_m`` with ``h_c`` the primary histogram in the direction of
travel, floored at ``min_speed_factor``; with every sector masked the robot turns toward the
least dense sector (on the spot for skid-steer, crawling for the car).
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
from core.nav.vfh import TWO_PI, PolarGeometry, Valley, find_valleys, finite_or_none
from core.robots import RobotSpec
from core.types import BoolArray, Command, FloatArray, Observation, wrap_angle

__all__ = [
    "EnlargedPolarHistogram",
    "VFHPlusNavigator",
    "VFHPlusParams",
    "binary_histogram",
    "candidate_directions",
    "load_vfhplus_params",
    "masked_histogram",
]


@dataclass(frozen=True, slots=True)
class VFHPlusParams:
    grid: GridParams = field(default_factory=GridParams)
    sector_deg: float = 5.0
    magnitude_a: float = 5.0
    safety_distance_m: float = 0.1
    tau_low: float = 60.0
    tau_high: float = 120.0
    mask_certainty_min: float = 2.0
    s_max_sectors: int = 16
    mu1: float = 5.0
    mu2: float = 2.0
    mu3: float = 2.0
    h_m: float = 200.0
    min_speed_factor: float = 0.15
    max_steering_deg: float = 30.0
    skid_turn_gain: float = 1.5
    goal_tolerance_m: float = 0.3
    range_median_window: int = 3
    comment: str = ""

    def __post_init__(self) -> None:
        if not 0.0 <= self.tau_low <= self.tau_high:
            raise ValueError(f"need 0 <= tau_low <= tau_high, got {self.tau_low}, {self.tau_high}")


def load_vfhplus_params(path: str | Path | None = None) -> VFHPlusParams:
    return load_param_file(VFHPlusParams, "vfhplus.json", "nfnav-vfhplus", path)


class EnlargedPolarHistogram:
    """Step 1: which sectors each window cell covers once enlarged, and its weight."""

    def __init__(self, geometry: PolarGeometry, enlarge_radius_m: float, magnitude_a: float):
        self.geometry = geometry
        d = geometry.distance_m
        b = (magnitude_a - 1.0) / geometry.max_distance_m**2
        self.weight = magnitude_a - b * d**2
        ratio = np.ones_like(d)
        np.divide(enlarge_radius_m, d, out=ratio, where=d > enlarge_radius_m)
        gamma = np.arcsin(ratio)
        n = geometry.sectors
        centres = (np.arange(n) + 0.5) * geometry.sector_rad
        # cover[cell, k]: sector k's centre within gamma of the cell's bearing (wrapped).
        gap = np.abs(np.mod(centres[None, :] - geometry.bearing_rad[:, None] + math.pi, TWO_PI))
        gap = np.abs(gap - math.pi)
        cover = gap <= gamma[:, None]
        cover[np.arange(d.size), geometry.sector_of_cell] = True  # its own sector always
        self.cover = cover.astype(np.float64)

    def __call__(self, window: FloatArray) -> FloatArray:
        flat = window.ravel()
        nz = np.flatnonzero(flat)
        m = flat[nz] ** 2 * self.weight[nz]
        h: FloatArray = m @ self.cover[nz]
        return h


def binary_histogram(
    primary: FloatArray, previous: BoolArray, tau_low: float, tau_high: float
) -> BoolArray:
    """Step 2: blocked (True) above tau_high, free below tau_low, else as before."""
    blocked: BoolArray = np.where(
        primary > tau_high, True, np.where(primary < tau_low, False, previous)
    )
    return blocked


def masked_histogram(
    blocked: BoolArray,
    window: FloatArray,
    geometry: PolarGeometry,
    heading_rad: float,
    turn_radius_m: float,
    enlarge_radius_m: float,
    certainty_min: float,
) -> tuple[BoolArray, float, float]:
    """Step 3: (masked blocked sectors, left limit, right limit) — limits relative to heading.

    ``turn_radius_m <= 0`` means the robot turns on the spot: nothing is masked and the
    limits are +-pi.
    """
    left, right = math.pi, -math.pi
    n = geometry.sectors
    if turn_radius_m > 0.0:
        flat = window.ravel()
        occ = np.flatnonzero(flat >= certainty_min)
        if occ.size:
            c, s = math.cos(heading_rad), math.sin(heading_rad)
            # Cells in the robot frame (x forward, y left).
            fx = c * geometry.dx_m[occ] + s * geometry.dy_m[occ]
            fy = -s * geometry.dx_m[occ] + c * geometry.dy_m[occ]
            rel = np.arctan2(fy, fx)
            reach2 = (turn_radius_m + enlarge_radius_m) ** 2
            hits_left = (fx**2 + (fy - turn_radius_m) ** 2 < reach2) & (rel >= 0.0)
            hits_right = (fx**2 + (fy + turn_radius_m) ** 2 < reach2) & (rel < 0.0)
            if hits_left.any():
                left = float(rel[hits_left].min())
            if hits_right.any():
                right = float(rel[hits_right].max())
    centres = (np.arange(n) + 0.5) * geometry.sector_rad
    rel_c = np.mod(centres - heading_rad + math.pi, TWO_PI) - math.pi
    outside = (rel_c > left) | (rel_c < right)
    return blocked | outside, left, right


def candidate_directions(
    openings: list[Valley], target_sector: float, s_max: int, n: int
) -> list[float]:
    """Step 4: candidate directions in sector units ([0, n), continuous)."""
    out: list[float] = []
    for v in openings:
        if v.sectors == n:
            out.append(target_sector % n)
            continue
        lo, hi = float(v.start), float(v.start + v.sectors)
        if v.sectors <= s_max:
            out.append(((lo + hi) / 2.0) % n)
            continue
        right, left = lo + s_max / 2.0, hi - s_max / 2.0
        out += [right % n, left % n]
        rel = (target_sector - v.start) % n + v.start
        if right <= rel <= left:
            out.append(rel % n)
    return out


def _gap(a: float, b: float, n: int) -> float:
    d = abs(a - b) % n
    return min(d, n - d)


class VFHPlusNavigator(NavigatorShell):
    """VFH+ behind the :class:`~core.nav.base.Navigator` interface."""

    name = "vfhplus"

    def __init__(
        self, robot: RobotSpec, params: VFHPlusParams | None = None, params_path: Path | None = None
    ) -> None:
        self.robot = robot
        self.params = params or load_vfhplus_params(params_path)
        p = self.params
        self.grid = CertaintyGrid(p.grid)
        self.updater = SonarGridUpdater(SonarRing(robot), self.grid, p.range_median_window)
        self.geometry = PolarGeometry(p.grid.active_cells, p.grid.cell_m, p.sector_deg)
        self.enlarge_radius_m = robot.radius_m + p.safety_distance_m
        self.histogram = EnlargedPolarHistogram(self.geometry, self.enlarge_radius_m, p.magnitude_a)
        if robot.drive == "ackermann" and robot.max_steering_rad > 0.0:
            self.turn_radius_m = robot.wheelbase_m / math.tan(robot.max_steering_rad)
        else:
            self.turn_radius_m = 0.0
        self.reset()

    def reset(self, world_map: Map | None = None) -> None:
        self.updater.reset()
        self._goal_reached = False
        n = self.geometry.sectors
        self._primary: FloatArray = np.zeros(n)
        self._binary: BoolArray = np.zeros(n, dtype=bool)
        self._masked: BoolArray = np.zeros(n, dtype=bool)
        self._limits = (math.pi, -math.pi)
        self._openings: list[Valley] = []
        self._candidates: list[float] = []
        self._costs: list[float] = []
        self._previous: float | None = None
        self._target_sector = 0.0
        self._steering_deg = 0.0
        self._speed_factor = 0.0
        self._goal_distance_m = math.inf
        self._last_error = ""

    def explain(self) -> dict[str, object]:
        p = self.params
        a = self.geometry.sector_rad
        return {
            "controller": self.name,
            "sector_deg": p.sector_deg,
            "thresholds": [p.tau_low, p.tau_high],
            "polar_histogram": [round(float(v), 2) for v in self._primary],
            "binary_histogram": [int(b) for b in self._binary],
            "masked_histogram": [int(b) for b in self._masked],
            "turn_limits_deg": [math.degrees(self._limits[0]), math.degrees(self._limits[1])],
            "openings": [v.as_dict() for v in self._openings],
            "candidates_deg": [round(math.degrees(c * a), 2) for c in self._candidates],
            "costs": [round(c, 3) for c in self._costs],
            "direction_deg": (
                None if self._previous is None else round(math.degrees(self._previous * a), 2)
            ),
            "target_sector": round(self._target_sector, 3),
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
        self._primary = self.histogram(window)
        self._binary = binary_histogram(self._primary, self._binary, p.tau_low, p.tau_high)
        self._masked, left, right = masked_histogram(
            self._binary,
            window,
            self.geometry,
            pose.heading_rad,
            self.turn_radius_m,
            self.enlarge_radius_m,
            p.mask_certainty_min,
        )
        self._limits = (left, right)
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
        a = self.geometry.sector_rad
        self._target_sector = (math.atan2(gy - pose.y_m, gx - pose.x_m) % TWO_PI) / a
        heading_sector = (pose.heading_rad % TWO_PI) / a
        self._openings = find_valleys(~self._masked)
        self._candidates = candidate_directions(
            self._openings, self._target_sector, p.s_max_sectors, n
        )
        previous = self._previous if self._previous is not None else heading_sector
        self._costs = [
            p.mu1 * _gap(c, self._target_sector, n)
            + p.mu2 * _gap(c, heading_sector, n)
            + p.mu3 * _gap(c, previous, n)
            for c in self._candidates
        ]
        density = float(self._primary[self.geometry.sector_of(pose.heading_rad)])
        if not self._candidates:
            self._previous = None
            direction = (int(np.argmin(self._primary)) + 0.5) * a
            speed = 0.0 if self.robot.drive == "skid" else p.min_speed_factor
        else:
            best = self._candidates[int(np.argmin(self._costs))]
            self._previous = best
            direction = best * a
            speed = max(p.min_speed_factor, 1.0 - min(density, p.h_m) / p.h_m)
        limit = p.max_steering_deg
        steering = math.degrees(wrap_angle(direction - pose.heading_rad))
        self._steering_deg = max(-limit, min(limit, steering))
        self._speed_factor = speed
        return steering_command(self.robot, self._steering_deg, speed, p.skid_turn_gain)
