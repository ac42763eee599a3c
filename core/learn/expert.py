"""Scripted experts: drivers that demonstrate a behaviour from the simulator's true map.

A :class:`ScriptedExpert` is a :class:`core.bench.episode.Driver`: every cycle it reads the
robot's true pose and the map's true geometry (:class:`TrueGeometry`, never the sonar or the
navigator's grid) and commands what a competent operator would for one behaviour, through
the same actuator model as BBFH (:func:`core.nav.drive_command.steering_command`):

``wall_following_left`` / ``wall_following_right``
    Keep the nearest obstacle on that side (bearings from ``-side_overlap_deg`` across the
    front to 180 deg on the followed side) at ``wall_distance_m`` from the body centre:
    head along the obstacle's tangent there, plus ``wall_gain_deg_per_m`` x the distance
    error toward it (at most ``max_correction_deg``). A wall ahead becomes the nearest
    point and turns the robot away (an inside corner); a wall's end keeps pulling it round
    (an outside corner). With nothing within ``search_range_m`` it arcs toward the side at
    ``lost_steering_deg`` to find a wall. Speed factor 1, as BBFH's wall following.
``goal_seeking``
    Steer ``heading_gain`` x the heading error toward the goal, speed factor 1.
``obstacle_avoidance``
    With the nearest obstacle ahead (within ``front_half_deg``) closer than
    ``front_safe_m``, turn toward the freer front side by up to the maximum steering and
    slow down, linearly between ``front_safe_m`` and ``front_stop_m`` (speed factor at
    least ``min_speed_factor``); straight ahead at full speed otherwise.

In every case the desired heading becomes a steering angle ``heading_gain`` x heading error,
clamped to the maximum steering angle. :func:`record_expert_demo` runs one such
demonstration and records it (an MCAP file ``nfnav train`` reads); :func:`wall_distance_m`
is the measure the learning benchmark scores wall following by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from core.nav.behaviours import BEHAVIOUR_NETWORKS
from core.nav.drive_command import steering_command
from core.types import Command, FloatArray, Pose2D, wrap_angle

if TYPE_CHECKING:
    from core.bench.episode import EpisodeResult
    from core.loop import ControlLoop
    from core.maps.model import Goal, Map, StartPose
    from core.nav.bbfh import BBFHNavigator
    from core.robots import RobotSpec
    from core.sim import SimConfig

__all__ = [
    "EXPERT_BEHAVIOURS",
    "ExpertParams",
    "ScriptedExpert",
    "TrueGeometry",
    "locked_bbfh",
    "record_expert_demo",
    "wall_distance_m",
]

#: The behaviours a scripted expert can demonstrate.
EXPERT_BEHAVIOURS = (
    "goal_seeking",
    "obstacle_avoidance",
    "wall_following_left",
    "wall_following_right",
)


@dataclass(frozen=True, slots=True)
class ExpertParams:
    """The experts' settings (module docstring); distances from the body centre to the
    obstacle's surface, in metres; angles in degrees."""

    wall_distance_m: float = 1.0
    wall_gain_deg_per_m: float = 60.0
    max_correction_deg: float = 45.0
    side_overlap_deg: float = 10.0
    front_lookahead_m: float = 0.6
    search_range_m: float = 2.5
    lost_steering_deg: float = 12.0
    heading_gain: float = 1.0
    front_half_deg: float = 35.0
    front_safe_m: float = 1.6
    front_stop_m: float = 0.5
    min_speed_factor: float = 0.3
    max_steering_deg: float = 30.0
    skid_turn_gain: float = 1.5

    def __post_init__(self) -> None:
        if not self.wall_distance_m > 0.0:
            raise ValueError(f"wall_distance_m must be > 0, got {self.wall_distance_m}")
        if not self.front_safe_m > self.front_stop_m >= 0.0:
            raise ValueError("front_safe_m must exceed front_stop_m, which must be >= 0")
        if not 0.0 < self.min_speed_factor <= 1.0:
            raise ValueError(f"min_speed_factor must be in (0, 1], got {self.min_speed_factor}")


