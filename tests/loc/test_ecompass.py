"""E-compass: angles recovered from gravity and field rotated into the body frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from core.loc.ecompass import (
    EulerAngles,
    body_readings,
    ecompass,
    euler_rates,
    linear_accel_world,
    ned_yaw_to_world_heading,
    roll_pitch_from_accel,
    rotation_ned_to_body,
    world_heading_to_ned_yaw,
)
from core.types import wrap_angle

G = 9.80665
roll_st = st.floats(-math.pi + 1e-3, math.pi - 1e-3)
pitch_st = st.floats(-1.4, 1.4)  # away from ±90°, where yaw and roll are undefined
yaw_st = st.floats(-math.pi + 1e-3, math.pi - 1e-3)


def _independent_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """NED → body from scipy: the body is yawed, then pitched, then rolled (intrinsic ZYX)."""
    matrix: np.ndarray = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix().T
    return matrix


@settings(max_examples=200, deadline=None)
@given(roll=roll_st, pitch=pitch_st, yaw=yaw_st)
def test_rotation_matrix_is_the_zyx_aerospace_rotation(
    roll: float, pitch: float, yaw: float
) -> None:
    np.testing.assert_allclose(
        rotation_ned_to_body(roll, pitch, yaw), _independent_rotation(roll, pitch, yaw), atol=1e-12
    )


@settings(max_examples=300, deadline=None)
@given(
    roll=roll_st,
    pitch=pitch_st,
    yaw=yaw_st,
    field_ut=st.floats(15.0, 65.0),
    dip=st.floats(-1.2, 1.2),
)
def test_compass_recovers_euler_angles(
    roll: float, pitch: float, yaw: float, field_ut: float, dip: float
) -> None:
    # Build the NED gravity and field, rotate into the body with the independent rotation.
    rotation = _independent_rotation(roll, pitch, yaw)
    accel = rotation @ np.array([0.0, 0.0, G])
    mag = rotation @ (field_ut * np.array([math.cos(dip), 0.0, math.sin(dip)]))
    angles = ecompass(accel, mag)
    assert abs(wrap_angle(angles.roll_rad - roll)) < 1e-9
    assert abs(angles.pitch_rad - pitch) < 1e-9
    assert abs(wrap_angle(angles.yaw_rad - yaw)) < 1e-9


def test_body_readings_flat_and_facing_north() -> None:
    accel, mag = body_readings(EulerAngles(0.0, 0.0, 0.0), G, 25.0, 0.0)
    np.testing.assert_allclose(accel, [0.0, 0.0, G], atol=1e-12)  # +g on z when flat
    np.testing.assert_allclose(mag, [25.0, 0.0, 0.0], atol=1e-12)
    # Facing east (yaw +90°, clockwise from north) the field lies to the body's left (-y).
    _, mag_east = body_readings(EulerAngles(0.0, 0.0, math.pi / 2), G, 25.0, 0.0)
    np.testing.assert_allclose(mag_east, [0.0, -25.0, 0.0], atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(ax=st.floats(-5.0, 5.0), ay=st.floats(-5.0, 5.0), az=st.floats(3.0, 15.0))
def test_pitch_formula_equals_the_arduino_restricted_form(ax: float, ay: float, az: float) -> None:
    # Eq 4.53 with roll from 4.52 equals atan(-a_x / sqrt(a_y² + a_z²)) of the Arduino code.
    _, pitch = roll_pitch_from_accel((ax, ay, az))
    assert pitch == pytest.approx(math.atan(-ax / math.hypot(ay, az)), abs=1e-12)


def _skew_to_vector(m: np.ndarray) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


@settings(max_examples=100, deadline=None)
@given(
    roll=roll_st,
    pitch=st.floats(-1.3, 1.3),
    yaw=yaw_st,
    rates=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
)
def test_euler_rates_match_the_rotation_kinematics(
    roll: float, pitch: float, yaw: float, rates: tuple[float, float, float]
) -> None:
    # Move the Euler angles at the given rates, measure the body rate from the change of the
    # rotation matrix (C' = -[ω×] C), and convert it back.
    h = 1e-6
    angles = np.array([roll, pitch, yaw])
    c_minus = rotation_ned_to_body(*(angles - h * np.array(rates)))
    c_plus = rotation_ned_to_body(*(angles + h * np.array(rates)))
    c = rotation_ned_to_body(*angles)
    c_dot = (c_plus - c_minus) / (2 * h)
    omega_body = _skew_to_vector(-c_dot @ c.T)
    recovered = euler_rates(roll, pitch, omega_body)
    np.testing.assert_allclose(recovered, rates, atol=1e-6)


def test_euler_rates_level_are_the_body_rates() -> None:
    assert euler_rates(0.0, 0.0, (0.1, -0.2, 0.3)) == pytest.approx((0.1, -0.2, 0.3))


@pytest.mark.parametrize(
    ("yaw_ned", "heading_world"),
    [(0.0, math.pi / 2), (math.pi / 2, 0.0), (math.pi, -math.pi / 2), (-math.pi / 2, -math.pi)],
)
def test_ned_yaw_to_world_heading(yaw_ned: float, heading_world: float) -> None:
    # North is +y (heading 90°), east is +x (heading 0°), yaw grows clockwise.
    assert wrap_angle(ned_yaw_to_world_heading(yaw_ned) - heading_world) == pytest.approx(0.0)
    assert wrap_angle(world_heading_to_ned_yaw(heading_world) - yaw_ned) == pytest.approx(0.0)


def test_declination_shifts_heading() -> None:
    # Magnetic north 10° east of true north: a compass yaw of 0 means 10° east of north.
    assert ned_yaw_to_world_heading(0.0, math.radians(10.0)) == pytest.approx(math.radians(80.0))


def test_linear_accel_world_from_a_tilted_accelerating_body() -> None:
    # Body yawed to face east (world +x), pitched 5°, accelerating 0.5 m/s² east, 0.2 north.
    angles = EulerAngles(0.02, math.radians(5.0), math.pi / 2)
    a_ned = np.array([0.2, 0.5, 0.0])
    accel = rotation_ned_to_body(angles.roll_rad, angles.pitch_rad, angles.yaw_rad) @ (
        np.array([0.0, 0.0, G]) - a_ned
    )
    a_east, a_north = linear_accel_world(accel, angles, G)
    assert a_east == pytest.approx(0.5, abs=1e-12)
    assert a_north == pytest.approx(0.2, abs=1e-12)
