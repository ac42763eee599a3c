"""The emulated firmware's motion controller: set-points, modes, ramps, watchdog halt.

State (robot frame, SI): actual forward speed ``speed_mps`` and yaw rate
``turn_rate_radps`` (counter-clockwise positive), ramped every control tick toward a
target. Translation is in velocity mode (VEL, VEL2) or position mode (MOVE: a remaining
distance, trapezoidal profile); rotation in velocity mode (RVEL, ROTATE, VEL2) or heading
mode (HEAD/DHEAD: a target heading in the odometry frame, trapezoidal profile). The newest
command for an axis replaces that axis's mode and target (``p3at-protocol.md`` section 4).

Ramps: the speed moves toward its target by at most the acceleration limit times ``dt``
when speeding up and the deceleration limit when slowing down; targets are clamped to the
current maximum speeds (SETV / SETRV). ``halted`` (motors off, watchdog expired) drives
the targets to zero without forgetting the set-points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...types import wrap_angle
from ..arcos import ArcosParams, Command, unpack_two_bytes

__all__ = ["ArcosMotion", "MotionLimits"]

# Position-mode targets count as reached within these tolerances.
_MOVE_DONE_M = 0.001
_HEAD_DONE_RAD = math.radians(0.5)


@dataclass(frozen=True, slots=True)
class MotionLimits:
    """Working limits, as the CONFIGpac reports them (the spec's suggested defaults)."""

    trans_vel_max_mps: float = 0.75
    rot_vel_max_radps: float = math.radians(100.0)
    trans_accel_mps2: float = 0.3
    trans_decel_mps2: float = 0.3
    rot_accel_radps2: float = math.radians(100.0)
    rot_decel_radps2: float = math.radians(100.0)


def _ramp(current: float, target: float, accel: float, decel: float, dt_s: float) -> float:
    speeding_up = abs(target) > abs(current) and (current == 0.0 or current * target > 0.0)
    limit = (accel if speeding_up else decel) * dt_s
    return current + max(-limit, min(limit, target - current))


def _profile(remaining: float, max_speed: float, decel: float) -> float:
    """Trapezoidal profile: the fastest speed from which ``decel`` still stops in time."""
    speed = min(max_speed, math.sqrt(2.0 * decel * abs(remaining)))
    return math.copysign(speed, remaining)


class ArcosMotion:
    """Set-points and actual velocities of the two axes; see the module docstring."""

    def __init__(self, limits: MotionLimits = MotionLimits()) -> None:
        self.trans_vel_max_mps = limits.trans_vel_max_mps
        self.rot_vel_max_radps = limits.rot_vel_max_radps
        self.trans_accel_mps2 = limits.trans_accel_mps2
        self.trans_decel_mps2 = limits.trans_decel_mps2
        self.rot_accel_radps2 = limits.rot_accel_radps2
        self.rot_decel_radps2 = limits.rot_decel_radps2
        self.speed_mps = 0.0
        self.turn_rate_radps = 0.0
        self.speed_set_mps = 0.0
        self.turn_set_radps = 0.0
        self.move_remaining_m: float | None = None  # position mode when not None
        self.heading_target_rad: float | None = None  # heading mode when not None

    # -- commands -----------------------------------------------------------------------

    def set_speed(self, speed_mps: float) -> None:
        self.speed_set_mps = speed_mps
        self.move_remaining_m = None

    def set_turn_rate(self, turn_rate_radps: float) -> None:
        self.turn_set_radps = turn_rate_radps
        self.heading_target_rad = None

    def move(self, distance_m: float) -> None:
        self.move_remaining_m = distance_m

    def head(self, heading_rad: float) -> None:
        self.heading_target_rad = wrap_angle(heading_rad)

    def command(self, number: int, value: int, params: ArcosParams) -> None:
        """VEL (mm/s), RVEL / ROTATE (deg/s), MOVE (mm) or VEL2 (wheel bytes) as sent."""
        if number == Command.VEL:
            self.set_speed(value / 1000.0)
        elif number in (Command.RVEL, Command.ROTATE):
            self.set_turn_rate(math.radians(value))
        elif number == Command.MOVE:
            self.move(value / 1000.0)
        elif number == Command.VEL2:  # high byte left, low byte right, Vel2Divisor units
            left, right = unpack_two_bytes(value)
            left_mm_s = left * params.vel2_divisor
            right_mm_s = right * params.vel2_divisor
            self.set_speed((left_mm_s + right_mm_s) / 2000.0)
            self.set_turn_rate((right_mm_s - left_mm_s) / 2.0 * params.diff_conv_factor)

    def set_limit(self, number: int, value: int) -> None:
        """SETV (mm/s), SETRV (deg/s), SETA / SETRA (+ accel, - decel; mm/s^2, deg/s^2)."""
        if number == Command.SETV and value > 0:
            self.trans_vel_max_mps = value / 1000.0
        elif number == Command.SETRV and value > 0:
            self.rot_vel_max_radps = math.radians(value)
        elif number == Command.SETA and value > 0:
            self.trans_accel_mps2 = value / 1000.0
        elif number == Command.SETA and value < 0:
            self.trans_decel_mps2 = -value / 1000.0
        elif number == Command.SETRA and value > 0:
            self.rot_accel_radps2 = math.radians(value)
        elif number == Command.SETRA and value < 0:
            self.rot_decel_radps2 = math.radians(-value)

    def stop(self) -> None:
        """STOP: both axes to zero velocity with the normal decelerations."""
        self.set_speed(0.0)
        self.set_turn_rate(0.0)

    def halt_now(self) -> None:
        """E_STOP / ENABLE 0: zero at once, set-points cleared."""
        self.stop()
        self.speed_mps = 0.0
        self.turn_rate_radps = 0.0

    @property
    def has_setpoint(self) -> bool:
        return (
            self.speed_set_mps != 0.0
            or self.turn_set_radps != 0.0
            or self.move_remaining_m is not None
            or self.heading_target_rad is not None
        )

    # -- one control tick ---------------------------------------------------------------

    def step(self, dt_s: float, heading_rad: float, halted: bool) -> None:
        """Advance the ramps by ``dt_s``; ``heading_rad`` is the odometry heading now."""
        if halted:
            speed_target, turn_target = 0.0, 0.0
        else:
            speed_target = self._speed_target()
            turn_target = self._turn_target(heading_rad)
        self.speed_mps = _ramp(
            self.speed_mps, speed_target, self.trans_accel_mps2, self.trans_decel_mps2, dt_s
        )
        self.turn_rate_radps = _ramp(
            self.turn_rate_radps, turn_target, self.rot_accel_radps2, self.rot_decel_radps2, dt_s
        )
        if halted:
            return
        if self.move_remaining_m is not None:
            self.move_remaining_m -= self.speed_mps * dt_s
            if abs(self.move_remaining_m) < _MOVE_DONE_M and abs(self.speed_mps) < 0.01:
                self.move_remaining_m = None
                self.speed_set_mps = 0.0

    def _speed_target(self) -> float:
        vmax = self.trans_vel_max_mps
        if self.move_remaining_m is not None:
            return _profile(self.move_remaining_m, vmax, self.trans_decel_mps2)
        return max(-vmax, min(vmax, self.speed_set_mps))

    def _turn_target(self, heading_rad: float) -> float:
        wmax = self.rot_vel_max_radps
        if self.heading_target_rad is not None:
            error = wrap_angle(self.heading_target_rad - heading_rad)
            if abs(error) < _HEAD_DONE_RAD and abs(self.turn_rate_radps) < math.radians(2.0):
                return 0.0
            return _profile(error, wmax, self.rot_decel_radps2)
        return max(-wmax, min(wmax, self.turn_set_radps))