class TrueGeometry:
    """The map's obstacles as capsules (segment + radius), exactly as the simulator builds
    its static shapes (boundary walls included), for nearest-point queries."""

    def __init__(self, world_map: Map) -> None:
        import pymunk

        from core.sim.clearance import capsules_of
        from core.sim.world import build_static_shapes

        caps = capsules_of(build_static_shapes(pymunk.Space().static_body, world_map))
        self._a = caps[:, 0:2]
        self._ab = caps[:, 2:4] - caps[:, 0:2]
        self._len2 = np.maximum(np.sum(self._ab**2, axis=1), 1e-18)
        self._radius = caps[:, 4]

    def nearest(
        self,
        x_m: float,
        y_m: float,
        heading_rad: float,
        low_deg: float,
        high_deg: float,
        lookahead_m: float = 0.0,
    ) -> tuple[float, float] | None:
        """``(distance to the surface (m), bearing from the heading (rad))`` of the nearest
        obstacle point whose bearing lies in ``[low_deg, high_deg]`` (each capsule's
        closest point counts), or None when there is none. With ``lookahead_m`` a point
        ahead counts as nearer by ``lookahead_m`` x cos(bearing), and that shortened
        distance is the one returned (what is ahead matters sooner)."""
        if self._radius.size == 0:
            return None
        p = np.array([x_m, y_m])
        t = np.clip(np.sum((p - self._a) * self._ab, axis=1) / self._len2, 0.0, 1.0)
        closest = self._a + t[:, None] * self._ab
        delta = closest - p
        dist = np.hypot(delta[:, 0], delta[:, 1]) - self._radius
        bearing = np.arctan2(delta[:, 1], delta[:, 0]) - heading_rad
        bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
        inside = (bearing >= math.radians(low_deg)) & (bearing <= math.radians(high_deg))
        if not inside.any():
            return None
        if lookahead_m > 0.0:
            dist = dist - lookahead_m * np.maximum(np.cos(bearing), 0.0)
        masked: FloatArray = np.where(inside, dist, np.inf)
        i = int(np.argmin(masked))
        return float(max(dist[i], 0.0)), float(bearing[i])


def _body_centre(pose: Pose2D, robot: RobotSpec) -> tuple[float, float]:
    offset = robot.body_offset_m
    return (
        pose.x_m + offset * math.cos(pose.heading_rad),
        pose.y_m + offset * math.sin(pose.heading_rad),
    )


def _side_sector(left: bool, overlap_deg: float) -> tuple[float, float]:
    return (-overlap_deg, 180.0) if left else (-180.0, overlap_deg)


def wall_distance_m(
    geometry: TrueGeometry,
    pose: Pose2D,
    robot: RobotSpec,
    left: bool,
    search_range_m: float,
    overlap_deg: float = 10.0,
) -> float | None:
    """Distance from the body centre to the nearest obstacle on that side (the expert's
    sector), or None when none is within ``search_range_m`` (no wall to follow)."""
    cx, cy = _body_centre(pose, robot)
    low, high = _side_sector(left, overlap_deg)
    hit = geometry.nearest(cx, cy, pose.heading_rad, low, high)
    if hit is None or hit[0] > search_range_m:
        return None
    return hit[0]


class ScriptedExpert:
    """Drives ``behaviour`` from the true map (module docstring); a
    :class:`core.bench.episode.Driver`."""

    def __init__(self, behaviour: str, params: ExpertParams | None = None) -> None:
        if behaviour not in EXPERT_BEHAVIOURS:
            raise ValueError(
                f"no scripted expert for {behaviour!r}: choose one of "
                f"{', '.join(EXPERT_BEHAVIOURS)}"
            )
        self.behaviour = behaviour
        self.params = params or ExpertParams()
        self._geometry: TrueGeometry | None = None
        self._map: Map | None = None

    def geometry(self, world_map: Map) -> TrueGeometry:
        if self._geometry is None or self._map is not world_map:
            self._geometry = TrueGeometry(world_map)
            self._map = world_map
        return self._geometry

    def command(self, loop: ControlLoop) -> Command:
        sim = loop.sim
        robot = sim.robot
        pose = sim.pose
        steering_deg, speed_factor = self.decide(
            self.geometry(sim.world_map), pose, robot, loop.goal_xy_m
        )
        return steering_command(robot, steering_deg, speed_factor, self.params.skid_turn_gain)

    def decide(
        self,
        geometry: TrueGeometry,
        pose: Pose2D,
        robot: RobotSpec,
        goal_xy_m: tuple[float, float] | None,
    ) -> tuple[float, float]:
        """``(steering (deg, counter-clockwise positive), speed factor)`` at ``pose``."""
        p = self.params
        if self.behaviour == "goal_seeking":
            if goal_xy_m is None:
                return 0.0, 0.0
            bearing = math.atan2(goal_xy_m[1] - pose.y_m, goal_xy_m[0] - pose.x_m)
            return self._steer(bearing - pose.heading_rad), 1.0
        cx, cy = _body_centre(pose, robot)
        if self.behaviour == "obstacle_avoidance":
            return self._avoid(geometry, cx, cy, pose.heading_rad)
        left = self.behaviour == "wall_following_left"
        sign = 1.0 if left else -1.0
        low, high = _side_sector(left, p.side_overlap_deg)
        hit = geometry.nearest(cx, cy, pose.heading_rad, low, high, p.front_lookahead_m)
        if hit is None or hit[0] > p.search_range_m:
            return sign * p.lost_steering_deg, 1.0
        distance, bearing = hit
        # Along the obstacle with it on the followed side, plus a pull toward (or push
        # away from) it in proportion to the distance error.
        tangent = bearing - sign * math.pi / 2.0
        correction = math.radians(
            max(
                -p.max_correction_deg,
                min(p.max_correction_deg, p.wall_gain_deg_per_m * (distance - p.wall_distance_m)),
            )
        )
        return self._steer(tangent + sign * correction), 1.0

    def _avoid(
        self, geometry: TrueGeometry, cx: float, cy: float, heading_rad: float
    ) -> tuple[float, float]:
        p = self.params
        front = geometry.nearest(cx, cy, heading_rad, -p.front_half_deg, p.front_half_deg)
        if front is None or front[0] >= p.front_safe_m:
            return 0.0, 1.0
        closeness = (p.front_safe_m - front[0]) / (p.front_safe_m - p.front_stop_m)
        closeness = max(0.0, min(1.0, closeness))
        left = geometry.nearest(cx, cy, heading_rad, 0.0, 2.0 * p.front_half_deg)
        right = geometry.nearest(cx, cy, heading_rad, -2.0 * p.front_half_deg, 0.0)
        left_m = math.inf if left is None else left[0]
        right_m = math.inf if right is None else right[0]
        sign = 1.0 if left_m >= right_m else -1.0
        speed = max(p.min_speed_factor, 1.0 - closeness)
        return sign * closeness * p.max_steering_deg, speed

    def _steer(self, heading_change_rad: float) -> float:
        p = self.params
        error_deg = math.degrees(wrap_angle(heading_change_rad))
        return max(-p.max_steering_deg, min(p.max_steering_deg, p.heading_gain * error_deg))


