"""Per-axis Kalman filters on the e-compass: static convergence, turns with gyro bias, wrap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.loc.ecompass import euler_rates
from core.loc.orientation import (
    AngleKalman,
    AngleKalmanParams,
    AttitudeEstimator,
    ComplementaryFilter,
    GyroIntegrator,
    OrientationFilter,
    OrientationFilterParams,
    angle_kf_predict,
    angle_kf_update,
)
from core.types import wrap_angle

from .imu_sim import imu_samples

DT = 0.02  # the phone streamed every 20 ms


def _run(
    estimator: AttitudeEstimator, accel: np.ndarray, gyro: np.ndarray, mag: np.ndarray
) -> np.ndarray:
    out = np.empty((accel.shape[0], 3))
    for k in range(accel.shape[0]):
        e = estimator.step(DT, accel[k], gyro[k], mag[k])
        out[k] = (e.roll_rad, e.pitch_rad, e.yaw_rad)
    return out


def _wrapped_error(est: np.ndarray, truth: np.ndarray) -> np.ndarray:
    err: np.ndarray = (est - truth + math.pi) % (2 * math.pi) - math.pi
    return err


def test_static_attitude_converges_and_beats_the_raw_compass() -> None:
    rng = np.random.default_rng(1)
    n = 3000  # 60 s
    truth = np.tile([0.3, -0.2, 2.0], (n, 1))
    bias = (0.01, -0.02, 0.015)
    accel, gyro, mag = imu_samples(truth, np.zeros((n, 3)), rng, gyro_bias=bias)
    filt = OrientationFilter()
    est = np.empty((n, 3))
    compass = np.empty((n, 3))
    for k in range(n):
        e = filt.step(DT, accel[k], gyro[k], mag[k])
        est[k] = (e.roll_rad, e.pitch_rad, e.yaw_rad)
        compass[k] = (e.compass.roll_rad, e.compass.pitch_rad, e.compass.yaw_rad)
    tail = slice(n // 2, n)
    err = _wrapped_error(est[tail], truth[tail])
    assert np.max(np.abs(err)) < math.radians(1.0)
    # The filter is far less noisy than the compass it is fed.
    kf_std = err.std(axis=0)
    compass_std = _wrapped_error(compass[tail], truth[tail]).std(axis=0)
    assert np.all(kf_std < 0.5 * compass_std)
    # The biases it learned are the gyro biases seen as Euler-angle rates.
    expected_bias = euler_rates(0.3, -0.2, bias)
    assert e.bias_radps == pytest.approx(expected_bias, abs=3e-3)
    assert all(v > 0.0 for v in (e.roll_var_rad2, e.pitch_var_rad2, e.yaw_var_rad2))


def _turn(n: int, yaw_rate: float, roll: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * DT
    angles = np.column_stack(
        [np.full(n, roll), np.zeros(n), [wrap_angle(1.0 + yaw_rate * tk) for tk in t]]
    )
    rates = np.tile([0.0, 0.0, yaw_rate], (n, 1))
    return angles, rates


def test_constant_rate_turn_with_gyro_bias_across_the_wrap() -> None:
    rng = np.random.default_rng(2)
    n = 2000  # 40 s at 0.5 rad/s: twenty radians, crossing ±180° three times
    truth, rates = _turn(n, 0.5)
    accel, gyro, mag = imu_samples(truth, rates, rng, gyro_bias=(0.0, 0.0, 0.05))
    kf = OrientationFilter()
    est_kf = _run(kf, accel, gyro, mag)
    est_gyro = _run(GyroIntegrator(), accel, gyro, mag)
    est_comp = _run(ComplementaryFilter(time_constant_s=1.0), accel, gyro, mag)
    tail = slice(n // 2, n)
    rms = {
        name: float(np.sqrt(np.mean(_wrapped_error(e[tail, 2], truth[tail, 2]) ** 2)))
        for name, e in (("kf", est_kf), ("gyro", est_gyro), ("comp", est_comp))
    }
    assert rms["kf"] < math.radians(1.0)
    assert kf.yaw.bias_radps == pytest.approx(0.05, abs=0.01)
    # Gyro-only integration drifts by bias x time; the complementary filter lags by bias x τ.
    assert rms["gyro"] > 10 * rms["kf"]
    assert rms["comp"] > 2 * rms["kf"]


def test_euler_rates_beat_raw_body_rates_when_tilted() -> None:
    # A weaving turn (yaw rate 0.6 sin(0.5 t)) while rolled 25°: the body rates are not the
    # Euler-angle rates, and because they keep changing the bias state cannot absorb it.
    rng = np.random.default_rng(3)
    n = 2000
    t = np.arange(n) * DT
    roll = math.radians(25.0)
    yaw = 1.0 + 1.2 * (1.0 - np.cos(0.5 * t))
    truth = np.column_stack([np.full(n, roll), np.zeros(n), [wrap_angle(v) for v in yaw]])
    rates = np.column_stack([np.zeros(n), np.zeros(n), 0.6 * np.sin(0.5 * t)])
    accel, gyro, mag = imu_samples(truth, rates, rng)
    euler = _run(OrientationFilter(OrientationFilterParams(rate_input="euler")), accel, gyro, mag)
    body = _run(OrientationFilter(OrientationFilterParams(rate_input="body")), accel, gyro, mag)
    tail = slice(n // 4, n)

    def rms(e: np.ndarray) -> float:
        return float(np.sqrt(np.mean(_wrapped_error(e[tail], truth[tail]) ** 2)))

    assert rms(euler) < 0.5 * rms(body)


def test_thesis_literal_filter_tracks_a_turn_with_resets_at_the_wrap() -> None:
    rng = np.random.default_rng(4)
    n = 2000
    truth, rates = _turn(n, 0.5)
    accel, gyro, mag = imu_samples(truth, rates, rng)
    params = OrientationFilterParams.thesis(r_deg2=0.6)
    assert params.yaw.q_scaling == "per_step" and params.yaw.p0_angle_rad2 == 0.0
    est = _run(OrientationFilter(params), accel, gyro, mag)
    err = _wrapped_error(est[200:, 2], truth[200:, 2])
    assert float(np.sqrt(np.mean(err**2))) < math.radians(3.0)


def test_reset_mode_reseeds_when_the_measurement_jumps_across_180() -> None:
    kf = AngleKalman(AngleKalmanParams(wrap="reset"), angle_rad=math.radians(175.0))
    kf.step(DT, 0.0, math.radians(-178.0))
    assert kf.angle_rad == pytest.approx(math.radians(-178.0))
    wrapped = AngleKalman(AngleKalmanParams(wrap="innovation"), angle_rad=math.radians(175.0))
    wrapped.step(DT, 0.0, math.radians(-178.0))
    # The wrapped innovation is +7°, so the estimate moves through 180°, not back across 0°.
    assert abs(wrapped.angle_rad) > math.radians(175.0)
    assert wrapped.last_innovation == pytest.approx(math.radians(7.0))


def test_q_per_second_makes_the_filter_rate_independent() -> None:
    per_s = AngleKalman(AngleKalmanParams(q_angle=1e-3, q_bias=1e-5))
    np.testing.assert_allclose(per_s.process_noise(0.5), np.diag([5e-4, 5e-6]))
    per_step = AngleKalman(AngleKalmanParams(q_angle=1e-3, q_bias=1e-5, q_scaling="per_step"))
    np.testing.assert_allclose(per_step.process_noise(0.5), np.diag([1e-3, 1e-5]))


def test_class_step_equals_the_pure_equations_and_keeps_p_psd() -> None:
    params = AngleKalmanParams()
    kf = AngleKalman(params, angle_rad=0.1)
    x, P = kf.x.copy(), kf.P.copy()
    rng = np.random.default_rng(5)
    for _ in range(500):
        rate, z = rng.normal(0.0, 0.3), rng.normal(0.1, 0.05)
        kf.step(DT, rate, z)
        x, P = angle_kf_predict(x, P, DT, rate, kf.process_noise(DT))
        x, P, _, _ = angle_kf_update(x, P, z, params.r_rad2)
        np.testing.assert_allclose(kf.x, x, atol=1e-12)
        np.testing.assert_allclose(kf.P, P, atol=1e-15)
        assert np.allclose(kf.P, kf.P.T) and np.all(np.linalg.eigvalsh(kf.P) > 0.0)


def test_process_model_signs() -> None:
    # x = [angle, bias]: the angle moves by (rate - bias) T.
    x, _ = angle_kf_predict(np.array([1.0, 0.2]), np.zeros((2, 2)), 0.5, 1.0, np.zeros((2, 2)))
    np.testing.assert_allclose(x, [1.0 + 0.5 * (1.0 - 0.2), 0.2])
