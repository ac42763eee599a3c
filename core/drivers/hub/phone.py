"""A phone as the sensor hub: the ``/phone`` page's messages in, hub readings out (sans I/O).

The console's ``/phone`` page (``serve --backend p3at --hub phone``) sends one JSON text
message per motion sample over the websocket ``/phone/ws``::

    {"type": "imu", "t_ms": 1734516000123.4,
     "accel_mps2": [x, y, z],              DeviceMotionEvent.accelerationIncludingGravity
     "rotation_rate_dps": [alpha, beta, gamma],         DeviceMotionEvent.rotationRate
     "mag_ut": [x, y, z] | null,           Generic Sensor API Magnetometer, when there is one
     "heading_deg": h | null}              compass heading: clockwise from magnetic north

``t_ms`` is the phone's clock (``performance.timeOrigin + event.timeStamp``, ms). Browser
units and the W3C device frame: x to the screen's right, y to its top, z out of the screen;
accelerationIncludingGravity is the specific force (+g on z when the phone lies screen up);
``rotationRate`` is in deg/s, alpha about z, beta about x, gamma about y, right-handed.

Mounting assumption: the phone lies flat on the robot, screen up, its top towards the
robot's front. Then body FRD (x forward, y right, z down; :mod:`.protocol`) is
``x_b = y_d, y_b = x_d, z_b = -z_d`` (:data:`DEVICE_TO_BODY`, a proper rotation), and:

- accel (the hub's convention, gravity minus linear acceleration, +g on z at rest) is
  ``-R f_d`` with f_d the specific force;
- gyro (rad/s) is ``R (beta, gamma, alpha) * pi/180``;
- magnetometer (µT) is ``R m_d`` when the page has a magnetometer; else, with a compass
  heading, the ideal field of :attr:`PhoneParams.field_ut` / :attr:`PhoneParams.dip_rad` at
  that heading and the accelerometer's roll and pitch (:func:`core.loc.ecompass.body_readings`);
  with neither, the same at the heading integrated from the gyro since the first sample
  (the compass then says what the gyro says: the heading drifts as the gyro does).

Clock: :class:`ClockMap` keeps ``offset = min(server receive time - phone time)`` over the
last :attr:`PhoneParams.clock_window_s`; the minimum is the message that waited least on the
way, so a late message does not move the estimate. Samples are stamped in server time
(``phone time + offset``, ``time.monotonic`` seconds).

:class:`PhoneHub` is what :class:`core.drivers.backend.P3ATRobot` holds as its ``hub``: the
websocket route feeds it (:meth:`PhoneHub.feed`), the control loop reads it
(:meth:`PhoneHub.read`, a :class:`~.client.HubReading` like the serial hub's). No message for
:attr:`PhoneParams.silence_timeout_s` (the serial hub's timeout) makes the link ``lost``.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from core.loc.ecompass import EulerAngles, body_readings, roll_pitch_from_accel

from ..errors import DecodeError
from ..p3at_types import LinkState
from .client import HubReading, TimedImu
from .protocol import ImuSample

__all__ = [
    "DEVICE_TO_BODY",
    "MAX_PHONE_MESSAGE_CHARS",
    "PHONE_HUB_URL",
    "ClockMap",
    "PhoneHub",
    "PhoneMessage",
    "PhoneParams",
    "decode_phone_message",
    "to_body",
]

_log = logging.getLogger(__name__)

PHONE_HUB_URL = "phone"
"""The ``--hub`` value that makes the ``/phone`` page the robot's hub."""
MAX_PHONE_MESSAGE_CHARS = 1024
"""Longer messages are refused unread (a sample is about 200 characters)."""
_MAX_ABS = 1e6  # no sensor of a phone reads beyond this in any of its units
_MAX_T_MS = 1e15  # epoch milliseconds until the year 33658

Vec3 = tuple[float, float, float]

DEVICE_TO_BODY: tuple[Vec3, Vec3, Vec3] = ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0))
"""R_body_device for a phone flat, screen up, top towards the robot's front (rows: body x,
y, z in device coordinates)."""


