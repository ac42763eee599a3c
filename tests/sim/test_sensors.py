"""Sensor models: rates, quantisation, noise statistics against their parameters, frames."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.loc.ecompass import ecompass, ned_yaw_to_world_heading
from core.maps.model import AccessPoint, Obstacle
from core.robots import load_robot
from core.sim.sensors import (
    ImuParams,
    RssiParams,
    SensorParams,
    SensorSuite,
    TrueMotion,
    sensor_params_from_dict,
    walls_crossed,
)
from core.types import Pose2D

P3AT = load_robot("p3at")
AP = AccessPoint("ap", 10.0, 0.0, p0_dbm=-30.0, gamma=2.5, sigma_db=2.0)


def _motion(t: float, pose: Pose2D, v: float = 0.0, w: float = 0.0) -> TrueMotion:
    return TrueMotion(t, pose, v, w, v, w)


def _suite(params: SensorParams | None = None, seed: int = 0, **kw: object) -> SensorSuite:
    return SensorSuite(P3AT, params or SensorParams(), np.random.default_rng(seed), **kw)  # type: ignore[arg-type]


def test_each_sensor_reports_at_its_own_rate() -> None:
    suite = _suite(access_points=[AP])
    counts = {"encoders": 0, "imu": 0, "rssi": 0}
    for k in range(501):  # 10 s polled every 20 ms, t = 0 included
        frame = suite.poll(_motion(0.02 * k, Pose2D(0.0, 0.0)))
        counts["encoders"] += frame.encoders is not None
        counts["imu"] += frame.imu is not None
        counts["rssi"] += frame.rssi is not None
    assert counts == {"encoders": 101, "imu": 501, "rssi": 21}


def test_encoders_count_whole_ticks_of_each_wheel() -> None:
    suite = _suite()
    tick_m = 2.0 * math.pi * P3AT.wheel_radius_m / 2000
    assert suite.tick_m == pytest.approx(tick_m)
    v, w, dt = 0.4, 0.5, 0.02
    last = None
    for k in range(251):
        frame = suite.poll(_motion(dt * k, Pose2D(0.0, 0.0), v, w))
        if frame.encoders is not None:
            last = frame.encoders
    assert last is not None
    t = 250 * dt
    left_m = (v - w * P3AT.track_m / 2) * t
    right_m = (v + w * P3AT.track_m / 2) * t
    assert last.left_ticks == math.floor(left_m / tick_m + 1e-9)
    assert last.right_ticks == math.floor(right_m / tick_m + 1e-9)
    assert last.right_ticks > last.left_ticks  # a left turn runs the right wheel faster


def test_imu_at_rest_matches_its_noise_and_bias_parameters() -> None:
    params = SensorParams()
    suite = _suite(params, seed=3)
    heading = math.radians(30.0)
    acc, gyr, mag = [], [], []
    for k in range(4000):
        imu = suite.poll(_motion(0.02 * k, Pose2D(1.0, 2.0, heading))).imu
        assert imu is not None
        acc.append(imu.accel_mps2)
        gyr.append(imu.gyro_radps)
        mag.append(imu.mag_ut)
    a, g, m = np.array(acc), np.array(gyr), np.array(mag)
    p = params.imu
    expected_acc = np.array(p.accel_bias_mps2) + np.array([0.0, 0.0, p.gravity_mps2])
    assert np.allclose(a.mean(axis=0), expected_acc, atol=0.01)
    assert np.allclose(a.std(axis=0), p.accel_sigma_mps2, rtol=0.06)
    assert np.allclose(g.mean(axis=0), p.gyro_bias_radps, atol=0.002)
    assert np.allclose(g.std(axis=0), p.gyro_sigma_radps, rtol=0.06)
    assert np.allclose(m.std(axis=0), p.mag_sigma_ut, rtol=0.06)
    field = m.mean(axis=0) - np.array(p.hard_iron_ut)
    assert np.linalg.norm(field) == pytest.approx(p.field_ut, abs=0.05)
    # The e-compass on the mean readings gives back the true heading.
    angles = ecompass(a.mean(axis=0) - p.accel_bias_mps2, field)
    assert ned_yaw_to_world_heading(angles.yaw_rad) == pytest.approx(heading, abs=0.01)
    assert abs(angles.roll_rad) < 1e-3 and abs(angles.pitch_rad) < 1e-3


def test_imu_reads_turn_rate_and_centripetal_force_in_frd() -> None:
    suite = _suite(SensorParams(imu=ImuParams.noiseless()))
    v, w, dt = 0.5, 0.4, 0.02
    readings = []
    for k in range(100):  # a CCW circle: the true pose follows it exactly
        t = dt * k
        heading = w * t
        pose = Pose2D(v / w * math.sin(heading), v / w * (1 - math.cos(heading)), heading)
        imu = suite.poll(_motion(t, pose, v, w)).imu
        assert imu is not None
        readings.append(imu)
    last = readings[-1]
    assert last.gyro_radps == pytest.approx((0.0, 0.0, -w))  # CCW from above is -r in FRD
    # Centripetal acceleration v w to the left (-y in FRD); the reading is g - a: +v w on y.
    assert last.accel_mps2[1] == pytest.approx(v * w, rel=0.02)
    assert abs(last.accel_mps2[0]) < 1e-2
    assert last.accel_mps2[2] == pytest.approx(9.80665)


def test_rssi_follows_the_log_distance_model_and_walls_attenuate() -> None:
    wall = Obstacle("polyline", ((5.0, -3.0), (5.0, 3.0)), thickness_m=0.2)
    walled = _suite(
        SensorParams(rssi=RssiParams(rate_hz=50.0, wall_attenuation_db=6.0)),
        seed=1,
        access_points=[AP],
        obstacles=[wall],
    )
    free = _suite(SensorParams(rssi=RssiParams(rate_hz=50.0)), seed=1, access_points=[AP])
    pose = Pose2D(0.0, 0.0)
    a, b = [], []
    for k in range(3000):
        fa, fb = free.poll(_motion(0.02 * k, pose)), walled.poll(_motion(0.02 * k, pose))
        assert fa.rssi is not None and fb.rssi is not None
        a.append(fa.rssi.dbm[0][1])
        b.append(fb.rssi.dbm[0][1])
    expected = AP.p0_dbm - 10 * AP.gamma * math.log10(10.0)
    assert np.mean(a) == pytest.approx(expected, abs=0.12)
    assert np.std(a) == pytest.approx(AP.sigma_db, rel=0.05)
    # Same seed, same noise: the wall takes exactly its attenuation off every reading.
    assert np.allclose(np.array(a) - np.array(b), 6.0)


def test_streams_are_seeded_and_independent_of_other_rates() -> None:
    def imu_series(params: SensorParams, seed: int) -> list[tuple[float, float, float]]:
        suite = _suite(params, seed=seed, access_points=[AP])
        out = []
        for k in range(50):
            imu = suite.poll(_motion(0.02 * k, Pose2D(0.0, 0.0))).imu
            assert imu is not None
            out.append(imu.accel_mps2)
        return out

    base = SensorParams()
    faster_rssi = replace(base, rssi=RssiParams(rate_hz=25.0))
    assert imu_series(base, 7) == imu_series(base, 7)
    assert imu_series(base, 7) == imu_series(faster_rssi, 7)
    assert imu_series(base, 7) != imu_series(base, 8)


def test_walls_crossed_counts_each_obstacle_on_the_line_of_sight() -> None:
    box = Obstacle("polygon", ((2.0, -1.0), (3.0, -1.0), (3.0, 1.0), (2.0, 1.0)))
    disc = Obstacle("circle", ((6.0, 0.2),), radius_m=0.5)
    line = Obstacle("polyline", ((8.0, -1.0), (8.0, 1.0)))
    obstacles = [box, disc, line]
    assert walls_crossed(obstacles, (0.0, 0.0), (10.0, 0.0)) == 3
    assert walls_crossed(obstacles, (0.0, 5.0), (10.0, 5.0)) == 0
    assert walls_crossed(obstacles, (0.0, 0.0), (4.0, 0.0)) == 1


def test_parameters_from_plain_data() -> None:
    params = sensor_params_from_dict({"imu": {"rate_hz": 100.0, "field_ut": 48.0}})
    assert params.imu.rate_hz == 100.0 and params.imu.field_ut == 48.0
    assert params.encoders == SensorParams().encoders
    with pytest.raises(ValueError, match="unknown field"):
        sensor_params_from_dict({"imu": {"rate": 100.0}})
    with pytest.raises(ValueError, match="rate_hz"):
        RssiParams(rate_hz=0.0)


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(st.floats(-5, 12), st.floats(-5, 5)),
    st.tuples(st.floats(-5, 12), st.floats(-5, 5)),
)
def test_walls_crossed_does_not_depend_on_the_direction(
    a: tuple[float, float], b: tuple[float, float]
) -> None:
    box = Obstacle("polygon", ((2.0, -1.0), (3.0, -1.0), (3.0, 1.0), (2.0, 1.0)))
    disc = Obstacle("circle", ((6.0, 0.2),), radius_m=0.5)
    line = Obstacle("polyline", ((8.0, -1.0), (8.0, 1.0)))
    obstacles = [box, disc, line]
    n = walls_crossed(obstacles, a, b)
    assert n == walls_crossed(obstacles, b, a)
    assert 0 <= n <= 3
