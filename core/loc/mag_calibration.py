"""Magnetometer hard and soft iron: the 2D ellipse fit (a ground robot's turn) and the 3D
ellipsoid fit (readings over the sphere), and the correction they give.

Model (body FRD, µT). A reading m of the Earth field B (in the body frame) is

    m = S B + V + n,

V the hard-iron offset, S the soft-iron distortion (symmetric, near the identity), n noise.
For every orientation |B| is the same, so the readings lie on the ellipsoid
(m - V)ᵀ A (m - V) = 1 with A = (S Sᵀ)⁻¹ / |B|². The correction is

    m_c = W (m - V),   W = R · A^{1/2}   (symmetric positive definite),

which puts the corrected readings on a sphere (circle) of radius R. Its scale cannot be
observed (|B| is not measured), so R is chosen as the geometric mean of the ellipsoid's
semi-axes: det W = 1, the correction changes no volume (area). Then W = (S / det(S)^{1/k})⁻¹
(k the dimension) for a symmetric S: the planted distortion up to its scale.

Fit (both dimensions): a general conic (quadric) by linear least squares. The readings are
centred on their mean c₀ and scaled by their RMS radius s (conditioning); a point p of the
scaled set satisfies pᵀ Q p + bᵀ p = 1 (Q symmetric: 3 unknowns in 2D, 6 in 3D; b: 2 or 3),
solved with ``numpy.linalg.lstsq``. The centre is p₀ = -½ Q⁻¹ b, and with k = 1 + p₀ᵀ Q p₀
the shape is A = Q / k: an ellipse (ellipsoid) exactly when A is positive definite; a
hyperbola, parabola or worse is refused. In raw units V = c₀ + s p₀ and A_raw = A / s².

Planar fit (:func:`fit_soft_iron_planar`): the horizontal components only (x, y), a 2×2 W
embedded in a 3×3 correction whose z row is (0, 0, 1); V_z is not observable from a turn
about the vertical and is reported as 0 (the vertical reading only passes through).

Refusals (:class:`MagFitRefused`, a :class:`~core.loc.errors.CalibrationError` with a
``code``): ``too_few_samples``, ``coverage`` (the turn about the fitted centre is less than
``min_turn_rad``, or the readings do not reach every side of the sphere), ``not_ellipse``,
``axis_ratio`` (shortest semi-axis / longest below ``min_axis_ratio``: that much soft iron
means steel next to the sensor), ``residual`` (RMS of |m_c| - R above ``max_rms_error_ut``),
``weak_field`` (R below ``min_field_ut``: the sensor did not turn).

The turn covered (planar): the angle of the corrected readings about the centre, unwrapped
in the order they came (the readings must be in time order), from its smallest to its
largest value: one full turn is 2π whatever the start.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from core.loc.errors import CalibrationError
from core.types import FloatArray

__all__ = [
    "IDENTITY3",
    "MagCorrection",
    "MagFitParams",
    "MagFitRefused",
    "RefusalCode",
    "SoftIronFit",
    "fit_magnetometer",
    "fit_soft_iron_3d",
    "fit_soft_iron_planar",
    "inverse_soft_iron",
    "parse_soft_iron",
    "soft_iron_flag",
    "turn_covered_rad",
]

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
IDENTITY3: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
RefusalCode = Literal[
    "too_few_samples", "coverage", "not_ellipse", "axis_ratio", "residual", "weak_field"
]


class MagFitRefused(CalibrationError):
    """A refused ellipse (ellipsoid) fit; ``code`` says which check failed (module docstring)."""

    def __init__(self, code: RefusalCode, message: str) -> None:
        super().__init__(message)
        self.code: RefusalCode = code


@dataclass(frozen=True, slots=True)
class MagFitParams:
    """When a fit is refused. ``min_turn_rad``: the planar turn needed (one full turn);
    ``sphere_cap_rad``: in 3D each of the six axis directions (±x, ±y, ±z) needs a
    corrected reading within this angle; ``min_field_ut``: a smaller corrected radius is
    noise around a still sensor, not the Earth's field (whose horizontal part is above 5 µT
    except near the magnetic poles); ``min_spread_ratio``: :func:`fit_magnetometer`
    takes the 3D fit when the smallest singular value of the centred readings is at least
    this fraction of the largest."""

    min_samples: int = 20
    min_turn_rad: float = 2.0 * math.pi
    min_axis_ratio: float = 0.6
    max_rms_error_ut: float = 2.5
    sphere_cap_rad: float = math.radians(45.0)
    min_spread_ratio: float = 0.2
    min_field_ut: float = 5.0

    def __post_init__(self) -> None:
        if self.min_samples < 6:
            raise ValueError(f"min_samples {self.min_samples}: at least 6 (the 2D fit's unknowns)")
        if not 0.0 < self.min_axis_ratio <= 1.0:
            raise ValueError(f"min_axis_ratio {self.min_axis_ratio}: give a ratio in (0, 1]")
        if not (self.max_rms_error_ut > 0.0 and self.min_turn_rad >= 0.0):
            raise ValueError("max_rms_error_ut must be > 0 and min_turn_rad >= 0")


@dataclass(frozen=True, slots=True)
class MagCorrection:
    """m_c = W (m - V): ``hard_iron_ut`` V (µT, body FRD) and ``soft_iron`` W (3×3, row
    major; the identity: hard iron only)."""

    hard_iron_ut: Vec3 = (0.0, 0.0, 0.0)
    soft_iron: Mat3 = IDENTITY3

    def apply(self, mag_ut: Sequence[float]) -> Vec3:
        """One corrected reading (µT)."""
        v, w = self.hard_iron_ut, self.soft_iron
        d = (mag_ut[0] - v[0], mag_ut[1] - v[1], mag_ut[2] - v[2])
        if w == IDENTITY3:
            return d
        return (
            w[0][0] * d[0] + w[0][1] * d[1] + w[0][2] * d[2],
            w[1][0] * d[0] + w[1][1] * d[1] + w[1][2] * d[2],
            w[2][0] * d[0] + w[2][1] * d[1] + w[2][2] * d[2],
        )

    def flags(self) -> str:
        """The CLI flags that give this correction to ``run`` / ``serve``."""
        x, y, z = self.hard_iron_ut
        return f"--hard-iron {x:.4f},{y:.4f},{z:.4f} --soft-iron {soft_iron_flag(self.soft_iron)}"


def _mat3(m: FloatArray) -> Mat3:
    return (
        (float(m[0, 0]), float(m[0, 1]), float(m[0, 2])),
        (float(m[1, 0]), float(m[1, 1]), float(m[1, 2])),
        (float(m[2, 0]), float(m[2, 1]), float(m[2, 2])),
    )


def inverse_soft_iron(distortion: Mat3) -> Mat3:
    """The correction W = S⁻¹ that undoes a soft-iron distortion S exactly (scale included)."""
    if distortion == IDENTITY3:
        return IDENTITY3
    return _mat3(np.linalg.inv(np.array(distortion, dtype=np.float64)))


def soft_iron_flag(w: Mat3) -> str:
    """``a,b,c,d`` (the 2×2 block, when the rest is the identity's) or 9 values, row major."""
    planar = w[0][2] == w[1][2] == w[2][0] == w[2][1] == 0.0 and w[2][2] == 1.0
    values = (w[0][0], w[0][1], w[1][0], w[1][1]) if planar else tuple(x for row in w for x in row)
    return ",".join(f"{x:.5f}" for x in values)


def parse_soft_iron(text: object, name: str = "--soft-iron") -> Mat3:
    """``a,b,c,d`` (2×2, horizontal) or 9 numbers (3×3), row major, or a sequence of them;
    unset is the identity. Raises ValueError naming ``name`` and the fix."""
    if text is None or text == "":
        return IDENTITY3
    parts = list(text) if isinstance(text, list | tuple) else str(text).split(",")
    try:
        values = [float(p) for p in parts]
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} {text!r}: give 4 numbers a,b,c,d (2×2) or 9 (3×3), row major"
        ) from None
    if len(values) not in (4, 9):
        raise ValueError(
            f"{name} {text!r}: {len(values)} numbers; give 4 (a,b,c,d: the horizontal 2×2) "
            "or 9 (the 3×3), row major"
        )
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} {text!r}: the numbers must be finite")
    if len(values) == 4:
        a, b, c, d = values
        m = np.array([[a, b, 0.0], [c, d, 0.0], [0.0, 0.0, 1.0]])
    else:
        m = np.array(values).reshape(3, 3)
    if abs(float(np.linalg.det(m))) < 1e-6:
        raise ValueError(f"{name} {text!r}: the matrix is singular; give an invertible one")
    return _mat3(m)


