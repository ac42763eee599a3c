"""State kept across SIPs: continuous odometry from wrapping counters, and the sonar ring.

XPOS/YPOS carry only 15 meaningful bits and wrap (every 32.768 m for a p3at-sh), so a
position is only known by accumulating the change from SIP to SIP. The change is taken
as the shortest difference modulo 2**15; it agrees with the reference client's rule
(a jump beyond +-0x1000 is a wrap) whenever the robot moves less than 4096 units per SIP,
and tolerates jumps up to 16383 units. THPOS is absolute within one revolution; it is
unwrapped the same way to give a continuous heading as well.

Frame: the firmware's odometry frame (origin and x axis where it was last reset by
OPEN or SETO), x forward, heading CCW from +x, metres and radians.
"""

from __future__ import annotations

import numpy as np

from ...types import BoolArray, FloatArray, Pose2D, wrap_angle
from .packets import StandardSIP
from .units import ArcosParams, sonar_range_m

__all__ = ["OdometryTracker", "SonarBank", "sign_extend", "unwrap_delta"]

_POSITION_BITS = 15


def unwrap_delta(previous: int, current: int, modulus: int) -> int:
    """Shortest signed change from ``previous`` to ``current`` on a counter that wraps
    at ``modulus``: the result lies in ``[-modulus/2, modulus/2)``."""
    half = modulus // 2
    return (current - previous + half) % modulus - half


def sign_extend(value: int, bits: int) -> int:
    """The low ``bits`` of ``value`` read as a two's-complement number."""
    mask = (1 << bits) - 1
    value &= mask
    return value - (1 << bits) if value >> (bits - 1) else value


class OdometryTracker:
    """Continuous odometry pose from successive SIPs.

    The first SIP sets the start: its 15-bit XPOS/YPOS are read as signed
    (-16384..16383 units), i.e. the robot is assumed to be within 16 m (p3at-sh) of the
    firmware's origin, which holds right after OPEN or SETO. Call :meth:`reset` after
    sending SETO (the counters jump to zero, which must not be read as motion).
    """

    def __init__(self, params: ArcosParams) -> None:
        self._params = params
        self._last: tuple[int, int, int] | None = None
        self._x_units = 0
        self._y_units = 0
        self._th_units = 0

    def reset(self) -> None:
        """Forget the history: the next SIP starts the track again."""
        self._last = None

    @property
    def started(self) -> bool:
        return self._last is not None

    @property
    def x_units(self) -> int:
        """Continuous x in XPOS units (not wrapped)."""
        return self._x_units

    @property
    def y_units(self) -> int:
        return self._y_units

    @property
    def pose(self) -> Pose2D:
        """Current pose, heading wrapped to [-pi, pi). (0, 0, 0) before the first SIP."""
        scale_m = self._params.dist_conv_factor / 1000.0
        return Pose2D(
            self._x_units * scale_m,
            self._y_units * scale_m,
            wrap_angle(self.heading_unwrapped_rad),
        )

    @property
    def heading_unwrapped_rad(self) -> float:
        """Heading accumulated without wrapping (counts whole turns)."""
        return self._th_units * self._params.angle_conv_factor

    def update(self, sip: StandardSIP) -> Pose2D:
        """Advance with ``sip`` and return the new pose."""
        x, y = sip.xpos & 0x7FFF, sip.ypos & 0x7FFF
        per_rev = self._params.thpos_units_per_rev
        th = sip.thpos % per_rev
        if self._last is None:
            self._x_units = sign_extend(x, _POSITION_BITS)
            self._y_units = sign_extend(y, _POSITION_BITS)
            self._th_units = unwrap_delta(0, th, per_rev)
        else:
            last_x, last_y, last_th = self._last
            modulus = 1 << _POSITION_BITS
            self._x_units += unwrap_delta(last_x, x, modulus)
            self._y_units += unwrap_delta(last_y, y, modulus)
            self._th_units += unwrap_delta(last_th, th, per_rev)
        self._last = (x, y, th)
        return self.pose


class SonarBank:
    """Latest range of every sonar disc, updated reading by reading.

    A SIP carries only the discs fired since the previous SIP; the others keep their last
    value. ``fresh`` marks the discs measured by the latest SIP (matching
    :class:`core.types.Observation`). Before a disc's first reading its range is
    ``max_range_m`` ("no echo"). If a disc appears twice in a SIP the later reading wins;
    numbers beyond the fitted discs are ignored and counted in :attr:`ignored_readings`.
    """

    def __init__(self, params: ArcosParams, max_range_m: float) -> None:
        self._params = params
        self._ranges_m = np.full(params.sonar_count, max_range_m, dtype=np.float64)
        self._fresh = np.zeros(params.sonar_count, dtype=np.bool_)
        self.ignored_readings = 0

    @property
    def ranges_m(self) -> FloatArray:
        return self._ranges_m.copy()

    @property
    def fresh(self) -> BoolArray:
        return self._fresh.copy()

    def update(self, sip: StandardSIP) -> tuple[FloatArray, BoolArray]:
        """Apply the readings of ``sip``; return copies of (ranges in m, fresh mask)."""
        self._fresh[:] = False
        for reading in sip.sonar:
            if reading.number >= self._params.sonar_count:
                self.ignored_readings += 1
                continue
            self._ranges_m[reading.number] = sonar_range_m(reading.range, self._params)
            self._fresh[reading.number] = True
        return self.ranges_m, self.fresh
