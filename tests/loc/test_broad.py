"""Attitude filter on real IMU data with optical ground truth (BROAD benchmark trials).

The data (CC-BY-4.0, Laidig et al., Data 6(7), 2021) lives beside the checkout in
the shipped data/broad. Sensor frame FLU with the accelerometer
reading the specific force; our e-compass works in body FRD with +g on z when flat, so
accel_FRD = (-f_x, f_y, f_z), gyro and mag = diag(1, -1, -1) · FLU. Ground truth is ENU ← FLU:
R_enu_flu = A R_ned_frd B with A = [[0,1,0],[1,0,0],[0,0,-1]], B = diag(1, -1, -1).

Error as BROAD defines it: q_err = q_est ⊗ q_ref⁻¹ (earth frame), total 2 acos|w|, heading
2 atan|z/w|, inclination 2 acos sqrt(w² + z²), RMS over the samples marked for scoring. Our
heading is relative to magnetic north and the optical frame is not, so the constant heading
offset (circular mean of the heading error) is removed first; BROAD's published numbers may not
be computed so, compare them with that in mind. Samples are decimated by 2 (143 Hz) to keep the
test fast.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.datasets import data_dir
from core.loc.ecompass import rotation_ned_to_body
from core.loc.orientation import (
    AngleKalmanParams,
    AttitudeEstimator,
    GyroIntegrator,
    OrientationFilter,
    OrientationFilterParams,
)

DATA = data_dir("broad")
DECIMATE = 2
A = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
B = np.diag([1.0, -1.0, -1.0])


def _load(trial: str) -> dict[str, np.ndarray]:
    path = DATA / f"{trial}.mat"
    import scipy.io

    raw = scipy.io.loadmat(str(path))
    return {
        k: np.asarray(raw[k])[::DECIMATE]
        for k in ("imu_acc", "imu_gyr", "imu_mag", "opt_quat", "movement")
    } | {"rate_hz": np.asarray(raw["sampling_rate"]).reshape(1) / DECIMATE}


def _estimate(data: dict[str, np.ndarray], estimator: AttitudeEstimator) -> np.ndarray:
    dt = 1.0 / float(data["rate_hz"][0])
    f, w, m = data["imu_acc"], data["imu_gyr"], data["imu_mag"]
    accel = np.column_stack([-f[:, 0], f[:, 1], f[:, 2]])
    gyro, mag = w @ B, m @ B
    out = np.empty((accel.shape[0], 3))
    for k in range(accel.shape[0]):
        e = estimator.step(dt, accel[k], gyro[k], mag[k])
        out[k] = (e.roll_rad, e.pitch_rad, e.yaw_rad)
    return out


def _errors_deg(data: dict[str, np.ndarray], euler: np.ndarray) -> tuple[float, float, float]:
    q_ref = data["opt_quat"]
    scored = data["movement"].reshape(-1).astype(bool) & np.all(np.isfinite(q_ref), axis=1)
    est = Rotation.from_matrix(
        np.array([A @ rotation_ned_to_body(*e).T @ B for e in euler[scored]])
    )
    ref = Rotation.from_quat(q_ref[scored][:, [1, 2, 3, 0]])
    heading = (est * ref.inv()).as_rotvec() @ np.array([0.0, 0.0, 1.0])
    offset = math.atan2(float(np.mean(np.sin(heading))), float(np.mean(np.cos(heading))))
    q = (Rotation.from_rotvec([0.0, 0.0, -offset]) * est * ref.inv()).as_quat()  # x y z w
    w, z = np.abs(q[:, 3]), np.abs(q[:, 2])
    total = 2 * np.arccos(np.clip(w, 0.0, 1.0))
    head = 2 * np.arctan2(z, w)
    incl = 2 * np.arccos(np.clip(np.sqrt(w**2 + z**2), 0.0, 1.0))

    def rms(v: np.ndarray) -> float:
        return math.degrees(math.sqrt(float(np.mean(v**2))))

    return rms(total), rms(head), rms(incl)


def _filter(rate_hz: float) -> OrientationFilter:
    # τ = 1 s, the default design, at this data rate (R per sample scales with the rate).
    axis = AngleKalmanParams.with_time_constant(1.0, 1.0 / rate_hz)
    return OrientationFilter(OrientationFilterParams(roll=axis, pitch=axis, yaw=axis))


@pytest.mark.parametrize(
    ("trial", "max_total_deg"),
    [
        # Published Madgwick (gain 0.12) totals: 3.57° (trial 10), 1.50° (trial 02).
        ("10_undisturbed_slow_translation_A", 4.5),
        ("02_undisturbed_slow_rotation_B", 2.5),
    ],
)
def test_kalman_attitude_on_real_imu_data(trial: str, max_total_deg: float) -> None:
    data = _load(trial)
    total, heading, inclination = _errors_deg(
        data, _estimate(data, _filter(float(data["rate_hz"][0])))
    )
    # Measured (decimated to 143 Hz): trial 10 3.6° total / 1.6° heading / 3.2° inclination.
    assert total < max_total_deg
    assert heading < total and inclination < total
    drift_total, _, _ = _errors_deg(data, _estimate(data, GyroIntegrator()))
    assert drift_total > 2 * total  # the gyro alone drifts away
