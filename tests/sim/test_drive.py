"""Drive models: limits and slew rates, skid steer on the spot, the car's turning circle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.robots import RobotSpec
from core.sim import SimConfig, Simulator
from core.sim.drive import DriveModel
from core.types import Command, Pose2D
from tests.sim.conftest import open_map


def _fit_circle(xy: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle through points: (centre x, centre y, radius)."""
    x, y = xy[:, 0], xy[:, 1]
    a = np.column_stack((x, y, np.ones_like(x)))
    b = x * x + y * y
    (p, q, r), *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = p / 2.0, q / 2.0
    return cx, cy, math.sqrt(r + cx * cx + cy * cy)


def test_skid_speed_slews_at_the_acceleration_limit(p3at: RobotSpec) -> None:
    drive = DriveModel(p3at)
    drive.set_command(Command(0.5, 0.0))
    drive.advance(0.1)
    assert drive.speed_mps == pytest.approx(p3at.max_accel_mps2 * 0.1)
    for _ in range(20):
        drive.advance(0.1)
    assert drive.speed_mps == pytest.approx(0.5)


def test_skid_command_is_clamped_to_the_spec_limits(p3at: RobotSpec) -> None:
    drive = DriveModel(p3at)
    drive.set_command(Command(9.0, -9.0))
    for _ in range(200):
        drive.advance(0.05)
    assert drive.speed_mps == pytest.approx(p3at.max_speed_mps)
    assert drive.turn_rate_radps == pytest.approx(-p3at.max_turn_rate_radps)
    assert drive.steering_rad == 0.0


def test_car_steering_from_turn_rate_override_clamp_and_standstill(car: RobotSpec) -> None:
    drive = DriveModel(car)
    drive.set_command(Command(0.5, 0.5))
    assert drive.steering_rad == pytest.approx(math.atan(0.5 * car.wheelbase_m / 0.5))
    drive.set_command(Command(0.5, 0.5, steering_rad=-0.1))
    assert drive.steering_rad == pytest.approx(-0.1)
    drive.set_command(Command(0.5, 0.0, steering_rad=2.0))
    assert drive.steering_rad == pytest.approx(car.max_steering_rad)
    drive.set_command(Command(0.0, 1.0))
    assert drive.steering_rad == 0.0
    # Reversing with a positive yaw rate steers right so the body still turns left.
    drive.set_command(Command(-0.5, 0.5))
    assert drive.steering_rad < 0.0


def test_skid_turns_on_the_spot(p3at: RobotSpec) -> None:
    sim = Simulator(open_map(), p3at, Pose2D(1.0, -2.0, 0.5))
    headings = []
    for _ in range(30):
        sim.step(Command(0.0, 1.0), 0.1)
        headings.append(sim.pose.heading_rad)
    pose = sim.pose
    assert math.hypot(pose.x_m - 1.0, pose.y_m + 2.0) < 1e-3
    unwrapped = np.unwrap(headings)
    # Steady state (after the yaw-rate ramp): exactly the commanded rate.
    assert unwrapped[29] - unwrapped[19] == pytest.approx(1.0, abs=1e-4)
    assert sim.turn_rate_radps == pytest.approx(1.0, abs=1e-6)
    assert sim.speed_mps == pytest.approx(0.0, abs=1e-6)


def test_skid_straight_line_at_commanded_speed(p3at: RobotSpec) -> None:
    sim = Simulator(open_map(), p3at, Pose2D(-3.0, 0.0, math.pi / 2))
    for _ in range(20):
        sim.step(Command(0.4, 0.0), 0.1)
    y_before = sim.pose.y_m
    sim.step(Command(0.4, 0.0), 1.0)
    assert sim.pose.y_m - y_before == pytest.approx(0.4, abs=1e-6)
    assert sim.pose.x_m == pytest.approx(-3.0, abs=1e-6)
    assert sim.speed_mps == pytest.approx(0.4, abs=1e-6)


@pytest.mark.parametrize("steering_rad", [0.15, 0.3, -0.45])
def test_car_rear_axle_turning_radius_is_wheelbase_over_tan_steering(
    car: RobotSpec, steering_rad: float
) -> None:
    sim = Simulator(open_map(), car, Pose2D(0.0, -2.0, 0.0), SimConfig(physics_dt_s=0.02))
    expected = car.wheelbase_m / math.tan(abs(steering_rad))
    lap_s = 2 * math.pi * expected / 0.5
    points = []
    for k in range(int((lap_s + 1.0) / 0.1)):
        sim.step(Command(0.5, 0.0, steering_rad=steering_rad), 0.1)
        if k >= 10:  # past the speed ramp
            points.append((sim.pose.x_m, sim.pose.y_m))
    _, cy, radius = _fit_circle(np.array(points))
    assert radius == pytest.approx(expected, rel=0.01)
    # Turning left puts the centre on the left of the start heading (north of y = -2).
    assert (cy > -2.0) == (steering_rad > 0.0)
    assert sim.steering_rad == pytest.approx(steering_rad)
    yaw_rate = 0.5 * math.tan(steering_rad) / car.wheelbase_m
    assert sim.turn_rate_radps == pytest.approx(yaw_rate, rel=1e-3)


def test_car_turn_rate_command_becomes_that_yaw_rate(car: RobotSpec) -> None:
    sim = Simulator(open_map(), car, Pose2D(0.0, 0.0, 0.0))
    for _ in range(20):
        sim.step(Command(0.5, 0.4), 0.1)
    assert sim.steering_rad == pytest.approx(math.atan(0.4 * car.wheelbase_m / 0.5))
    assert sim.turn_rate_radps == pytest.approx(0.4, rel=1e-3)


def test_car_body_centre_lies_ahead_of_the_reported_rear_axle(car: RobotSpec) -> None:
    sim = Simulator(open_map(), car, Pose2D(2.0, 1.0, math.pi / 2))
    snap = sim.snapshot()
    xs = [p[0] for p in snap.footprint]
    ys = [p[1] for p in snap.footprint]
    assert sum(xs) / 4 == pytest.approx(2.0)
    assert sum(ys) / 4 == pytest.approx(1.0 + car.body_offset_m)
    assert (snap.pose.x_m, snap.pose.y_m) == pytest.approx((2.0, 1.0))
    assert snap.pose.heading_rad == pytest.approx(math.pi / 2)


def test_non_finite_commands_do_not_move_the_wheels(p3at: RobotSpec, car: RobotSpec) -> None:
    for spec in (p3at, car):
        drive = DriveModel(spec)
        drive.set_command(Command(math.nan, math.inf, steering_rad=math.nan))
        for _ in range(10):
            drive.advance(0.1)
        assert drive.speed_mps == 0.0
        assert drive.turn_rate_radps == 0.0
        assert drive.steering_rad == 0.0


def test_step_rejects_negative_durations_and_carries_remainders(p3at: RobotSpec) -> None:
    sim = Simulator(open_map(), p3at, Pose2D(0.0, 0.0, 0.0), SimConfig(physics_dt_s=0.03))
    with pytest.raises(ValueError, match="duration"):
        sim.step(Command.stop(), -0.1)
    for _ in range(10):
        sim.step(Command.stop(), 0.1)  # 0.1 s is 3.33 substeps: remainders add up
    assert sim.time_s == pytest.approx(0.99)
    sim.step(Command.stop(), 0.01)  # 1.01 s asked: still 33 substeps
    assert sim.time_s == pytest.approx(0.99)
    sim.step(Command.stop(), 0.02)  # 1.03 s asked: 34 substeps
    assert sim.time_s == pytest.approx(1.02)
