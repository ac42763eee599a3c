"""The thesis's (steering angle, speed factor) pair as a command for a robot's drive.

Car-like robots get the steering angle itself (and the matching yaw rate of the bicycle
model, omega = v tan(gamma) / wheelbase); skid-steer robots get a yaw rate proportional to
the steering angle, ``skid_turn_gain`` x gamma (rad/s per rad), clipped to the robot's
limit, so that they can turn on the spot when the speed factor is zero. Speed is the
robot's cruise speed times the speed factor. The same mapping as BBFH's, so that every
navigator on one robot is compared through one actuator model.
"""

from __future__ import annotations

import math

from core.robots import RobotSpec
from core.types import Command

__all__ = ["steering_command"]


def steering_command(
    robot: RobotSpec, steering_deg: float, speed_factor: float, skid_turn_gain: float
) -> Command:
    v = robot.cruise_speed_mps * speed_factor
    gamma = math.radians(steering_deg)
    if robot.drive == "ackermann":
        return Command(v, v * math.tan(gamma) / robot.wheelbase_m, gamma)
    omega = skid_turn_gain * gamma
    omega = max(-robot.max_turn_rate_radps, min(robot.max_turn_rate_radps, omega))
    return Command(v, omega, None)
