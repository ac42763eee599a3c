"""The phone as the hub (core/drivers/hub/phone.py): the page's messages, the clock
mapping, the units and axes, bad messages and a phone gone silent."""

from __future__ import annotations

import json
import math

import pytest

from core.drivers.errors import DecodeError
from core.drivers.hub.phone import (
    ClockMap,
    PhoneHub,
    PhoneParams,
    decode_phone_message,
    to_body,
)
from core.drivers.p3at_types import LinkState
from core.loc.ecompass import roll_pitch_from_accel, yaw_from_mag

G = 9.80665


def message(**fields: object) -> str:
    body: dict[str, object] = {
        "type": "imu",
        "t_ms": 1000.0,
        "accel_mps2": [0.0, 0.0, G],
        "rotation_rate_dps": [0.0, 0.0, 0.0],
        "mag_ut": None,
        "heading_deg": None,
    }
    body.update(fields)
    return json.dumps(body)


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_sample_parses_in_browser_units() -> None:
    m = decode_phone_message(message(rotation_rate_dps=[10, -2.5, 3], heading_deg=90))
    assert m.t_ms == 1000.0 and m.accel_mps2 == (0.0, 0.0, G)
    assert m.rotation_rate_dps == (10.0, -2.5, 3.0)
    assert m.mag_ut is None and m.heading_deg == 90.0


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("not json", "not JSON"),
        ('{"type": "ping"}', "type"),
        ("[1, 2]", "type"),
        (message(t_ms="soon"), "t_ms"),
        (message(t_ms=None), "t_ms"),
        (message(accel_mps2=[1, 2]), "accel_mps2"),
        (message(accel_mps2=[1, 2, True]), "accel_mps2"),
        (message(rotation_rate_dps=None), "rotation_rate_dps"),
        (message(mag_ut=[1, "x", 3]), "mag_ut"),
        (message(heading_deg=1e300), "heading_deg"),
        ('{"type": "imu", "t_ms": NaN}', "t_ms"),
        ("x" * 2000, "at most"),
    ],
)
def test_bad_messages_name_the_field(text: str, field: str) -> None:
    with pytest.raises(DecodeError, match=field):
        decode_phone_message(text)


def test_binary_is_refused() -> None:
    with pytest.raises(DecodeError, match="binary"):
        decode_phone_message(b"\x00\x01")


def test_flat_at_rest_reads_plus_g_down_and_no_turn() -> None:
    s = to_body(decode_phone_message(message(heading_deg=0)), 1000, PhoneParams())
    assert s.accel_mps2 == pytest.approx((0.0, 0.0, G))
    assert s.gyro_radps == pytest.approx((0.0, 0.0, 0.0))
    assert roll_pitch_from_accel(s.accel_mps2) == pytest.approx((0.0, 0.0))


def test_axes_follow_the_mounting() -> None:
    """Flat, screen up, top to the robot's front: device y is forward, x right, z up."""
    # Nose up (the top rises): the specific force (up) gains a part along the top, +y_device.
    pitch = math.radians(10.0)
    f = [0.0, G * math.sin(pitch), G * math.cos(pitch)]
    s = to_body(decode_phone_message(message(accel_mps2=f, heading_deg=0)), 0, PhoneParams())
    roll_b, pitch_b = roll_pitch_from_accel(s.accel_mps2)
    assert roll_b == pytest.approx(0.0, abs=1e-9)
    assert pitch_b == pytest.approx(pitch)  # NED pitch: nose up is positive
    # Right side down (the phone rolls to the right): f gains -x_device.
    f = [-G * math.sin(pitch), 0.0, G * math.cos(pitch)]
    s = to_body(decode_phone_message(message(accel_mps2=f, heading_deg=0)), 0, PhoneParams())
    assert roll_pitch_from_accel(s.accel_mps2)[0] == pytest.approx(pitch)  # right wing down


