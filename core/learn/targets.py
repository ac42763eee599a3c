"""The command a robot was sent, in a behaviour network's own output units.

BBFH turns a behaviour's output into a command in two steps (:mod:`core.nav.bbfh`): the
behaviour gives a heading change ``turn_deg`` (goal seeking gives it as ``-heading error``),
the low-level controller (the goal seeking network, clamped to the maximum steering angle)
turns that into a steering angle, and :func:`core.nav.drive_command.steering_command` turns
(steering, speed factor) into the robot's command: the car gets the steering angle itself,
a skid-steer robot a yaw rate of ``skid_turn_gain`` x steering. :class:`CommandInverse`
undoes both steps for a recorded command, so an operator's (or an expert's) command becomes
a training target:

==========================  ===============  =============================================
network                     output           target
==========================  ===============  =============================================
goal_seeking                steering_deg     the steering angle
goal_seeking_fr             steering_deg,    the steering angle, and +1 driving forward /
                            direction        -1 backing up
obstacle_avoidance          turn_deg, speed  the heading change's size (the navigator picks
                                             the side), and 2 x speed factor - 1
wall_following_left/right   turn_deg         the heading change
==========================  ===============  =============================================

The heading change is recovered by inverting the low-level controller, which is exact while
it is not saturated. Beyond (a steering angle within ``saturation_margin_deg`` of the
maximum), a command says only "at least this much": the target is then the smallest heading
change that saturates the controller, so a network trained on it turns as hard as the
operator did, through the same controller.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from core.fuzzy import TSNetwork
from core.nav.behaviours import wrap_deg
from core.types import FloatArray

__all__ = ["ActuatorModel", "CommandInverse", "TargetParams", "network_targets"]


@dataclass(frozen=True, slots=True)
class TargetParams:
    """``saturation_margin_deg``: steering this close to the maximum counts as saturated;
    ``table_step_deg``: the resolution of the low-level controller's inverse table."""

    saturation_margin_deg: float = 0.1
    table_step_deg: float = 0.01


@dataclass(frozen=True, slots=True)
class ActuatorModel:
    """What :func:`core.nav.drive_command.steering_command` did for one robot, to undo it.

    ``drive`` ``"ackermann"`` or ``"skid"``; speeds in m/s; ``skid_turn_gain`` rad/s of yaw
    rate per rad of steering (BBFH's parameter); ``max_steering_deg`` BBFH's clamp.
    """

    drive: str
    cruise_speed_mps: float
    wheelbase_m: float
    skid_turn_gain: float
    max_steering_deg: float

    @staticmethod
    def from_robot_json(
        robot: Mapping[str, object], skid_turn_gain: float, max_steering_deg: float
    ) -> ActuatorModel:
        """From a recording's ``robot.json`` attachment (a :class:`~core.robots.RobotSpec`
        as a dict) and the navigator's parameters."""

        def number(key: str, default: float | None = None) -> float:
            value = robot.get(key, default)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"robot.json: {key} must be a number, got {value!r}")
            return float(value)

        drive = str(robot.get("drive", ""))
        if drive not in ("ackermann", "skid"):
            raise ValueError(f"robot.json: drive must be ackermann or skid, got {drive!r}")
        return ActuatorModel(
            drive=drive,
            cruise_speed_mps=number("cruise_speed_mps"),
            wheelbase_m=number("wheelbase_m", 0.0),
            skid_turn_gain=skid_turn_gain,
            max_steering_deg=max_steering_deg,
        )

    def steering_deg(
        self, speed_mps: float, turn_rate_radps: float, steering_rad: float | None
    ) -> float:
        """The steering angle (deg) behind a command, clamped to ``max_steering_deg``."""
        if self.drive == "ackermann":
            if steering_rad is not None:
                gamma = steering_rad
            elif abs(speed_mps) > 1e-6 and self.wheelbase_m > 0.0:
                gamma = math.atan(turn_rate_radps * self.wheelbase_m / speed_mps)
            else:
                gamma = 0.0
        else:
            gamma = turn_rate_radps / self.skid_turn_gain
        limit = self.max_steering_deg
        return max(-limit, min(limit, math.degrees(gamma)))

    def speed_factor(self, speed_mps: float) -> float:
        return speed_mps / self.cruise_speed_mps