@dataclass(frozen=True, slots=True)
class PhoneParams:
    """The phone hub's settings: timeouts and the clock window in s, the nominal Earth field
    (µT, dip in rad) used to turn a compass heading into a magnetometer reading."""

    silence_timeout_s: float = 1.5
    clock_window_s: float = 10.0
    field_ut: float = 50.0
    dip_rad: float = math.radians(60.0)
    gravity_mps2: float = 9.80665
    max_buffered_samples: int = 1000


@dataclass(frozen=True, slots=True)
class PhoneMessage:
    """One sample as the page sent it: browser units, device frame (module docstring)."""

    t_ms: float
    accel_mps2: Vec3
    rotation_rate_dps: Vec3  # alpha (about z), beta (about x), gamma (about y)
    mag_ut: Vec3 | None
    heading_deg: float | None


def _vector(msg: dict[str, object], key: str, *, optional: bool) -> Vec3 | None:
    value = msg.get(key)
    if value is None and optional:
        return None
    if not isinstance(value, list) or len(value) != 3:
        raise DecodeError(f"{key}: expected a list of three numbers, got {_short(value)}")
    return (_number(value[0], key), _number(value[1], key), _number(value[2], key))


def _number(value: object, key: str, limit: float = _MAX_ABS) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DecodeError(f"{key}: expected a number, got {_short(value)}")
    number = float(value)
    if not math.isfinite(number) or abs(number) > limit:
        raise DecodeError(f"{key}: {number} is not a finite number within ±{limit:g}")
    return number


def _short(value: object) -> str:
    text = json.dumps(value) if isinstance(value, str | int | float | list | None) else "?"
    return text if len(text) <= 40 else text[:37] + "..."


def decode_phone_message(text: str | bytes) -> PhoneMessage:
    """Parse one message of the page; raises :class:`DecodeError` naming the field."""
    if not isinstance(text, str):
        raise DecodeError("binary message: the phone sends JSON text")
    if len(text) > MAX_PHONE_MESSAGE_CHARS:
        raise DecodeError(f"message of {len(text)} characters: at most {MAX_PHONE_MESSAGE_CHARS}")
    try:
        msg = json.loads(text)
    except (ValueError, RecursionError):
        raise DecodeError("not JSON: send one JSON object per message") from None
    if not isinstance(msg, dict) or msg.get("type") != "imu":
        raise DecodeError('type: expected {"type": "imu", ...}')
    t_ms = _number(msg.get("t_ms"), "t_ms", _MAX_T_MS)
    accel = _vector(msg, "accel_mps2", optional=False)
    rate = _vector(msg, "rotation_rate_dps", optional=False)
    assert accel is not None and rate is not None
    heading = msg.get("heading_deg")
    return PhoneMessage(
        t_ms=t_ms,
        accel_mps2=accel,
        rotation_rate_dps=rate,
        mag_ut=_vector(msg, "mag_ut", optional=True),
        heading_deg=None if heading is None else _number(heading, "heading_deg"),
    )


def _rotate(v: Vec3) -> Vec3:
    r = DEVICE_TO_BODY
    return (
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    )


def to_body(
    message: PhoneMessage, t_ms: int, params: PhoneParams, gyro_yaw_rad: float | None = None
) -> ImuSample:
    """The sample in the hub's units and body FRD (module docstring). ``gyro_yaw_rad``: the
    heading to synthesise the magnetometer at when the message has neither a magnetometer
    nor a compass heading (NED yaw, rad)."""
    fx, fy, fz = _rotate(message.accel_mps2)
    accel = (-fx, -fy, -fz)
    alpha, beta, gamma = message.rotation_rate_dps
    gyro = _rotate((math.radians(beta), math.radians(gamma), math.radians(alpha)))
    if message.mag_ut is not None:
        mag = _rotate(message.mag_ut)
    else:
        roll, pitch = roll_pitch_from_accel(accel)
        if message.heading_deg is not None:
            yaw = math.radians(message.heading_deg)
        else:
            yaw = gyro_yaw_rad if gyro_yaw_rad is not None else 0.0
        _, field_body = body_readings(
            EulerAngles(roll, pitch, yaw), params.gravity_mps2, params.field_ut, params.dip_rad
        )
        mag = (float(field_body[0]), float(field_body[1]), float(field_body[2]))
    return ImuSample(t_ms, accel, gyro, mag)