@dataclass(frozen=True, slots=True)
class SoftIronFit:
    """A fit's result. ``kind``: ``planar`` (2D ellipse, horizontal) or ``3d``.
    ``semi_axes_ut``: the ellipse's (ellipsoid's) semi-axes, longest first, with the unit
    ``axes`` (rows: directions in the body frame); ``field_ut``: R, the corrected radius
    (their geometric mean); ``rms_error_ut``: RMS of |m_c| - R; ``turn_rad``: the planar turn
    covered (3D: 0); ``n_samples``."""

    kind: Literal["planar", "3d"]
    correction: MagCorrection
    semi_axes_ut: tuple[float, ...]
    axes: tuple[tuple[float, ...], ...]
    field_ut: float
    rms_error_ut: float
    turn_rad: float
    n_samples: int

    @property
    def hard_iron_ut(self) -> Vec3:
        return self.correction.hard_iron_ut

    @property
    def soft_iron(self) -> Mat3:
        return self.correction.soft_iron

    @property
    def axis_ratio(self) -> float:
        return self.semi_axes_ut[-1] / self.semi_axes_ut[0]


def _checked(samples_ut: FloatArray, params: MagFitParams) -> FloatArray:
    m: FloatArray = np.asarray(samples_ut, dtype=np.float64)
    if m.ndim != 2 or m.shape[1] != 3:
        raise CalibrationError(f"magnetometer fit needs an (n, 3) array of readings, got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise CalibrationError("magnetometer fit: the readings contain NaN or inf; drop them")
    if m.shape[0] < params.min_samples:
        raise MagFitRefused(
            "too_few_samples",
            f"too few readings: {m.shape[0]} of the {params.min_samples} needed; keep turning",
        )
    return m


def _fit_quadric(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centre V and shape A of the ellipse/ellipsoid (p - V)ᵀ A (p - V) = 1 through
    ``points`` (n, k): the linear least squares of the module docstring."""
    n, k = points.shape
    c0 = points.mean(axis=0)
    s = float(np.sqrt(np.mean(np.sum((points - c0) ** 2, axis=1))))
    if not s > 0.0:
        raise MagFitRefused("not_ellipse", "the readings do not change: is the sensor connected?")
    p = (points - c0) / s
    pairs = [(i, j) for i in range(k) for j in range(i, k)]
    quad = np.column_stack([p[:, i] * p[:, j] * (1.0 if i == j else 2.0) for i, j in pairs])
    design = np.column_stack([quad, p])
    theta, _, rank, _ = np.linalg.lstsq(design, np.ones(n), rcond=None)
    if rank < design.shape[1]:
        raise MagFitRefused(
            "not_ellipse",
            "the readings fit no ellipse (they lie on a line or a point): turn the robot",
        )
    q = np.zeros((k, k))
    for (i, j), value in zip(pairs, theta[: len(pairs)], strict=True):
        q[i, j] = q[j, i] = value
    b = theta[len(pairs) :]
    try:
        p0 = -0.5 * np.linalg.solve(q, b)
    except np.linalg.LinAlgError:
        raise MagFitRefused(
            "not_ellipse", "the readings fit a parabola, not an ellipse: turn further"
        ) from None
    scale = 1.0 + float(p0 @ q @ p0)
    shape = q / scale if scale != 0.0 else q * np.inf
    eig = np.linalg.eigvalsh(shape) if np.all(np.isfinite(shape)) else np.array([-1.0])
    if not np.all(eig > 0.0):
        what = "an ellipsoid" if k == 3 else "an ellipse"
        raise MagFitRefused(
            "not_ellipse",
            f"the readings fit no {what} (a hyperbola or worse): turn the robot steadily, "
            "away from steel",
        )
    return c0 + s * p0, shape / (s * s)


def _from_shape(
    points: FloatArray, centre: FloatArray, shape: FloatArray, params: MagFitParams
) -> tuple[FloatArray, tuple[float, ...], tuple[tuple[float, ...], ...], float, FloatArray]:
    """W, semi-axes (longest first), their directions, R and the corrected points; refuses
    an implausible axis ratio."""
    eig, vec = np.linalg.eigh(shape)  # ascending eigenvalues: the longest axis first
    semi = 1.0 / np.sqrt(eig)
    k = len(eig)
    radius = float(np.exp(np.mean(np.log(semi))))
    w = radius * (vec * np.sqrt(eig)) @ vec.T
    ratio = float(semi[-1] / semi[0])
    if ratio < params.min_axis_ratio:
        raise MagFitRefused(
            "axis_ratio",
            f"the ellipse's axes are {semi[0]:.1f} and {semi[-1]:.1f} µT (ratio {ratio:.2f} < "
            f"{params.min_axis_ratio:g}): that much soft iron means steel next to the sensor; "
            "move it away and calibrate again",
        )
    if radius < params.min_field_ut:
        raise MagFitRefused(
            "weak_field",
            f"the fitted field is {radius:.2f} µT, below {params.min_field_ut:g} µT: the "
            "readings hardly change, so the sensor did not turn (or it is not a magnetometer)",
        )
    corrected = (points - centre) @ w.T
    axes = tuple(tuple(float(x) for x in vec[:, i]) for i in range(k))
    return w, tuple(float(x) for x in semi), axes, radius, corrected


def _residual(corrected: FloatArray, radius: float, params: MagFitParams) -> float:
    rms = float(np.sqrt(np.mean((np.linalg.norm(corrected, axis=1) - radius) ** 2)))
    if rms > params.max_rms_error_ut:
        raise MagFitRefused(
            "residual",
            f"fit error {rms:.2f} µT exceeds {params.max_rms_error_ut:g} µT: the readings are "
            "not on one ellipse (a magnetic disturbance nearby, uneven ground, a moving "
            "offset); calibrate again away from metal",
        )
    return rms


def turn_covered_rad(corrected_xy: FloatArray) -> float:
    """The span of the unwrapped angle of ``corrected_xy`` (n, 2), in their order."""
    if corrected_xy.shape[0] < 2:
        return 0.0
    unwrapped = np.unwrap(np.arctan2(corrected_xy[:, 1], corrected_xy[:, 0]))
    return float(unwrapped.max() - unwrapped.min())


def fit_soft_iron_planar(samples_ut: FloatArray, params: MagFitParams | None = None) -> SoftIronFit:
    """The 2D ellipse fit of the horizontal readings (n, 3) in time order (module
    docstring); raises :class:`MagFitRefused` (or CalibrationError on malformed input)."""
    params = params or MagFitParams()
    m = _checked(samples_ut, params)
    h = m[:, :2]
    centre, shape = _fit_quadric(h)
    w2, semi, axes, radius, corrected = _from_shape(h, centre, shape, params)
    turn = turn_covered_rad(corrected)
    if turn < params.min_turn_rad:
        raise MagFitRefused(
            "coverage",
            f"the readings cover {math.degrees(turn):.0f}° of a turn, "
            f"{math.degrees(params.min_turn_rad):.0f}° needed: keep turning",
        )
    rms = _residual(corrected, radius, params)
    w = np.eye(3)
    w[:2, :2] = w2
    correction = MagCorrection((float(centre[0]), float(centre[1]), 0.0), _mat3(w))
    return SoftIronFit("planar", correction, semi, axes, radius, rms, turn, m.shape[0])


def fit_soft_iron_3d(samples_ut: FloatArray, params: MagFitParams | None = None) -> SoftIronFit:
    """The 3D ellipsoid fit of readings (n, 3) over the sphere (module docstring)."""
    params = params or MagFitParams()
    m = _checked(samples_ut, params)
    centre, shape = _fit_quadric(m)
    w, semi, axes, radius, corrected = _from_shape(m, centre, shape, params)
    unit = corrected / np.linalg.norm(corrected, axis=1, keepdims=True)
    cos_cap = math.cos(params.sphere_cap_rad)
    names = ("+x", "-x", "+y", "-y", "+z", "-z")
    missing = [
        names[2 * i + (0 if sign > 0 else 1)]
        for i in range(3)
        for sign in (1.0, -1.0)
        if float((sign * unit[:, i]).max()) < cos_cap
    ]
    if missing:
        raise MagFitRefused(
            "coverage",
            f"the readings do not cover the sphere: none within "
            f"{math.degrees(params.sphere_cap_rad):.0f}° of {', '.join(missing)}; turn the "
            "sensor through those orientations too",
        )
    rms = _residual(corrected, radius, params)
    correction = MagCorrection((float(centre[0]), float(centre[1]), float(centre[2])), _mat3(w))
    return SoftIronFit("3d", correction, semi, axes, radius, rms, 0.0, m.shape[0])


def fit_magnetometer(samples_ut: FloatArray, params: MagFitParams | None = None) -> SoftIronFit:
    """The 3D fit when the readings spread in three dimensions (``min_spread_ratio``), else
    the planar one (a ground robot's turn)."""
    params = params or MagFitParams()
    m = _checked(samples_ut, params)
    singular = np.linalg.svd(m - m.mean(axis=0), compute_uv=False)
    spread = float(singular[-1] / singular[0]) if singular[0] > 0.0 else 0.0
    if spread >= params.min_spread_ratio:
        return fit_soft_iron_3d(m, params)
    return fit_soft_iron_planar(m, params)