class CommandInverse:
    """Recorded commands to network targets (module docstring), for one low-level
    controller (``goal_seeking``) and one actuator model."""

    def __init__(
        self,
        goal_seeking: TSNetwork,
        actuator: ActuatorModel,
        params: TargetParams | None = None,
    ) -> None:
        self.params = params or TargetParams()
        self.actuator = actuator
        step = self.params.table_step_deg
        if not step > 0.0:
            raise ValueError(f"table_step_deg must be > 0, got {step}")
        limit = actuator.max_steering_deg
        turns = np.arange(0.0, 180.0 + step / 2, step)
        self._sides: list[tuple[FloatArray, FloatArray, float, float]] = []
        for sign in (1.0, -1.0):
            herr = np.array([wrap_deg(-sign * t) for t in turns])[:, None]
            steer = sign * np.clip(goal_seeking.evaluate(herr)[:, 0], -limit, limit)
            # The controller's steering for a growing turn to this side, made monotone.
            steer = np.maximum.accumulate(np.maximum(steer, 0.0))
            top = float(steer[-1]) - self.params.saturation_margin_deg
            keep = np.concatenate([[True], np.diff(steer) > 0.0])
            s, t = steer[keep], turns[keep]
            saturated_turn = float(t[np.searchsorted(s, top)]) if top > 0 else 0.0
            self._sides.append((s, t, top, saturated_turn))

    def turn_deg(self, steering_deg: float) -> float:
        """The smallest heading change (deg, counter-clockwise positive) for which the
        low-level controller gives ``steering_deg`` (or saturates, when it is that large)."""
        s, t, top, saturated = self._sides[0 if steering_deg >= 0.0 else 1]
        size = abs(steering_deg)
        turn = saturated if size >= top else float(np.interp(size, s, t))
        return turn if steering_deg >= 0.0 else -turn

    def targets(
        self,
        network: str,
        outputs: tuple[str, ...],
        speed_mps: float,
        turn_rate_radps: float,
        steering_rad: float | None,
    ) -> tuple[float, ...]:
        """One command's targets for ``network`` (whose outputs are ``outputs``)."""
        steering = self.actuator.steering_deg(speed_mps, turn_rate_radps, steering_rad)
        return network_targets(network, outputs, self, steering, speed_mps)


def network_targets(
    network: str,
    outputs: tuple[str, ...],
    inverse: CommandInverse,
    steering_deg: float,
    speed_mps: float,
) -> tuple[float, ...]:
    """The targets of ``network`` for a command of ``steering_deg`` and ``speed_mps`` (the
    table in the module docstring); ValueError for a network or output it does not know."""
    factor = inverse.actuator.speed_factor(speed_mps)
    values: dict[str, float]
    if network == "goal_seeking":
        values = {"steering_deg": steering_deg}
    elif network == "goal_seeking_fr":
        values = {"steering_deg": steering_deg, "direction": 1.0 if speed_mps >= 0.0 else -1.0}
    elif network == "obstacle_avoidance":
        values = {"turn_deg": abs(inverse.turn_deg(steering_deg)), "speed": 2.0 * factor - 1.0}
    elif network in ("wall_following_left", "wall_following_right"):
        values = {"turn_deg": inverse.turn_deg(steering_deg)}
    else:
        raise ValueError(
            f"{network}: no training targets from commands (the behaviour networks are "
            "goal_seeking, goal_seeking_fr, obstacle_avoidance, wall_following_left/right)"
        )
    missing = [o for o in outputs if o not in values]
    if missing:
        raise ValueError(
            f"{network}: the network's outputs {list(outputs)} are not those of BBFH's "
            f"{network} ({', '.join(values)})"
        )
    return tuple(values[o] for o in outputs)