def locked_bbfh(robot: RobotSpec, behaviour: str) -> BBFHNavigator:
    """BBFH (no planner) running ``behaviour`` alone in every run: ``lock_behaviour`` is
    applied again after each ``reset`` (which clears a lock), so an episode, which resets
    its navigator, keeps it."""
    from core.nav.bbfh import BBFHNavigator

    class _Locked(BBFHNavigator):
        def reset(self, world_map: Map | None = None) -> None:
            super().reset(world_map)
            self.lock_behaviour(behaviour)

    return _Locked(robot)


def record_expert_demo(
    path: str | Path,
    world_map: Map,
    robot: RobotSpec,
    start: StartPose,
    goal: Goal,
    behaviour: str,
    *,
    max_time_s: float = 60.0,
    sim_config: SimConfig | None = None,
    params: ExpertParams | None = None,
    explain: bool = False,
) -> EpisodeResult:
    """Record one demonstration of ``behaviour`` by the scripted expert to ``path``.

    BBFH (no planner, locked to ``behaviour`` so its own ignored command is the hand-tuned
    behaviour's) steps alongside to record its inputs; the recording is marked ``demo_for``
    ``behaviour`` (metadata and a ``demo`` event by ``expert``). ``explain`` also records
    ``/nav/explain`` (off: smaller files, nothing training needs).
    """
    from core.bench.episode import EpisodeConfig, run_episode
    from core.record import EpisodeRecorder, Recorder, RecordParams

    if behaviour not in BEHAVIOUR_NETWORKS:
        raise ValueError(f"unknown behaviour {behaviour!r}")
    expert = ScriptedExpert(behaviour, params)
    nav = locked_bbfh(robot, behaviour)
    meta: dict[str, object] = {
        "command": "learn",
        "map": world_map.name,
        "controller": "bbfh",
        "planner": "none",
        "start": {"name": start.name, "x_m": start.x_m, "y_m": start.y_m,
                  "heading_rad": start.heading_rad},
        "goal": {"name": goal.name, "x_m": goal.x_m, "y_m": goal.y_m},
        "demo_for": behaviour,
        "demo_driver": "expert",
        "expert": {k: getattr(expert.params, k) for k in expert.params.__dataclass_fields__},
        "max_time_s": max_time_s,
    }  # fmt: skip
    params_rec = RecordParams(overwrite=True)
    with Recorder(path, robot=robot, meta=meta, params=params_rec) as rec:
        rec.write_map(world_map)
        rec.mark_demo(behaviour, who="expert", time_s=0.0)
        result = run_episode(
            world_map,
            robot,
            start,
            goal,
            nav,
            sim_config,
            EpisodeConfig(max_time_s=max_time_s, clearance_every=0),
            observer=EpisodeRecorder(rec, explain=explain),
            driver=expert,
        )
        rec.write_metadata("nfnav.result", result.to_json())
    return result