def test_rates_in_degrees_become_body_radians() -> None:
    """alpha (about the screen's normal, CCW seen from above) is a left turn: -r in FRD;
    beta (about device x = body y) is pitch rate q, gamma (about device y = body x) roll p."""
    m = decode_phone_message(message(rotation_rate_dps=[90.0, 30.0, -45.0], heading_deg=0))
    p, q, r = to_body(m, 0, PhoneParams()).gyro_radps
    assert (p, q, r) == pytest.approx((math.radians(-45.0), math.radians(30.0), -math.pi / 2))


def test_magnetometer_rotates_and_a_heading_becomes_a_field() -> None:
    m = decode_phone_message(message(mag_ut=[5.0, 20.0, -40.0]))
    assert to_body(m, 0, PhoneParams()).mag_ut == pytest.approx((20.0, 5.0, 40.0))
    for heading in (0.0, 45.0, 170.0, 300.0):
        s = to_body(decode_phone_message(message(heading_deg=heading)), 0, PhoneParams())
        yaw = yaw_from_mag(s.mag_ut, 0.0, 0.0)
        assert math.remainder(yaw - math.radians(heading), math.tau) == pytest.approx(0.0)
        assert math.dist(s.mag_ut, (0, 0, 0)) == pytest.approx(PhoneParams().field_ut)


def test_clock_offset_is_the_minimum_over_the_window() -> None:
    clock = ClockMap(window_s=2.0)
    # Phone 1000 s ahead; delays 30, 5, 50 ms: the least delay wins.
    assert clock.observe(1000.0, 0.030) == pytest.approx(-999.970)
    assert clock.observe(1000.1, 0.105) == pytest.approx(-999.995)
    assert clock.observe(1000.2, 0.250) == pytest.approx(-999.995)
    # After the window the old minimum ages out and the newer ones count.
    assert clock.observe(1002.5, 2.540) == pytest.approx(-999.960)
    clock.reset()
    assert clock.offset_s is None


def test_samples_are_stamped_in_server_time() -> None:
    now = FakeClock()
    hub = PhoneHub(now=now)
    for i, delay in enumerate((0.040, 0.010, 0.060)):
        phone_ms = 5_000_000.0 + 20.0 * i
        now.t = 100.0 + 0.020 * i + delay
        hub.feed(message(t_ms=phone_ms, heading_deg=0), now.t)
    reading = hub.read()
    assert reading.state is LinkState.CONNECTED and len(reading.imu) == 3
    stamps = [t.hub_time_s for t in reading.imu]
    # Offset after the second sample is the 10 ms one: stamps are phone time + that offset.
    assert stamps[2] - stamps[1] == pytest.approx(0.020)
    assert stamps[2] == pytest.approx(100.0 + 0.040 + 0.010)
    assert hub.read().imu == ()  # each sample is read once


def test_without_compass_the_gyro_holds_the_heading() -> None:
    now = FakeClock()
    hub = PhoneHub(now=now)
    for i in range(51):  # 1 s turning left at 90 deg/s
        hub.feed(message(t_ms=20.0 * i, rotation_rate_dps=[90.0, 0, 0]), 100.0 + 0.02 * i)
    last = hub.read().imu[-1].sample
    yaw = yaw_from_mag(last.mag_ut, 0.0, 0.0)
    assert math.degrees(yaw) == pytest.approx(-90.0, abs=0.1)  # NED yaw: left is negative


def test_a_bad_message_is_counted_and_a_silent_phone_is_lost() -> None:
    now = FakeClock()
    hub = PhoneHub(PhoneParams(silence_timeout_s=1.5), now=now)
    assert hub.state is LinkState.DISCONNECTED
    with pytest.raises(DecodeError):
        hub.feed("garbage", now.t)
    hub.feed(message(), now.t)
    assert hub.state is LinkState.CONNECTED
    now.t += 1.4
    assert hub.state is LinkState.CONNECTED
    now.t += 0.2
    reading = hub.read()
    assert reading.state is LinkState.LOST and "silent" in reading.reason
    assert reading.bad_lines == 1
    hub.feed(message(t_ms=3000.0), now.t)
    assert hub.state is LinkState.CONNECTED
    hub.close()
    assert hub.state is LinkState.CLOSED
