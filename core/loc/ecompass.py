"""Tilt-compensated electronic compass in NED (thesis 4.4.2.1, eqs 4.47-4.54).

Frames and conventions
----------------------
* Earth frame NED: x north, y east, z down. Body frame FRD: x forward, y right, z down.
* Euler angles in the thesis's order and names: roll ψ about body x, pitch θ about y, yaw φ
  about z (here ``roll_rad``, ``pitch_rad``, ``yaw_rad``). ``rotation_ned_to_body`` is the
  passive rotation R_x(ψ) R_y(θ) R_z(φ) of eqs 4.48-4.50, mapping a vector's NED coordinates to
  its body coordinates. Yaw is the heading of body x from magnetic north, clockwise seen from
  above; ``ned_yaw_to_world_heading`` turns it into the world heading of the rest of the project
  (x east, y north, counter-clockwise from east) at this one place.
* Accelerometer vector ``accel`` (m/s²): the gravity vector minus the linear acceleration, in
  body FRD, so that it reads +g on z when the body is flat and at rest (eq 4.47). A sensor that
  reports the specific force in a forward-left-up frame (Android, most IMUs) maps to it as
  ``(-f_x, f_y, f_z)``.
* Magnetometer ``mag`` (any unit, µT in this project), body FRD, hard-iron offset removed.
  The Earth field in NED is B (cos δ, 0, sin δ) with δ the dip angle (eq 4.51).
* Gyro ``gyro_body`` (rad/s), body FRD, right-handed rates (p, q, r).

Ranges: roll in [-π, π], pitch in [-π/2, π/2], yaw in [-π, π]. The Arduino reference code
computes yaw as ``-atan2(-Bfy, Bfx)``, which is ``atan2(Bfy, Bfx)``: the same as eq 4.54 with
atan2, the form used here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.types import FloatArray, wrap_angle

__all__ = [
    "EulerAngles",
    "body_readings",
    "ecompass",
    "euler_rates",
    "linear_accel_world",
    "ned_yaw_to_world_heading",
    "roll_pitch_from_accel",
    "rotation_ned_to_body",
    "world_heading_to_ned_yaw",
    "yaw_from_mag",
]

# Below this |cos(pitch)| the Euler-rate transform is clamped: the ZYX angles are singular at
# pitch ±90° (gimbal lock) and a robot never gets there; the clamp only keeps numbers finite.
_MIN_COS_PITCH = 1e-6


@dataclass(frozen=True, slots=True)
class EulerAngles:
    """Roll ψ, pitch θ, yaw φ in radians (NED, body FRD)."""

    roll_rad: float
    pitch_rad: float
    yaw_rad: float


def _vec3(v: FloatArray | tuple[float, float, float]) -> FloatArray:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"expected a 3-vector, got shape {a.shape}")
    return a


def rotation_ned_to_body(roll_rad: float, pitch_rad: float, yaw_rad: float) -> FloatArray:
    """R = R_x(ψ) R_y(θ) R_z(φ) (eqs 4.48-4.50): body coordinates = R @ NED coordinates."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    r_x = np.array([[1.0, 0.0, 0.0], [0.0, cr, sr], [0.0, -sr, cr]])
    r_y = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
    r_z = np.array([[cy, sy, 0.0], [-sy, cy, 0.0], [0.0, 0.0, 1.0]])
    rotation: FloatArray = r_x @ r_y @ r_z
    return rotation


def body_readings(
    angles: EulerAngles, gravity_mps2: float, field_ut: float, dip_rad: float
) -> tuple[FloatArray, FloatArray]:
    """Ideal (accel, mag) in body FRD for a body at rest with the given attitude.

    Eq 4.47: accel = R (0, 0, g); eq 4.51: mag = R (B cos δ, 0, B sin δ).
    """
    rotation = rotation_ned_to_body(angles.roll_rad, angles.pitch_rad, angles.yaw_rad)
    gravity_ned = np.array([0.0, 0.0, gravity_mps2])
    field_ned = field_ut * np.array([math.cos(dip_rad), 0.0, math.sin(dip_rad)])
    accel: FloatArray = rotation @ gravity_ned
    mag: FloatArray = rotation @ field_ned
    return accel, mag


