"""The localiser end to end on synthetic IMU, encoder and RSSI data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.loc.ecompass import EulerAngles, body_readings, world_heading_to_ned_yaw
from core.loc.errors import ConfigurationError
from core.loc.localiser import (
    EncoderSample,
    Estimate,
    FusionLocaliser,
    ImuSample,
    LocaliserParams,
    LocInput,
)
from core.loc.position import StaticInitParams
from core.loc.rssi import rssi_expected_dbm
from core.loc.synthetic import thesis_access_points
from core.types import Pose2D, wrap_angle

from .imu_sim import DIP_RAD, FIELD_UT, G

APS = thesis_access_points()
DT = 0.05


def _drive(
    loc: FusionLocaliser,
    heading_rad: float,
    speed_mps: float,
    seconds: float,
    rng: np.random.Generator,
    start_xy: tuple[float, float] = (0.0, 0.0),
) -> tuple[list[Estimate], np.ndarray]:
    """A flat robot driving straight at ``heading_rad`` (world, CCW from east)."""
    accel, mag = body_readings(
        EulerAngles(0.0, 0.0, world_heading_to_ned_yaw(heading_rad)), G, FIELD_UT, DIP_RAD
    )
    estimates, truth = [], []
    direction = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    for k in range(round(seconds / DT)):
        xy = np.asarray(start_xy) + direction * speed_mps * (k + 1) * DT
        imu = ImuSample(
            tuple(accel + rng.normal(0.0, 0.1, 3)),
            tuple(rng.normal(0.0, 0.03, 3)),
            tuple(mag + rng.normal(0.0, 0.5, 3)),
        )
        wheel = speed_mps + rng.normal(0.0, 0.02)
        rssi = tuple((ap.name, rssi_expected_dbm(ap, *xy) + rng.normal(0.0, 3.0)) for ap in APS)
        estimates.append(loc.step(LocInput(DT, imu, EncoderSample(wheel, wheel), rssi)))
        truth.append(xy)
    return estimates, np.array(truth)


def test_driving_straight_recovers_heading_velocity_and_position() -> None:
    heading = math.radians(30.0)
    params = LocaliserParams(initial_pose=Pose2D(0.0, 0.0, heading))
    loc = FusionLocaliser(params, APS)
    estimates, truth = _drive(loc, heading, 0.5, 20.0, np.random.default_rng(0))
    last = estimates[-1]
    # The compass yaw (60° from north, clockwise) became the world heading 30° from east.
    assert last.yaw_rad == pytest.approx(math.radians(60.0), abs=math.radians(1.0))
    assert abs(wrap_angle(last.pose.heading_rad - heading)) < math.radians(1.0)
    assert last.velocity_mps == pytest.approx(
        (0.5 * math.cos(heading), 0.5 * math.sin(heading)), abs=0.05
    )
    # 10 m driven; the position rests on RSSI (R = 40 dB², CRLB of 400 readings ~0.75 m).
    assert math.dist((last.pose.x_m, last.pose.y_m), truth[-1]) < 1.2
    cov = np.array(last.position_cov_m2)
    assert np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0.0)
    assert abs(last.roll_rad) < math.radians(1.0) and abs(last.pitch_rad) < math.radians(1.0)
    assert last.yaw_var_rad2 > 0.0 and not last.initialising


def test_ukf_localiser_matches_the_ekf_one() -> None:
    heading = math.radians(-120.0)
    runs = {}
    for kind in ("ekf", "ukf"):
        params = LocaliserParams(filter=kind, initial_pose=Pose2D(2.0, 3.0, heading))
        loc = FusionLocaliser(params, APS)
        runs[kind], truth = _drive(loc, heading, 0.3, 10.0, np.random.default_rng(1), (2.0, 3.0))
    e, u = runs["ekf"][-1], runs["ukf"][-1]
    assert math.dist((e.pose.x_m, e.pose.y_m), (u.pose.x_m, u.pose.y_m)) < 0.05
    assert math.dist((e.pose.x_m, e.pose.y_m), truth[-1]) < 1.0


def test_static_initialisation_phase_is_reported_then_ends() -> None:
    params = LocaliserParams(
        static_init=StaticInitParams(duration_s=2.0, method="least_squares"),
        initial_pose=Pose2D(0.0, 0.0, 0.0),
    )
    loc = FusionLocaliser(params, APS)
    estimates, truth = _drive(loc, 0.0, 0.0, 4.0, np.random.default_rng(2), (6.0, -4.0))
    flags = [e.initialising for e in estimates]
    assert all(flags[:39]) and not any(flags[40:])
    assert loc.static_init is not None and loc.static_init.result_xy is not None
    # From a start 7 m off, 2 s of averaged RSSI land within a few metres.
    assert math.dist(loc.static_init.result_xy, truth[0]) < 3.0


def test_unknown_access_points_are_skipped_and_counted() -> None:
    loc = FusionLocaliser(LocaliserParams(), APS)
    est = loc.step(LocInput(DT, rssi=(("ap1", -40.0), ("cafe", -60.0), ("ap2", -41.0))))
    assert loc.unknown_rssi == 1
    assert est.time_s == pytest.approx(DT)
    assert math.isnan(est.yaw_rad)  # no IMU yet: attitude unknown, heading the initial one
    assert est.pose.heading_rad == 0.0


def test_bad_inputs_are_refused() -> None:
    loc = FusionLocaliser(LocaliserParams(), APS)
    with pytest.raises(ConfigurationError, match="dt_s"):
        loc.step(LocInput(-0.1))
    with pytest.raises(ConfigurationError, match="left_mps and right_mps"):
        EncoderSample(left_mps=0.2)
    assert EncoderSample(0.2, 0.4).body_velocity() == pytest.approx((0.3, 0.0))
    assert EncoderSample(forward_mps=0.5, lateral_mps=0.1).body_velocity() == (0.5, 0.1)
