"""Sensor calibration: magnetometer hard iron and accelerometer bias/scale (thesis 4.2.1-4.2.2).

Hard iron (4 parameters, linear least squares, eqs 4.4-4.9). A magnetometer reading B_p (body
frame, µT) of a hard-iron-offset sensor lies on a sphere (B_p - V)ᵀ(B_p - V) = B², V the offset,
B the local field magnitude. Expanding gives one linear equation per sample,

    X β = Y,   X rows [B_x, B_y, B_z, 1],  Y = B_x² + B_y² + B_z²,
    β = [2V_x, 2V_y, 2V_z, B² - |V|²],   β = (XᵀX)⁻¹ XᵀY,

solved here with ``numpy.linalg.lstsq`` (same minimiser, better conditioned than forming XᵀX).
The fit error is the RMS of |m - V| - B over the samples (µT). A fit is refused with
:class:`~core.loc.errors.CalibrationError` when there are too few samples, when they do not
span three dimensions (a sensor turned about one axis only leaves the sphere undetermined), or
when the error exceeds a threshold. Soft iron is not modelled (the thesis does not either).

Planar hard iron (:func:`fit_hard_iron_planar`, beyond the thesis): a ground robot can only
turn about its vertical axis, so its readings lie on a circle, not a sphere, and the 3D fit
is refused. The horizontal readings still satisfy (B_x - V_x)² + (B_y - V_y)² = B_h², linear
in [2V_x, 2V_y, B_h² - V_x² - V_y²] the same way. V_z is not observable from such a turn; it
is reported as 0 (on level ground the heading uses the horizontal components only). The
turn must cover at least ``min_turn_rad`` about the fitted centre.

Accelerometer (per axis, thesis 4.2.1): with readings ``z_up`` (axis pointing up) and
``z_down`` (axis pointing down) in m/s², S_a = (z_down - z_up - 2g) / (2g) and the bias is the
mean of the two; a corrected reading is (raw - bias) / (1 + S_a).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.loc.errors import CalibrationError
from core.types import FloatArray

__all__ = [
    "AccelAxisCalibration",
    "HardIronCalibration",
    "HardIronFitParams",
    "accel_bias_scale",
    "fit_hard_iron",
    "fit_hard_iron_planar",
]

STANDARD_GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True, slots=True)
class HardIronFitParams:
    """When to refuse a fit: sample count, spread (µT) and the RMS error limit (µT).

    ``min_spread_ratio`` is the smallest singular value of the centred samples relative to the
    largest: below it the samples are (nearly) planar or collinear. ``min_turn_rad``: the
    planar fit needs readings over this much of a turn (270°).
    """

    min_samples: int = 8
    min_spread_ratio: float = 0.05
    max_rms_error_ut: float = 2.5
    min_turn_rad: float = 1.5 * np.pi


@dataclass(frozen=True, slots=True)
class HardIronCalibration:
    """Offset V (µT, body frame), field magnitude B (µT), RMS fit error (µT), sample count."""

    offset_ut: tuple[float, float, float]
    field_ut: float
    rms_error_ut: float
    n_samples: int

    def apply(self, mag_ut: FloatArray) -> FloatArray:
        """Remove the offset from one reading (3,) or many (n, 3)."""
        corrected: FloatArray = np.asarray(mag_ut, dtype=np.float64) - np.asarray(self.offset_ut)
        return corrected


def _checked_samples(samples_ut: FloatArray, params: HardIronFitParams, how: str) -> FloatArray:
    """The readings as an (n, 3) float array, refused when malformed or too few; ``how``
    says how to record more."""
    m: FloatArray = np.asarray(samples_ut, dtype=np.float64)
    if m.ndim != 2 or m.shape[1] != 3:
        raise CalibrationError(f"hard-iron fit needs an (n, 3) array of readings, got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise CalibrationError("hard-iron fit: the samples contain NaN or inf; drop them first")
    if m.shape[0] < params.min_samples:
        raise CalibrationError(
            f"hard-iron fit needs at least {params.min_samples} samples, got {m.shape[0]}: "
            f"record more readings {how}"
        )
    return m


def _fit_centre(points: FloatArray, shape: str, field_name: str) -> tuple[FloatArray, float]:
    """Centre V and radius B of the sphere (or circle) |p - V| = B through ``points`` (n, k),
    by the linear least squares of the module docstring."""
    n, k = points.shape
    X = np.column_stack([points, np.ones(n)])
    Y = np.sum(points * points, axis=1)
    beta, *_ = np.linalg.lstsq(X, Y, rcond=None)
    offset: FloatArray = 0.5 * beta[:k]
    field_sq = float(beta[k] + offset @ offset)
    if field_sq <= 0.0:
        raise CalibrationError(f"hard-iron fit: no {shape} fits these samples ({field_name}² <= 0)")
    return offset, float(np.sqrt(field_sq))


def _rms_error(
    points: FloatArray, offset: FloatArray, field: float, params: HardIronFitParams, why: str
) -> float:
    """RMS of |p - V| - B (µT), refused above the limit; ``why`` names the likely causes."""
    residuals = np.linalg.norm(points - offset, axis=1) - field
    rms = float(np.sqrt(np.mean(residuals**2)))
    if rms > params.max_rms_error_ut:
        raise CalibrationError(
            f"hard-iron fit error {rms:.3g} µT exceeds {params.max_rms_error_ut} µT: the "
            f"{why}; recalibrate away from metal"
        )
    return rms


def fit_hard_iron(
    samples_ut: FloatArray, params: HardIronFitParams | None = None
) -> HardIronCalibration:
    """Fit V and B to magnetometer samples (n, 3); raise CalibrationError on bad data."""
    params = params or HardIronFitParams()
    m = _checked_samples(samples_ut, params, "while turning the sensor through many orientations")
    singular = np.linalg.svd(m - m.mean(axis=0), compute_uv=False)
    if singular[0] <= 0.0 or singular[-1] / singular[0] < params.min_spread_ratio:
        raise CalibrationError(
            "hard-iron fit: the samples do not span three dimensions (spread ratio "
            f"{singular[-1] / max(singular[0], 1e-300):.3g} < {params.min_spread_ratio}); "
            "turn the sensor about all three axes, not only in one plane"
        )
    offset, field = _fit_centre(m, "sphere", "B")
    rms = _rms_error(
        m,
        offset,
        field,
        params,
        "readings are not on one sphere (magnetic disturbance nearby, soft iron, or a "
        "moving offset)",
    )
    return HardIronCalibration(
        offset_ut=(float(offset[0]), float(offset[1]), float(offset[2])),
        field_ut=field,
        rms_error_ut=rms,
        n_samples=m.shape[0],
    )


def fit_hard_iron_planar(
    samples_ut: FloatArray, params: HardIronFitParams | None = None
) -> HardIronCalibration:
    """Fit V_x, V_y and the horizontal field B_h to readings (n, 3) taken while turning on
    level ground (see the module docstring); ``field_ut`` is B_h. Raises CalibrationError."""
    params = params or HardIronFitParams()
    m = _checked_samples(samples_ut, params, "while the robot turns")
    h = m[:, :2]
    offset, field = _fit_centre(h, "circle", "B_h")
    angles = np.sort(np.arctan2(h[:, 1] - offset[1], h[:, 0] - offset[0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2.0 * np.pi]))
    covered = 2.0 * np.pi - float(gaps.max())
    if covered < params.min_turn_rad:
        raise CalibrationError(
            f"hard-iron fit: the readings cover {np.degrees(covered):.0f}° of a turn, "
            f"{np.degrees(params.min_turn_rad):.0f}° needed: turn the robot further"
        )
    rms = _rms_error(
        h,
        offset,
        field,
        params,
        "readings are not on one circle (magnetic disturbance nearby, uneven ground)",
    )
    return HardIronCalibration(
        offset_ut=(float(offset[0]), float(offset[1]), 0.0),
        field_ut=field,
        rms_error_ut=rms,
        n_samples=m.shape[0],
    )


@dataclass(frozen=True, slots=True)
class AccelAxisCalibration:
    """Bias (m/s²) and scale-factor error S_a (dimensionless) of one accelerometer axis."""

    bias_mps2: float
    scale_factor: float

    def apply(self, raw_mps2: float) -> float:
        return (raw_mps2 - self.bias_mps2) / (1.0 + self.scale_factor)


def accel_bias_scale(
    z_up_mps2: float, z_down_mps2: float, gravity_mps2: float = STANDARD_GRAVITY_MPS2
) -> AccelAxisCalibration:
    """S_a = (z_down - z_up - 2g) / (2g), bias = (z_down + z_up) / 2.

    ``z_down`` is the reading with the axis pointing down (about +g in this project's
    convention), ``z_up`` with it pointing up (about -g).
    """
    if not z_down_mps2 > z_up_mps2:
        raise CalibrationError(
            f"accelerometer calibration: z_down ({z_down_mps2}) must exceed z_up ({z_up_mps2}); "
            "check that the two readings are not swapped"
        )
    two_g = 2.0 * gravity_mps2
    return AccelAxisCalibration(
        bias_mps2=0.5 * (z_down_mps2 + z_up_mps2),
        scale_factor=(z_down_mps2 - z_up_mps2 - two_g) / two_g,
    )