@dataclass(slots=True)
class ClockMap:
    """Phone time -> server time: offset = min(receive - sent) over the last ``window_s``."""

    window_s: float
    _offsets: deque[tuple[float, float]] = field(default_factory=deque)

    def observe(self, phone_s: float, receive_s: float) -> float:
        """Take one message's times (s); the current offset (server - phone, s)."""
        offset = receive_s - phone_s
        # Keep a deque whose offsets increase: a newer, smaller offset makes older larger
        # ones useless (the minimum over any later window is never one of them).
        while self._offsets and self._offsets[-1][1] >= offset:
            self._offsets.pop()
        self._offsets.append((receive_s, offset))
        while self._offsets[0][0] < receive_s - self.window_s:
            self._offsets.popleft()
        return self._offsets[0][1]

    @property
    def offset_s(self) -> float | None:
        return self._offsets[0][1] if self._offsets else None

    def reset(self) -> None:
        self._offsets.clear()


@dataclass(frozen=True, slots=True)
class _PhoneConfig:
    url: str = PHONE_HUB_URL


class PhoneHub:
    """The phone's samples as a hub (module docstring). Thread-safe: the websocket's event
    loop feeds, the control thread reads."""

    def __init__(
        self, params: PhoneParams | None = None, *, now: Callable[[], float] = time.monotonic
    ) -> None:
        self.params = params or PhoneParams()
        self.config = _PhoneConfig()
        self._now = now
        self._lock = threading.Lock()
        self._clock = ClockMap(self.params.clock_window_s)
        self._imu: deque[TimedImu] = deque(maxlen=self.params.max_buffered_samples)
        self._last_rx_s: float | None = None
        self._last_phone_s: float | None = None
        self._gyro_yaw_rad = 0.0
        self._bad = 0
        self._closed = False
        self.samples = 0
        #: How much longer than the fastest message of the window the newest one took (s).
        self.last_delay_s = 0.0

    def feed(self, text: str | bytes, receive_s: float | None = None) -> None:
        """One message of the page; raises :class:`DecodeError` (counted) when it is bad."""
        now = self._now() if receive_s is None else receive_s
        try:
            message = decode_phone_message(text)
        except DecodeError:
            with self._lock:
                self._bad += 1
            raise
        phone_s = message.t_ms / 1000.0
        with self._lock:
            if self._closed:
                return
            offset = self._clock.observe(phone_s, now)
            self.last_delay_s = (now - phone_s) - offset
            if self._last_phone_s is not None and message.mag_ut is None:
                dt = max(0.0, phone_s - self._last_phone_s)
                # NED yaw rate is body z's (flat phone); integrate for the no-compass case.
                self._gyro_yaw_rad += -math.radians(message.rotation_rate_dps[0]) * dt
            self._last_phone_s = phone_s
            self._last_rx_s = now
            t_ms = int(message.t_ms) % (1 << 32)
            sample = to_body(message, t_ms, self.params, self._gyro_yaw_rad)
            self._imu.append(TimedImu(phone_s + offset, now, sample))
            self.samples += 1

    def _state(self, now: float) -> tuple[LinkState, str]:
        if self._closed:
            return LinkState.CLOSED, "closed"
        if self._last_rx_s is None:
            return LinkState.DISCONNECTED, "no phone yet: open /phone on the robot's phone"
        silent = now - self._last_rx_s
        if silent > self.params.silence_timeout_s:
            return LinkState.LOST, f"phone silent for {silent:.1f} s"
        return LinkState.CONNECTED, ""

    def read(self) -> HubReading:
        """Samples since the previous read and the link state (as :class:`~.client.HubClient`)."""
        with self._lock:
            imu = tuple(self._imu)
            self._imu.clear()
            state, reason = self._state(self._now())
            return HubReading(
                imu=imu, rssi={}, status=None, state=state, reason=reason, bad_lines=self._bad
            )

    @property
    def state(self) -> LinkState:
        with self._lock:
            return self._state(self._now())[0]

    @property
    def clock_offset_s(self) -> float | None:
        with self._lock:
            return self._clock.offset_s

    def disconnected(self) -> None:
        """The page's websocket closed: the next phone may have another clock."""
        with self._lock:
            self._clock.reset()
            self._last_phone_s = None
        _log.info("phone hub: the page disconnected after %d samples", self.samples)

    def close(self) -> None:
        with self._lock:
            self._closed = True
