"""Attitude from accelerometer, gyro and magnetometer: one Kalman filter per axis (thesis 4.4.2.2).

Per axis the state is x = [α, b]ᵀ: α the angle (rad), b the gyro bias on that axis's rate
(rad/s). With sample time T and gyro rate ω (rad/s):

    x_k = F x_{k-1} + B ω_{k-1} + w,   F = [[1, -T], [0, 1]],  B = [T, 0]ᵀ     (4.55)
    z_k = H x_k + v,                   H = [1, 0]                             (4.56)

with z the e-compass angle (:mod:`core.loc.ecompass`: NED, body FRD; roll ψ, pitch θ, yaw φ).
Q = diag(q_α, q_b) is given per second and multiplied by T (the filter then behaves the same at
any rate) unless ``q_scaling="per_step"``. The thesis's values, Q = diag(0.01, 0.02) per step,
R = 0.01 or 0.6 and P0 = 0, are in degrees (its Arduino code works in degrees);
:meth:`AngleKalmanParams.thesis` converts them to radians. The innovation is wrapped to ±π, so
yaw passes ±180° without a jump; ``wrap="reset"`` instead re-seeds the filter with the
measurement when the two sit on opposite sides of ±90°, as the Arduino code does. R is fixed or
tuned online by :class:`core.loc.adaptive_r.FuzzyAdaptiveR`.

:class:`OrientationFilter` runs three of them. Its gyro input is the Euler-angle rate
(:func:`core.loc.ecompass.euler_rates` of the body rates at the current roll and pitch: the
fixed design), or the raw body rates p, q, r as the thesis does (``rate_input="body"``, exact
only when level). :class:`GyroIntegrator` and :class:`ComplementaryFilter` have the same
``step(dt_s, accel, gyro, mag)`` for comparison (thesis fig. 4.17).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from core.loc.adaptive_r import FuzzyAdaptiveR, FuzzyAdaptiveRParams
from core.loc.ecompass import EulerAngles, euler_rates, roll_pitch_from_accel, yaw_from_mag
from core.types import FloatArray, wrap_angle

__all__ = [
    "AngleKalman",
    "AngleKalmanParams",
    "AttitudeEstimator",
    "ComplementaryFilter",
    "GyroIntegrator",
    "OrientationEstimate",
    "OrientationFilter",
    "OrientationFilterParams",
    "angle_kf_predict",
    "angle_kf_update",
]

QScaling = Literal["per_second", "per_step"]
Vec3 = FloatArray | tuple[float, float, float]
_DEG2 = (math.pi / 180.0) ** 2


@dataclass(frozen=True, slots=True)
class AngleKalmanParams:
    """Noises of one axis: q_angle in rad² and q_bias in (rad/s)², per second or per step;
    r_rad2 per sample (rad²); initial covariance; wrap handling; optional adaptive R.

    With Q per second, the filter's steady-state time constant is about
    τ = sqrt(R T / q_angle): R is per sample, so the same smoothing at a higher rate needs a
    larger R (:meth:`with_time_constant`). The defaults give τ = 1 s at T = 20 ms (the
    phone's rate): R = 5e-3 rad² (σ = 4°) is far above the compass's white noise (about 0.6°
    for the thesis's phone at rest) because what corrupts it on a moving robot, linear
    acceleration and magnetic disturbance, is correlated over seconds, and a filter that took
    it for white noise would follow it.
    """

    q_angle: float = 1e-4
    q_bias: float = 1e-8
    q_scaling: QScaling = "per_second"
    r_rad2: float = 5e-3
    p0_angle_rad2: float = 1e-2
    p0_bias: float = 1e-3
    wrap: Literal["innovation", "reset"] = "innovation"
    adaptive: FuzzyAdaptiveRParams | None = None

    @classmethod
    def with_time_constant(
        cls, time_constant_s: float, dt_s: float, q_angle: float = 1e-4, **others: Any
    ) -> AngleKalmanParams:
        """Per-second Q and the per-sample R that give the steady-state time constant τ."""
        if time_constant_s <= 0.0 or dt_s <= 0.0:
            raise ValueError("time_constant_s and dt_s must be positive")
        r = q_angle * time_constant_s**2 / dt_s
        return cls(q_angle=q_angle, r_rad2=r, q_scaling="per_second", **others)

    @classmethod
    def thesis(cls, r_deg2: float = 0.01, adaptive: bool = False) -> AngleKalmanParams:
        """Q = diag(0.01, 0.02) per step, P0 = 0, R in deg² (0.01 or 0.6 in the thesis)."""
        return cls(
            q_angle=0.01 * _DEG2,
            q_bias=0.02 * _DEG2,
            q_scaling="per_step",
            r_rad2=r_deg2 * _DEG2,
            p0_angle_rad2=0.0,
            p0_bias=0.0,
            wrap="reset",
            adaptive=FuzzyAdaptiveRParams(r_min=1e-3 * _DEG2) if adaptive else None,
        )


def angle_kf_predict(
    x: FloatArray, P: FloatArray, dt_s: float, rate_radps: float, Q: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """x⁻ = F x + B ω;  P⁻ = F P Fᵀ + Q  (eq 4.55)."""
    F = np.array([[1.0, -dt_s], [0.0, 1.0]])
    B = np.array([dt_s, 0.0])
    x_prior: FloatArray = F @ x + B * rate_radps
    P_prior: FloatArray = F @ P @ F.T + Q
    return x_prior, P_prior


def angle_kf_update(
    x: FloatArray, P: FloatArray, z_rad: float, R: float, wrap: bool = True
) -> tuple[FloatArray, FloatArray, float, float]:
    """Update with the compass angle; returns (x, P, innovation r, innovation covariance S).

    r = z - H x⁻ (wrapped to ±π when ``wrap``), S = H P⁻ Hᵀ + R, K = P⁻ Hᵀ / S, and the
    Joseph form P = (I - K H) P⁻ (I - K H)ᵀ + K R Kᵀ, which stays symmetric PSD.
    """
    H = np.array([1.0, 0.0])
    innovation = z_rad - float(H @ x)
    if wrap:
        innovation = wrap_angle(innovation)
    S = float(H @ P @ H) + R
    K = (P @ H) / S
    x_post: FloatArray = x + K * innovation
    if wrap:
        x_post[0] = wrap_angle(float(x_post[0]))
    I_KH = np.eye(2) - np.outer(K, H)
    P_post: FloatArray = I_KH @ P @ I_KH.T + R * np.outer(K, K)
    return x_post, P_post, innovation, S


class AngleKalman:
    """One axis: :meth:`step` predicts with the gyro rate and updates with the compass angle."""

    def __init__(self, params: AngleKalmanParams, angle_rad: float = 0.0) -> None:
        self.params = params
        self.x: FloatArray = np.array([angle_rad, 0.0])
        self.P: FloatArray = np.diag([params.p0_angle_rad2, params.p0_bias])
        self.tuner = FuzzyAdaptiveR(params.adaptive, params.r_rad2) if params.adaptive else None
        self.last_innovation = 0.0

    @property
    def angle_rad(self) -> float:
        return float(self.x[0])

    @property
    def bias_radps(self) -> float:
        return float(self.x[1])

    @property
    def variance_rad2(self) -> float:
        return float(self.P[0, 0])

    @property
    def r_rad2(self) -> float:
        return self.tuner.r if self.tuner is not None else self.params.r_rad2

    def set_angle(self, angle_rad: float) -> None:
        """Re-seed the angle (the bias and covariance are kept, as the Arduino code does)."""
        self.x[0] = angle_rad

    def process_noise(self, dt_s: float) -> FloatArray:
        scale = dt_s if self.params.q_scaling == "per_second" else 1.0
        return np.diag([self.params.q_angle * scale, self.params.q_bias * scale])

    def step(self, dt_s: float, rate_radps: float, z_rad: float) -> float:
        x, P = angle_kf_predict(self.x, self.P, dt_s, rate_radps, self.process_noise(dt_s))
        if self.params.wrap == "reset" and (
            (z_rad < -math.pi / 2 and x[0] > math.pi / 2)
            or (z_rad > math.pi / 2 and x[0] < -math.pi / 2)
        ):
            # The estimate and the measurement straddle ±180°: restart from the measurement.
            self.x, self.P = x, P
            self.set_angle(z_rad)
            return self.angle_rad
        wrap = self.params.wrap == "innovation"
        self.x, self.P, innovation, S = angle_kf_update(x, P, z_rad, self.r_rad2, wrap=wrap)
        self.last_innovation = innovation
        if self.tuner is not None:
            self.tuner.update(innovation, S)
        return self.angle_rad


@dataclass(frozen=True, slots=True)
class OrientationFilterParams:
    """Three axes and how the gyro feeds them.

    ``rate_input``: "euler" converts body rates to Euler-angle rates (fixed design), "body"
    feeds p, q, r straight to roll, pitch, yaw (thesis). ``tilt_source``: the roll and pitch
    that tilt-compensate the magnetometer, the filtered ones (as the Arduino code) or the raw
    accelerometer angles.
    """

    roll: AngleKalmanParams = field(default_factory=AngleKalmanParams)
    pitch: AngleKalmanParams = field(default_factory=AngleKalmanParams)
    yaw: AngleKalmanParams = field(default_factory=AngleKalmanParams)
    rate_input: Literal["euler", "body"] = "euler"
    tilt_source: Literal["filtered", "raw"] = "filtered"

    @classmethod
    def thesis(cls, r_deg2: float = 0.01, adaptive: bool = False) -> OrientationFilterParams:
        axis = AngleKalmanParams.thesis(r_deg2, adaptive)
        return cls(roll=axis, pitch=axis, yaw=axis, rate_input="body", tilt_source="filtered")


@dataclass(frozen=True, slots=True)
class OrientationEstimate:
    """Roll, pitch, yaw (rad, NED) with variances (rad²; NaN where not estimated).

    ``compass`` is the raw e-compass measurement of the same step, ``bias_radps`` the gyro
    biases per axis and ``r_rad2`` the measurement covariances in use (NaN if none).
    """

    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    roll_var_rad2: float
    pitch_var_rad2: float
    yaw_var_rad2: float
    compass: EulerAngles
    bias_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    r_rad2: tuple[float, float, float] = (math.nan, math.nan, math.nan)

    @property
    def angles(self) -> EulerAngles:
        return EulerAngles(self.roll_rad, self.pitch_rad, self.yaw_rad)


class AttitudeEstimator(Protocol):
    """What the localiser needs from any attitude estimator."""

    def step(self, dt_s: float, accel: Vec3, gyro: Vec3, mag: Vec3) -> OrientationEstimate: ...


def _axis_rates(
    rate_input: str, roll_rad: float, pitch_rad: float, gyro: Vec3
) -> tuple[float, float, float]:
    if rate_input == "euler":
        return euler_rates(roll_rad, pitch_rad, gyro)
    p, q, r = (float(v) for v in np.asarray(gyro, dtype=np.float64))
    # Thesis (RESTRICT_PITCH): with the body upside down the pitch rate sign flips.
    return p, (-q if abs(roll_rad) > math.pi / 2 else q), r


class OrientationFilter:
    """The thesis's estimator: e-compass measurements, gyro inputs, one Kalman filter per axis."""

    def __init__(self, params: OrientationFilterParams | None = None) -> None:
        self.params = params or OrientationFilterParams()
        self.roll = AngleKalman(self.params.roll)
        self.pitch = AngleKalman(self.params.pitch)
        self.yaw = AngleKalman(self.params.yaw)
        self.initialised = False

    def step(self, dt_s: float, accel: Vec3, gyro: Vec3, mag: Vec3) -> OrientationEstimate:
        roll_m, pitch_m = roll_pitch_from_accel(accel)
        if not self.initialised:
            # As the Arduino's initialize(): seed every axis with the compass angles.
            yaw_m = yaw_from_mag(mag, roll_m, pitch_m)
            for kf, angle in ((self.roll, roll_m), (self.pitch, pitch_m), (self.yaw, yaw_m)):
                kf.set_angle(angle)
            self.initialised = True
            return self._estimate(EulerAngles(roll_m, pitch_m, yaw_m))
        rates = _axis_rates(self.params.rate_input, self.roll.angle_rad, self.pitch.angle_rad, gyro)
        self.roll.step(dt_s, rates[0], roll_m)
        self.pitch.step(dt_s, rates[1], pitch_m)
        if self.params.tilt_source == "filtered":
            yaw_m = yaw_from_mag(mag, self.roll.angle_rad, self.pitch.angle_rad)
        else:
            yaw_m = yaw_from_mag(mag, roll_m, pitch_m)
        self.yaw.step(dt_s, rates[2], yaw_m)
        return self._estimate(EulerAngles(roll_m, pitch_m, yaw_m))

    def _estimate(self, compass: EulerAngles) -> OrientationEstimate:
        r, p, y = self.roll, self.pitch, self.yaw
        return OrientationEstimate(
            roll_rad=r.angle_rad,
            pitch_rad=p.angle_rad,
            yaw_rad=y.angle_rad,
            roll_var_rad2=r.variance_rad2,
            pitch_var_rad2=p.variance_rad2,
            yaw_var_rad2=y.variance_rad2,
            compass=compass,
            bias_radps=(r.bias_radps, p.bias_radps, y.bias_radps),
            r_rad2=(r.r_rad2, p.r_rad2, y.r_rad2),
        )


def _unfiltered(angles: list[float], compass: EulerAngles) -> OrientationEstimate:
    nan = math.nan
    return OrientationEstimate(angles[0], angles[1], angles[2], nan, nan, nan, compass=compass)


class GyroIntegrator:
    """Gyro only: start at the first compass attitude, then integrate the Euler-angle rates.

    It drifts with the gyro bias; it has no variance model (NaN).
    """

    def __init__(self, rate_input: Literal["euler", "body"] = "euler") -> None:
        self.rate_input = rate_input
        self.angles: list[float] | None = None

    def step(self, dt_s: float, accel: Vec3, gyro: Vec3, mag: Vec3) -> OrientationEstimate:
        roll_m, pitch_m = roll_pitch_from_accel(accel)
        compass = EulerAngles(roll_m, pitch_m, yaw_from_mag(mag, roll_m, pitch_m))
        if self.angles is None:
            self.angles = [compass.roll_rad, compass.pitch_rad, compass.yaw_rad]
        else:
            rates = _axis_rates(self.rate_input, self.angles[0], self.angles[1], gyro)
            self.angles = [
                wrap_angle(a + w * dt_s) for a, w in zip(self.angles, rates, strict=True)
            ]
        return _unfiltered(self.angles, compass)


class ComplementaryFilter:
    """α (angle + rate T) + (1 - α) compass, with α = τ / (τ + T) and wrapped differences."""

    def __init__(
        self, time_constant_s: float = 1.0, rate_input: Literal["euler", "body"] = "euler"
    ):
        if time_constant_s <= 0.0:
            raise ValueError(f"time_constant_s must be positive, got {time_constant_s}")
        self.time_constant_s = time_constant_s
        self.rate_input = rate_input
        self.angles: list[float] | None = None

    def step(self, dt_s: float, accel: Vec3, gyro: Vec3, mag: Vec3) -> OrientationEstimate:
        roll_m, pitch_m = roll_pitch_from_accel(accel)
        if self.angles is None:
            compass = EulerAngles(roll_m, pitch_m, yaw_from_mag(mag, roll_m, pitch_m))
            self.angles = [compass.roll_rad, compass.pitch_rad, compass.yaw_rad]
        else:
            alpha = self.time_constant_s / (self.time_constant_s + dt_s)
            rates = _axis_rates(self.rate_input, self.angles[0], self.angles[1], gyro)
            roll = self._blend(self.angles[0] + rates[0] * dt_s, roll_m, alpha)
            pitch = self._blend(self.angles[1] + rates[1] * dt_s, pitch_m, alpha)
            yaw_m = yaw_from_mag(mag, roll, pitch)
            yaw = self._blend(self.angles[2] + rates[2] * dt_s, yaw_m, alpha)
            compass = EulerAngles(roll_m, pitch_m, yaw_m)
            self.angles = [roll, pitch, yaw]
        return _unfiltered(self.angles, compass)

    @staticmethod
    def _blend(predicted: float, measured: float, alpha: float) -> float:
        return wrap_angle(predicted + (1.0 - alpha) * wrap_angle(measured - predicted))
