"""Calibrations that need the robot to move: the sensor hub's magnetometer hard iron.

:func:`calibrate_hard_iron` turns the robot in place (``turns`` full turns at
``turn_rate_radps``), collects the hub's magnetometer readings meanwhile and fits the planar
hard-iron model (:func:`core.loc.calibration.fit_hard_iron_planar`). The robot is stopped
whatever happens; a link that stops it mid-turn ends the calibration with a
:class:`~core.loc.errors.CalibrationError` saying why. The result feeds ``--hard-iron`` of
``nfnav run`` / ``nfnav serve``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from core.loc.calibration import HardIronCalibration, HardIronFitParams, fit_hard_iron_planar
from core.loc.errors import CalibrationError
from core.robot_loop import RobotBackend
from core.types import Command

__all__ = ["calibrate_hard_iron"]


def calibrate_hard_iron(
    robot: RobotBackend,
    turn_rate_radps: float = math.radians(20.0),
    turns: float = 1.25,
    params: HardIronFitParams | None = None,
) -> HardIronCalibration:
    """Turn in place, collect the hub's magnetometer, fit; see the module docstring."""
    if not (0.0 < abs(turn_rate_radps) <= math.radians(100.0)):
        raise ValueError("turn_rate_radps: give a rate between 0 and 100 °/s")
    if not (0.5 <= turns <= 5.0):
        raise ValueError("turns: give between 0.5 and 5 turns")
    duration_s = turns * 2.0 * math.pi / abs(turn_rate_radps)
    samples: list[tuple[float, float, float]] = []
    robot.read()  # drop what arrived before the turn
    try:
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            robot.send(Command(0.0, turn_rate_radps))
            robot.wait_next(0.3)
            reading = robot.read()
            if reading.link.stopped:
                raise CalibrationError(
                    f"the robot stopped during the turn: {reading.link.stop_reason}"
                )
            if reading.hub is None:
                raise CalibrationError("no sensor hub: connect the robot with its hub URL")
            samples.extend(t.sample.mag_ut for t in reading.hub.imu)
    finally:
        robot.stop("calibration over")
    return fit_hard_iron_planar(np.array(samples).reshape(-1, 3), params)
