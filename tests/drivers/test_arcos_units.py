"""Conversion factors, SIP -> SI, SI -> raw helpers, odometry unwrapping and the sonar bank."""

from __future__ import annotations

import json
import math
from itertools import accumulate
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.drivers.arcos import (
    OdometryTracker,
    SonarBank,
    SonarReading,
    StandardSIP,
    arcos_subclasses,
    heading_units,
    load_arcos_params,
    position_units,
    range_units,
    rot_vel_units,
    sign_extend,
    sip_state,
    unwrap_delta,
    wheel_velocity_units,
)
from core.types import wrap_angle

SH = load_arcos_params("p3at-sh")
OLD = load_arcos_params("p3at")


def sip(xpos: int = 0, ypos: int = 0, thpos: int = 0, **fields: object) -> StandardSIP:
    return StandardSIP(xpos, ypos, thpos, 0, 0, 130, **fields)  # type: ignore[arg-type]


def test_built_in_factors_follow_the_subclass() -> None:
    assert SH.dist_conv_factor == 1.0 and OLD.dist_conv_factor == 0.465
    assert SH.thpos_units_per_rev == 4096
    assert math.isclose(SH.angle_conv_factor, 0.001534, abs_tol=1e-6)
    assert (SH.diff_conv_factor, SH.vel2_divisor, SH.sonar_count) == (0.0034, 20.0, 16)
    assert load_arcos_params(" P3AT-SH ") == SH
    assert load_arcos_params("p3at-sh-lms500") == SH
    assert {"p3at", "p3at-sh"} <= set(arcos_subclasses())


def test_unknown_subclass_says_what_is_known() -> None:
    with pytest.raises(ValueError, match=r"'amigo'.*p3at, p3at-sh"):
        load_arcos_params("amigo")


def test_factors_load_from_another_file(tmp_path: Path) -> None:
    entry = {
        "dist_conv_factor": 2.0, "angle_conv_factor": 0.01, "vel_conv_factor": 1.0,
        "range_conv_factor": 1.0, "diff_conv_factor": 0.005, "vel2_divisor": 4.0,
        "sonar_count": 8,
    }  # fmt: skip
    path = tmp_path / "params.json"
    path.write_text(json.dumps({"subclasses": {"testbot": entry}}))
    params = load_arcos_params("TestBot", path)
    assert (params.subclass, params.dist_conv_factor, params.sonar_count) == ("testbot", 2.0, 8)
    path.write_text(json.dumps({"subclasses": {"testbot": {**entry, "vel2_divisor": -1}}}))
    with pytest.raises(ValueError, match="vel2_divisor"):
        load_arcos_params("testbot", path)


def test_sip_state_converts_the_spec_example() -> None:
    raw = StandardSIP(
        1000, 0x7F06, 1024, 149, 251, 120, stall_bumpers=0x0201 | 0x0100 | 0x0004,
        control=-1024, flags=0x0021 | 0x0002, compass=45,
        sonar=(SonarReading(3, 1520), SonarReading(11, 2875)),
        battery_x10_dv=131, charge_state=0, rot_vel=100, temperature_c=-128,
    )  # fmt: skip
    state = sip_state(raw, SH)
    assert math.isclose(state.heading_rad, math.pi / 2)
    assert math.isclose(state.control_heading_rad, -math.pi / 2)
    assert (state.left_wheel_mps, state.right_wheel_mps) == (0.149, 0.251)
    assert math.isclose(state.speed_mps, 0.2)
    assert math.isclose(state.turn_rate_radps, math.radians(10.0))  # from ROTVEL
    assert state.battery_v == 13.1  # BATTERYX10 wins over the 8-bit BATTERY
    assert state.motors_enabled and state.stop_button and not state.e_stall
    assert state.sonar_arrays_enabled == (True, False, False, False)
    assert state.left_stalled and state.right_stalled
    assert (state.front_bumpers, state.rear_bumpers) == (0b1, 0b10)
    assert state.sonar_ranges_m == ((3, 1.52), (11, 2.875))
    assert state.compass_bearing_rad is not None
    assert math.isclose(state.compass_bearing_rad, math.radians(90.0))
    assert state.temperature_c is None  # -128 = not available


def test_sip_state_without_rotvel_uses_the_wheel_difference() -> None:
    state = sip_state(StandardSIP(0, 0, 0, 149, 251, 125), SH)
    assert math.isclose(state.turn_rate_radps, 51 * 0.0034)
    assert state.battery_v == 12.5 and state.compass_bearing_rad is None and not state.moving


@given(st.floats(-10.0, 10.0), st.floats(-2.0, 2.0), st.floats(-1.5, 1.5))
def test_si_helpers_invert_sip_state(heading_rad: float, speed_mps: float, turn: float) -> None:
    left, right = wheel_velocity_units(speed_mps, turn, SH)
    raw = StandardSIP(0, 0, heading_units(heading_rad, SH), left, right, 130)
    state = sip_state(raw, SH)
    half_unit = SH.angle_conv_factor / 2 + 1e-12
    assert abs(wrap_angle(state.heading_rad - heading_rad)) <= half_unit
    assert -2048 <= raw.thpos <= 2047
    assert math.isclose(state.speed_mps, speed_mps, abs_tol=0.001)
    # Wheel rounding (0.5 mm/s each) bounds the rate error: 0.5 * 0.0034 rad/s.
    assert math.isclose(state.turn_rate_radps, turn, abs_tol=0.0018)
    with_rotvel = sip_state(StandardSIP(0, 0, 0, left, right, 130, rot_vel=rot_vel_units(turn),
                                        battery_x10_dv=130, charge_state=0), SH)  # fmt: skip
    assert math.isclose(with_rotvel.turn_rate_radps, turn, abs_tol=math.radians(0.05) + 1e-12)


