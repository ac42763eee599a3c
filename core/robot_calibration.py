"""Calibrations that need the robot to move: the sensor hub's magnetometer hard iron.

:func:`calibrate_hard_iron` turns the robot in place (``turns`` full turns at
``turn_rate_radps``), collects the hub's magnetometer readings meanwhile and fits the planar
hard-iron model (:func:`core.loc.calibration.fit_hard_iron_planar`). The robot is stopped
whatever happens; a link that stops it mid-turn ends the calibration with a
:class:`~core.loc.errors.CalibrationError` saying why. The result feeds ``--hard-iron`` of
``nfnav run`` / ``nfnav serve``.

:func:`calibration_to_dict` is the result as the JSON object ``nfnav calibrate --json``
prints; :func:`save_calibration` writes it to a file atomically
(:func:`core.atomic.write_atomic`: a crash mid-save leaves the previous file whole) and
:func:`load_calibration` reads it back, checking every field.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from core.atomic import write_atomic
from core.loc.calibration import HardIronCalibration, HardIronFitParams, fit_hard_iron_planar
from core.loc.errors import CalibrationError
from core.robot_loop import RobotBackend
from core.types import Command

__all__ = [
    "calibrate_hard_iron",
    "calibration_from_dict",
    "calibration_to_dict",
    "load_calibration",
    "save_calibration",
]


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


def calibration_to_dict(cal: HardIronCalibration) -> dict[str, Any]:
    """The result as ``nfnav calibrate --json`` prints it (µT, rounded as printed)."""
    x, y, z = cal.offset_ut
    return {
        "hard_iron_ut": [round(x, 4), round(y, 4), round(z, 4)],
        "horizontal_field_ut": round(cal.field_ut, 3),
        "rms_error_ut": round(cal.rms_error_ut, 3),
        "samples": cal.n_samples,
    }


def _finite(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CalibrationError(f"{where}: must be a finite number, got {value!r}")
    return float(value)


def calibration_from_dict(data: object, *, source: str = "calibration") -> HardIronCalibration:
    """Read :func:`calibration_to_dict`'s object back; a bad field raises
    :class:`CalibrationError` naming it."""
    if not isinstance(data, dict):
        raise CalibrationError(f"{source}: must be a JSON object, got {type(data).__name__}")
    missing = [
        k
        for k in ("hard_iron_ut", "horizontal_field_ut", "rms_error_ut", "samples")
        if k not in data
    ]
    if missing:
        raise CalibrationError(f"{source}: missing {', '.join(missing)}; re-run nfnav calibrate")
    offset = data["hard_iron_ut"]
    if not isinstance(offset, list) or len(offset) != 3:
        raise CalibrationError(f"{source}: hard_iron_ut must be [x, y, z] in µT, got {offset!r}")
    x, y, z = (_finite(v, f"{source}: hard_iron_ut[{i}]") for i, v in enumerate(offset))
    samples = data["samples"]
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
        raise CalibrationError(f"{source}: samples must be a count >= 0, got {samples!r}")
    return HardIronCalibration(
        offset_ut=(x, y, z),
        field_ut=_finite(data["horizontal_field_ut"], f"{source}: horizontal_field_ut"),
        rms_error_ut=_finite(data["rms_error_ut"], f"{source}: rms_error_ut"),
        n_samples=samples,
    )


def save_calibration(cal: HardIronCalibration, path: str | os.PathLike[str]) -> None:
    """Write the result as JSON, replacing ``path`` atomically."""
    write_atomic(path, json.dumps(calibration_to_dict(cal), indent=2, allow_nan=False) + "\n")


def load_calibration(path: str | os.PathLike[str]) -> HardIronCalibration:
    """Read a file written by :func:`save_calibration`."""
    source = str(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise CalibrationError(f"{source}: cannot read the file ({exc})") from exc
    except (ValueError, RecursionError) as exc:  # UnicodeDecodeError is a ValueError
        raise CalibrationError(f"{source}: not a JSON calibration file ({exc})") from None
    return calibration_from_dict(data, source=source)
