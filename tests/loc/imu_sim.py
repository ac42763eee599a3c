"""Noisy IMU samples for a known attitude history (test helper, seeded)."""

from __future__ import annotations

import math

import numpy as np

from core.loc.ecompass import EulerAngles, body_readings

G = 9.80665
FIELD_UT = 25.18  # the thesis's calibrated field in Lima
DIP_RAD = math.radians(-1.0)


def body_rates(angles: np.ndarray, euler_rates: np.ndarray) -> np.ndarray:
    """(p, q, r) for ZYX Euler angles (roll, pitch, yaw) moving at the given rates."""
    roll, pitch = angles[0], angles[1]
    d_roll, d_pitch, d_yaw = euler_rates
    return np.array(
        [
            d_roll - math.sin(pitch) * d_yaw,
            math.cos(roll) * d_pitch + math.sin(roll) * math.cos(pitch) * d_yaw,
            -math.sin(roll) * d_pitch + math.cos(roll) * math.cos(pitch) * d_yaw,
        ]
    )


def imu_samples(
    angles: np.ndarray,
    rates: np.ndarray,
    rng: np.random.Generator,
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0),
    accel_sigma: float = 0.1,
    gyro_sigma: float = 0.03,
    mag_sigma: float = 0.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Accel, gyro, mag arrays (n, 3) for Euler angles (n, 3) and Euler rates (n, 3)."""
    n = angles.shape[0]
    accel = np.empty((n, 3))
    mag = np.empty((n, 3))
    gyro = np.empty((n, 3))
    for k in range(n):
        a, m = body_readings(EulerAngles(*angles[k]), G, FIELD_UT, DIP_RAD)
        accel[k], mag[k] = a, m
        gyro[k] = body_rates(angles[k], rates[k])
    accel += accel_sigma * rng.standard_normal((n, 3))
    mag += mag_sigma * rng.standard_normal((n, 3))
    gyro += np.asarray(gyro_bias) + gyro_sigma * rng.standard_normal((n, 3))
    return accel, gyro, mag