def test_heading_units_fold_into_one_revolution() -> None:
    assert heading_units(math.pi, SH) == -2048
    assert heading_units(-math.pi, SH) == -2048
    assert heading_units(1.5 * math.pi, SH) == -1024
    assert heading_units(4 * math.pi + 0.5 * math.pi, SH) == 1024
    assert range_units(1.52, SH) == 1520


def test_position_units_use_the_distance_factor() -> None:
    assert position_units(0.465, OLD) == 1000
    assert position_units(-0.001, SH) == 0x7FFF
    tracker = OdometryTracker(OLD)
    pose = tracker.update(sip(position_units(0.93, OLD), position_units(-0.465, OLD)))
    assert math.isclose(pose.x_m, 0.93) and math.isclose(pose.y_m, -0.465)


def aria_delta(previous: int, current: int) -> int:
    """The reference client's rule: a jump beyond +-0x1000 is a 15-bit wrap."""
    diff = (current & 0x7FFF) - (previous & 0x7FFF)
    if diff > 0x1000:
        diff -= 0x8000
    elif diff < -0x1000:
        diff += 0x8000
    return diff


@given(st.integers(0, 0x7FFF), st.integers(-0x1000, 0x1000))
def test_unwrap_agrees_with_the_reference_client_for_small_steps(start: int, step: int) -> None:
    current = (start + step) & 0x7FFF
    assert unwrap_delta(start, current, 0x8000) == step == aria_delta(start, current)


@given(st.integers(-(2**20), 2**20), st.integers(8, 17))
def test_sign_extend_and_unwrap_delta_properties(value: int, bits: int) -> None:
    extended = sign_extend(value, bits)
    assert -(1 << (bits - 1)) <= extended < (1 << (bits - 1))
    assert (extended - value) % (1 << bits) == 0
    assert unwrap_delta(0, value % (1 << bits), 1 << bits) == extended


@given(
    st.integers(-16384, 16383),
    st.integers(-16384, 16383),
    st.lists(st.tuples(st.integers(-4000, 4000), st.integers(-4000, 4000)), max_size=60),
    st.booleans(),
)
def test_odometry_unwraps_across_wrap_around(
    x0: int, y0: int, steps: list[tuple[int, int]], sixteen_bit_server: bool
) -> None:
    # A server may wrap at 15 or 16 bits; both are consistent modulo 0x8000.
    mask = 0xFFFF if sixteen_bit_server else 0x7FFF
    xs = list(accumulate((dx for dx, _ in steps), initial=x0))
    ys = list(accumulate((dy for _, dy in steps), initial=y0))
    tracker = OdometryTracker(SH)
    for x, y in zip(xs, ys, strict=True):
        pose = tracker.update(sip(x & mask, y & mask))
        assert (tracker.x_units, tracker.y_units) == (x, y)
    assert math.isclose(pose.x_m, xs[-1] / 1000.0) and math.isclose(pose.y_m, ys[-1] / 1000.0)


def test_driving_a_long_straight_line_wraps_several_times() -> None:
    tracker = OdometryTracker(SH)
    # 100 m at 1 m/s in 100 ms SIPs: XPOS wraps three times (every 32.768 m).
    for step in range(1001):
        pose = tracker.update(sip(position_units(step * 0.1, SH)))
    assert math.isclose(pose.x_m, 100.0)


def test_heading_unwraps_over_several_turns() -> None:
    tracker = OdometryTracker(SH)
    for step in [*range(0, 3 * 4096, 100), 3 * 4096]:
        tracker.update(sip(thpos=heading_units(step * SH.angle_conv_factor, SH)))
    assert math.isclose(tracker.heading_unwrapped_rad, 12288 * SH.angle_conv_factor)
    assert math.isclose(tracker.pose.heading_rad, wrap_angle(3 * 2 * math.pi), abs_tol=1e-9)


def test_reset_after_seto_does_not_count_the_jump_as_motion() -> None:
    tracker = OdometryTracker(SH)
    assert not tracker.started and tracker.pose.x_m == 0.0
    tracker.update(sip(5000, 3000))
    tracker.reset()
    pose = tracker.update(sip(0, 0))
    assert (pose.x_m, pose.y_m) == (0.0, 0.0)
    assert tracker.update(sip(100, 0)).x_m == 0.1


def test_sonar_bank_keeps_unseen_discs_and_marks_fresh_ones() -> None:
    bank = SonarBank(SH, max_range_m=5.0)
    assert np.all(bank.ranges_m == 5.0) and not bank.fresh.any()
    ranges, fresh = bank.update(sip(sonar=(SonarReading(0, 800), SonarReading(15, 1200))))
    assert ranges[0] == 0.8 and ranges[15] == 1.2 and ranges[1] == 5.0
    assert list(np.flatnonzero(fresh)) == [0, 15]
    # Next SIP: disc 0 keeps its range but is no longer fresh; duplicates: last wins.
    ranges, fresh = bank.update(sip(sonar=(SonarReading(3, 400), SonarReading(3, 450))))
    assert ranges[0] == 0.8 and ranges[3] == 0.45
    assert list(np.flatnonzero(fresh)) == [3]
    bank.update(sip(sonar=(SonarReading(16, 100), SonarReading(31, 100))))
    assert bank.ignored_readings == 2 and not bank.fresh.any()
    # Returned arrays are copies: callers cannot corrupt the bank.
    ranges[:] = 0.0
    assert bank.ranges_m[0] == 0.8
