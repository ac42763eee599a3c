"""CRBC: the thesis's behaviours and arbiter fed by the current sonar scan (thesis 3.6.1).

The comparison controller of the thesis: the same neuro-fuzzy behaviours (goal seeking,
obstacle avoidance, wall following left/right), arbiter, low-level steering and escape
manoeuvre as BBFH (:mod:`core.nav.behaviours`, :mod:`core.nav.escape`), but no memory of
past readings: the sector forces come from the current scan only.

Mapping from ranges to forces: every sonar reading in [sonar minimum range,
``max_range_m``] becomes an echo point at the end of its beam (mount pose and range, in the
world frame); the echo is dropped into an empty ``active_cells`` x ``active_cells`` window
of ``cell_m`` cells centred on the robot, at its cell, with certainty ``echo_certainty``
(echoes in one cell add up). The window then goes through BBFH's sector-force calculator
(:mod:`core.nav.sectors`, ``K_F C / d**2`` per cell and sector), so forces have the same
units and sectors as BBFH's and the same fuzzy memberships apply. ``echo_certainty`` makes
up for the scan holding one point per beam where the grid holds the whole wall seen so far.

Obstacle avoidance turns away from the more loaded front side (WN + NW against EN + NE),
toward the goal when they differ by no more than ``oa_side_margin`` (the thesis's rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.maps.model import Map
from core.nav.base import NavigatorShell
from core.nav.behaviours import (
    GOAL_SEEKING,
    MODE_NAMES,
    OBSTACLE_AVOIDANCE,
    WALL_FOLLOWING_LEFT,
    WALL_FOLLOWING_RIGHT,
    BehaviourOutput,
    Behaviours,
    wrap_deg,
)
from core.nav.drive_command import steering_command
from core.nav.escape import EscapeMonitor
from core.nav.param_files import load_param_file
from core.nav.params import PARAMS_DIR, EscapeParams
from core.nav.sectors import ZERO_FORCES, SectorForceCalculator, SectorForces, SectorParams
from core.nav.sonar_grid import SonarRing
from core.robots import RobotSpec
from core.types import Command, FloatArray, Observation

__all__ = ["CRBCNavigator", "CRBCParams", "ScanForces", "load_crbc_params"]


@dataclass(frozen=True, slots=True)
class CRBCParams:
    sectors: SectorParams = field(default_factory=SectorParams)
    escape: EscapeParams = field(default_factory=EscapeParams)
    behaviours: dict[str, str] = field(default_factory=dict)
    cell_m: float = 0.1
    active_cells: int = 33
    max_range_m: float = 3.3
    echo_certainty: float = 12.0
    arbiter_decision: str = "argmax"
    max_steering_deg: float = 30.0
    oa_side_margin: float = 0.5
    skid_turn_gain: float = 1.5
    goal_tolerance_m: float = 0.3
    comment: str = ""


def load_crbc_params(path: str | Path | None = None) -> CRBCParams:
    return load_param_file(
        CRBCParams,
        "crbc.json",
        "nfnav-crbc",
        path,
        nested={"sectors": SectorParams, "escape": EscapeParams},
    )


class ScanForces:
    """Sector forces of one scan (see the module docstring for the mapping)."""

    def __init__(self, ring: SonarRing, params: CRBCParams) -> None:
        self.ring = ring
        self.params = params
        self.calculator = SectorForceCalculator(params.active_cells, params.cell_m, params.sectors)
        self.window: FloatArray = np.zeros((params.active_cells, params.active_cells))
        self.echoes = 0

    def forces(self, observation: Observation, ranges_m: FloatArray) -> SectorForces:
        p = self.params
        self.window.fill(0.0)
        ok = (ranges_m >= self.ring.min_range_m) & (ranges_m <= p.max_range_m)
        idx = np.flatnonzero(ok & np.isfinite(ranges_m))
        self.echoes = int(idx.size)
        if idx.size == 0:
            return ZERO_FORCES
        pose = observation.pose
        ox, oy, cb, sb = self.ring.beams(pose, idx)
        r = ranges_m[idx]
        h = p.active_cells // 2
        # The robot sits at the centre of the centre cell; offsets round to the nearest cell.
        cols = np.rint((ox + r * cb - pose.x_m) / p.cell_m).astype(np.intp) + h
        rows = np.rint((oy + r * sb - pose.y_m) / p.cell_m).astype(np.intp) + h
        inside = (rows >= 0) & (rows < p.active_cells) & (cols >= 0) & (cols < p.active_cells)
        np.add.at(self.window, (rows[inside], cols[inside]), p.echo_certainty)
        return self.calculator.forces(self.window, pose.heading_rad)


class CRBCNavigator(NavigatorShell):
    """CRBC behind the :class:`~core.nav.base.Navigator` interface."""

    name = "crbc"

    def __init__(
        self, robot: RobotSpec, params: CRBCParams | None = None, params_path: Path | None = None
    ) -> None:
        self.robot = robot
        self.params = params or load_crbc_params(params_path)
        p = self.params
        base = Path(params_path).parent if params_path is not None else PARAMS_DIR
        self.behaviours = Behaviours({k: base / v for k, v in p.behaviours.items()})
        self.ring = SonarRing(robot)
        self.scan = ScanForces(self.ring, p)
        self.escape = EscapeMonitor(p.escape)
        self.reset()

    def reset(self, world_map: Map | None = None) -> None:
        self.escape.reset()
        self._goal_reached = False
        self._forces = ZERO_FORCES
        self._mode = GOAL_SEEKING
        self._arbiter_raw = float(GOAL_SEEKING)
        self._turn_deg = 0.0
        self._steering_deg = 0.0
        self._speed_factor = 0.0
        self._heading_error_deg = 0.0
        self._goal_distance_m = math.inf
        self._command = Command.stop()
        self._last_error = ""

    def behaviour_inputs(self) -> dict[str, dict[str, float]]:
        """What each behaviour network was fed at the last step (as BBFH's, from the forces
        of the sonar scan): recorded on ``/nav/behaviour_inputs``."""
        return self.behaviours.named_inputs(self._forces, self._heading_error_deg)

    def explain(self) -> dict[str, object]:
        esc = self.escape.status()
        return {
            "controller": self.name,
            "forces": self._forces.as_dict(),
            "echoes": self.scan.echoes,
            "mode": MODE_NAMES.get(self._mode, str(self._mode)),
            "mode_value": self._mode,
            "arbiter_output": self._arbiter_raw,
            "behaviour": {
                "turn_deg": self._turn_deg,
                "speed_factor": self._speed_factor,
                "steering_deg": self._steering_deg,
            },
            "heading_error_deg": self._heading_error_deg,
            "goal_distance_m": _finite_or_none(self._goal_distance_m),
            "goal_reached": self._goal_reached,
            "escape": {
                "state": esc.state,
                "trigger": esc.trigger,
                "count": esc.count,
                "steps_left": esc.steps_left,
                "wall_side": esc.wall_side,
            },
            "error": self._last_error,
        }

    def _step(self, obs: Observation) -> Command:
        pose = obs.pose
        p = self.params
        ranges = self.ring.checked_ranges(obs)
        forces = self.scan.forces(obs, ranges)
        self._forces = forces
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
        bearing = math.atan2(gy - pose.y_m, gx - pose.x_m)
        herr = wrap_deg(math.degrees(pose.heading_rad - bearing))
        self._heading_error_deg = herr
        self.escape.update(
            obs.time_s,
            pose.x_m,
            pose.y_m,
            dist,
            forces,
            abs(self._command.speed_mps) > 1e-3,
            planning=obs.following_path,
            in_control=obs.in_control,
        )
        mode, self._arbiter_raw = self.behaviours.arbitrate(forces, herr, p.arbiter_decision)
        locked = self.escape.locked_wall_side
        if locked and mode != OBSTACLE_AVOIDANCE:
            mode = WALL_FOLLOWING_LEFT if locked == "left" else WALL_FOLLOWING_RIGHT
        self._mode = mode
        out: BehaviourOutput
        if mode == GOAL_SEEKING:
            out = self.behaviours.goal_seek(herr)
        elif mode == OBSTACLE_AVOIDANCE:
            avoid = self.behaviours.avoid(forces, p.oa_side_margin)
            toward_goal = -1.0 if herr > 0.0 else 1.0
            out = avoid or self.behaviours.avoid_toward(forces, toward_goal)
        else:
            out = self.behaviours.follow_wall(forces, left=mode == WALL_FOLLOWING_LEFT)
        self._turn_deg = wrap_deg(out.turn_deg)
        steering = self.behaviours.steer(self._turn_deg, p.max_steering_deg)
        speed = out.speed_factor
        if self.escape.reversing:
            speed, steering = -speed, -steering
        self._steering_deg = steering
        self._speed_factor = speed
        return steering_command(self.robot, steering, speed, p.skid_turn_gain)


def _finite_or_none(value: float) -> float | None:
    """Strict JSON has no infinity: an unknown distance is null."""
    return value if math.isfinite(value) else None
