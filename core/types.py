"""Plain value types that cross module boundaries: poses, observations, commands.

Frames: world x east / y north, heading counter-clockwise from +x (rad). Robot frame x
forward, y left. Everything is SI (m, s, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A planar pose in the world frame."""

    x_m: float
    y_m: float
    heading_rad: float = 0.0

    def distance_to(self, x_m: float, y_m: float) -> float:
        return math.hypot(x_m - self.x_m, y_m - self.y_m)


@dataclass(frozen=True, slots=True)
class Command:
    """What a controller asks of the robot.

    ``speed_mps`` is the forward speed (negative backs up); ``turn_rate_radps`` the yaw rate,
    counter-clockwise positive. Car-like robots turn the yaw rate into a steering angle
    (``steering_rad = atan(turn_rate * wheelbase / speed)``); controllers that think in
    steering angles (BBFH on the car) may set ``steering_rad`` as well, which then wins.
    """

    speed_mps: float = 0.0
    turn_rate_radps: float = 0.0
    steering_rad: float | None = None

    @staticmethod
    def stop() -> Command:
        return Command(0.0, 0.0, None)

    @property
    def is_stop(self) -> bool:
        return self.speed_mps == 0.0 and self.turn_rate_radps == 0.0 and not self.steering_rad


@dataclass(frozen=True, slots=True)
class Observation:
    """One control cycle's view of the world, as a navigator receives it.

    ``pose`` is the pose to navigate on (ground truth or the localiser's estimate, chosen by
    the loop). ``sonar_ranges_m[i]`` is the latest range of sonar ``i`` of the robot's
    :class:`~core.robots.RobotSpec`; ``sonar_fresh[i]`` says whether it was measured since the
    previous observation (partial sweeps: only fresh readings update the grid). A range at or
    beyond the sonar's maximum means "no echo". ``in_control`` is False while something
    else drives (teleop, the stop mode): the navigator's commands were not sent, so a robot
    standing still is not a trap. ``following_path`` is True while a planning layer
    (:mod:`core.plan`) has put a carrot point of its path in ``goal_xy_m``: the goal then
    moves with the robot, so "no progress toward the goal" says nothing about a trap.

    A laser range finder, when the robot has one and it runs, fills ``laser_ranges_m[k]``
    (from the laser's mount, one scan per observation, all fresh) along
    ``laser_angles_rad[k]`` (robot frame: 0 = forward, counter-clockwise positive, the
    mount's heading included; the P3-AT's laser faces forward so these are also the angles
    about its axis). The mount sits at ``laser_origin_m`` in the robot frame; a range at or
    beyond ``laser_max_range_m`` means "no echo". Without a laser the arrays are None.
    """

    time_s: float
    pose: Pose2D
    sonar_ranges_m: FloatArray
    sonar_fresh: BoolArray
    goal_xy_m: tuple[float, float] | None
    speed_mps: float = 0.0
    turn_rate_radps: float = 0.0
    extras: dict[str, object] = field(default_factory=dict)
    in_control: bool = True
    following_path: bool = False
    plan_clear: bool = False
    laser_ranges_m: FloatArray | None = None
    laser_angles_rad: FloatArray | None = None
    laser_origin_m: tuple[float, float] = (0.0, 0.0)
    laser_max_range_m: float = 0.0
