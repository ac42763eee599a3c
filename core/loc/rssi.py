"""WiFi RSSI log-distance model, its fit, and the Cramér-Rao bound of RSSI-only position.

Model (thesis eq 4.15/4.46, d0 = 1 m): for an access point i at p_i (world m, x east, y north),

    z_i = P0_i - 10 γ_i log10(‖p - p_i‖) + v,   v ~ N(0, σ_i²)   (dBm)

with gradient with respect to the position p = (p_x, p_y)

    ∂z_i/∂p = -(10 γ_i / ln 10) (p - p_i) / ‖p - p_i‖².

Distances are floored at ``min_distance_m`` (the model diverges at the AP itself).

Fit: from n samples at known points, z = P0 - 10 γ log10 d is linear in (P0, γ): least squares
on columns [1, -10 log10 d], σ² = SSR / (n - 2).

CRLB: with n independent samples per AP, the Fisher information of p is
J = n Σ_i g_i g_iᵀ / σ_i² (g_i the gradient above); the bound on the RMS position error
(m) is sqrt(trace(J⁻¹)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core.loc.errors import CalibrationError
from core.maps.model import AccessPoint
from core.types import FloatArray

__all__ = [
    "RssiFit",
    "crlb_static_position",
    "fit_log_distance",
    "rssi_expected_dbm",
    "rssi_gradient",
]

_TEN_OVER_LN10 = 10.0 / math.log(10.0)


def rssi_expected_dbm(
    ap: AccessPoint, x_m: float, y_m: float, min_distance_m: float = 0.1
) -> float:
    """P0 - 10 γ log10(d) for a receiver at (x, y)."""
    d = max(math.hypot(x_m - ap.x_m, y_m - ap.y_m), min_distance_m)
    return ap.p0_dbm - 10.0 * ap.gamma * math.log10(d)


def rssi_gradient(
    ap: AccessPoint, x_m: float, y_m: float, min_distance_m: float = 0.1
) -> tuple[float, float]:
    """(∂z/∂p_x, ∂z/∂p_y) in dB/m; zero inside the floor radius where the model is flat."""
    dx, dy = x_m - ap.x_m, y_m - ap.y_m
    d2 = dx * dx + dy * dy
    if d2 < min_distance_m * min_distance_m:
        return 0.0, 0.0
    k = -_TEN_OVER_LN10 * ap.gamma / d2
    return k * dx, k * dy


@dataclass(frozen=True, slots=True)
class RssiFit:
    """P0 (dBm at 1 m), γ (path-loss exponent), σ (dB residual std) from n samples."""

    p0_dbm: float
    gamma: float
    sigma_db: float
    n_samples: int

    def access_point(self, name: str, x_m: float, y_m: float) -> AccessPoint:
        return AccessPoint(name, x_m, y_m, self.p0_dbm, self.gamma, self.sigma_db)


def fit_log_distance(
    positions_m: FloatArray, rssi_dbm: FloatArray, ap_xy_m: tuple[float, float]
) -> RssiFit:
    """Least-squares (P0, γ, σ) of one AP from RSSI samples at known receiver points (n, 2)."""
    p = np.asarray(positions_m, dtype=np.float64)
    z = np.asarray(rssi_dbm, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or z.shape != (p.shape[0],):
        raise CalibrationError(
            f"RSSI fit needs positions (n, 2) and readings (n,), got {p.shape} and {z.shape}"
        )
    n = z.shape[0]
    if n < 3:
        raise CalibrationError(f"RSSI fit needs at least 3 samples (2 parameters + σ), got {n}")
    d = np.hypot(p[:, 0] - ap_xy_m[0], p[:, 1] - ap_xy_m[1])
    if np.any(d <= 0.0):
        raise CalibrationError("RSSI fit: a sample sits on the access point itself (d = 0)")
    log_d = np.log10(d)
    if float(np.ptp(log_d)) < 1e-3:
        raise CalibrationError(
            "RSSI fit: all samples are at the same distance from the AP, so P0 and γ cannot be "
            "separated; record samples at several distances"
        )
    A = np.column_stack([np.ones(n), -10.0 * log_d])
    (p0, gamma), *_ = np.linalg.lstsq(A, z, rcond=None)
    residuals = z - A @ np.array([p0, gamma])
    sigma = math.sqrt(float(residuals @ residuals) / (n - 2)) if n > 2 else math.nan
    return RssiFit(float(p0), float(gamma), sigma, n)


def crlb_static_position(
    aps: Sequence[AccessPoint],
    sigma_db: float | None,
    position: tuple[float, float],
    n_samples: int = 1,
) -> float:
    """sqrt(trace(J⁻¹)) in metres: the best RMS error of any unbiased RSSI-only position fix.

    ``sigma_db`` applies to every AP; ``None`` uses each AP's own ``sigma_db``. ``n_samples`` is
    the number of independent readings per AP. Returns inf when the geometry leaves the
    position unobservable (fewer than two non-collinear APs).
    """
    if n_samples < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples}")
    J = np.zeros((2, 2))
    for ap in aps:
        sigma = ap.sigma_db if sigma_db is None else sigma_db
        g = np.array(rssi_gradient(ap, position[0], position[1]))
        J += np.outer(g, g) / (sigma * sigma)
    J *= n_samples
    if abs(np.linalg.det(J)) < 1e-12 * max(float(np.trace(J)) ** 2, 1e-300):
        return math.inf
    return math.sqrt(float(np.trace(np.linalg.inv(J))))