def roll_pitch_from_accel(accel: FloatArray | tuple[float, float, float]) -> tuple[float, float]:
    """Roll ψ = atan2(g_y, g_z) (4.52); pitch θ = atan(-g_x / (g_y sin ψ + g_z cos ψ)) (4.53)."""
    g_x, g_y, g_z = _vec3(accel)
    roll = math.atan2(g_y, g_z)
    # With ψ from 4.52 the denominator equals sqrt(g_y² + g_z²) >= 0, so atan2 is atan with
    # the vertical case (denominator 0) handled.
    pitch = math.atan2(-g_x, g_y * math.sin(roll) + g_z * math.cos(roll))
    return roll, pitch


def yaw_from_mag(
    mag: FloatArray | tuple[float, float, float], roll_rad: float, pitch_rad: float
) -> float:
    """Yaw φ (eq 4.54, atan2 form).

    φ = atan2(m_z sin ψ - m_y cos ψ, m_x cos θ + m_y sin θ sin ψ + m_z sin θ cos ψ).
    """
    m_x, m_y, m_z = _vec3(mag)
    sr, cr = math.sin(roll_rad), math.cos(roll_rad)
    sp, cp = math.sin(pitch_rad), math.cos(pitch_rad)
    b_fy = m_z * sr - m_y * cr
    b_fx = m_x * cp + m_y * sp * sr + m_z * sp * cr
    return math.atan2(b_fy, b_fx)


def ecompass(
    accel: FloatArray | tuple[float, float, float], mag: FloatArray | tuple[float, float, float]
) -> EulerAngles:
    """Roll and pitch from the accelerometer, then tilt-compensated yaw from the magnetometer."""
    roll, pitch = roll_pitch_from_accel(accel)
    return EulerAngles(roll, pitch, yaw_from_mag(mag, roll, pitch))


def euler_rates(
    roll_rad: float, pitch_rad: float, gyro_body: FloatArray | tuple[float, float, float]
) -> tuple[float, float, float]:
    """Body rates (p, q, r) to Euler-angle rates (ψ', θ', φ') for the ZYX angles above.

    ψ' = p + (q sin ψ + r cos ψ) tan θ;  θ' = q cos ψ - r sin ψ;  φ' = (q sin ψ + r cos ψ) / cos θ.
    """
    p, q, r = _vec3(gyro_body)
    sr, cr = math.sin(roll_rad), math.cos(roll_rad)
    cp = math.cos(pitch_rad)
    if abs(cp) < _MIN_COS_PITCH:
        cp = math.copysign(_MIN_COS_PITCH, cp)
    sp = math.sin(pitch_rad)
    q_r = q * sr + r * cr
    return p + q_r * sp / cp, q * cr - r * sr, q_r / cp


def ned_yaw_to_world_heading(yaw_rad: float, declination_rad: float = 0.0) -> float:
    """World heading (CCW from east) of a body whose NED yaw from magnetic north is ``yaw_rad``.

    ``declination_rad`` is the angle of magnetic north east of true north (positive east).
    """
    return wrap_angle(math.pi / 2.0 - (yaw_rad + declination_rad))


def world_heading_to_ned_yaw(heading_rad: float, declination_rad: float = 0.0) -> float:
    """Inverse of :func:`ned_yaw_to_world_heading`."""
    return wrap_angle(math.pi / 2.0 - heading_rad - declination_rad)


def linear_accel_world(
    accel: FloatArray | tuple[float, float, float],
    angles: EulerAngles,
    gravity_mps2: float,
) -> tuple[float, float]:
    """Horizontal linear acceleration (a_east, a_north) in the world frame (x east, y north).

    With the reading convention above, accel = R (g_ned - a_ned), hence
    a_ned = g_ned - Rᵀ accel; the yaw must be the true-north yaw for the result to be in the
    world frame.
    """
    rotation = rotation_ned_to_body(angles.roll_rad, angles.pitch_rad, angles.yaw_rad)
    a_ned = np.array([0.0, 0.0, gravity_mps2]) - rotation.T @ _vec3(accel)
    return float(a_ned[1]), float(a_ned[0])
