"""The thesis's static test (fig 4.18): how much the yaw estimate wanders on a phone at rest.

A level phone stands still at a fixed heading; :class:`core.sim.sensors.SensorSuite` gives its
IMU at 50 Hz with the thesis's own noise (tables 4.1-4.3, the defaults of
:class:`~core.sim.sensors.ImuParams`), the hard iron removed as a calibration would. The thesis's
orientation filter (Q = diag(0.01, 0.02) deg² per step, P0 = 0, :meth:`OrientationFilterParams
.thesis`) runs with R = 0.01 deg², R = 0.6 deg², and adaptive R from 0.01 deg². Reported per
variant: the standard deviation of yaw (deg) over the whole run and after the first
``settle_s`` seconds (the thesis gives both: 1.464 / 0.7624 for R = 0.01, 3.392 / 0.5632 for
R = 0.6, 0.7128 / 0.6573 adaptive), and the raw e-compass's for scale. The adaptive rule uses
the corrected signs unless ``thesis_literal``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from core.loc.adaptive_r import FuzzyAdaptiveRParams
from core.loc.orientation import AngleKalmanParams, OrientationFilter, OrientationFilterParams
from core.robots import load_robot
from core.sim.sensors import SensorParams, SensorSuite, TrueMotion
from core.types import Pose2D

__all__ = ["THESIS_STATIC_YAW_STD_DEG", "static_yaw_test"]

THESIS_STATIC_YAW_STD_DEG: dict[str, tuple[float, float]] = {
    "r_0.01": (1.464, 0.7624),
    "r_0.6": (3.392, 0.5632),
    "adaptive": (0.7128, 0.6573),
}


def _circular_std_deg(angles_rad: np.ndarray) -> float:
    mean = math.atan2(float(np.mean(np.sin(angles_rad))), float(np.mean(np.cos(angles_rad))))
    diff = np.angle(np.exp(1j * (angles_rad - mean)))
    return math.degrees(float(np.std(diff)))


def static_yaw_test(
    seed: int = 0,
    duration_s: float = 60.0,
    settle_s: float = 5.0,
    heading_rad: float = 0.7,
    thesis_literal: bool = False,
    sensors: SensorParams | None = None,
) -> dict[str, Any]:
    """Yaw standard deviations (deg) of the three variants on one seeded static recording."""
    params = sensors or SensorParams()
    suite = SensorSuite(load_robot("p3at"), params, np.random.default_rng(seed))
    dt = 1.0 / params.imu.rate_hz
    n = round(duration_s / dt) + 1
    v = params.imu.hard_iron_ut
    samples = []
    for k in range(n):
        imu = suite.poll(TrueMotion(k * dt, Pose2D(0.0, 0.0, heading_rad), 0.0, 0.0, 0.0, 0.0)).imu
        assert imu is not None  # polled at the IMU's own rate
        m = imu.mag_ut
        samples.append((imu.accel_mps2, imu.gyro_radps, (m[0] - v[0], m[1] - v[1], m[2] - v[2])))
    rule = FuzzyAdaptiveRParams.thesis_literal() if thesis_literal else FuzzyAdaptiveRParams()
    adaptive_axis = replace(
        AngleKalmanParams.thesis(0.01), adaptive=replace(rule, r_min=1e-3 * (math.pi / 180) ** 2)
    )
    variants = {
        "r_0.01": OrientationFilterParams.thesis(0.01),
        "r_0.6": OrientationFilterParams.thesis(0.6),
        "adaptive": OrientationFilterParams(adaptive_axis, adaptive_axis, adaptive_axis, "body"),
    }
    first = round(settle_s / dt)
    out: dict[str, Any] = {"seed": seed, "duration_s": duration_s, "settle_s": settle_s}
    compass = []
    for name, fp in variants.items():
        filt = OrientationFilter(fp)
        yaw = np.empty(n)
        for k, (a, g, m) in enumerate(samples):
            est = filt.step(dt, a, g, m)
            yaw[k] = est.yaw_rad
            if name == "r_0.01":
                compass.append(est.compass.yaw_rad)
        whole, after = THESIS_STATIC_YAW_STD_DEG[name]
        out[name] = {
            "yaw_std_deg": round(_circular_std_deg(yaw), 4),
            "yaw_std_after_settle_deg": round(_circular_std_deg(yaw[first:]), 4),
            "thesis_reported": {"yaw_std_deg": whole, "yaw_std_after_settle_deg": after},
        }
    out["compass_yaw_std_deg"] = round(_circular_std_deg(np.asarray(compass)), 4)
    return out
