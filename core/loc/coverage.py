"""The RSSI position-error bound over a map, and where one more access point helps most.

For each cell centre p of a grid over the map's bounds (``cell_m`` square cells, row 0 at
``ymin``, column 0 at ``xmin``) the bound is the localiser's Cramér-Rao bound
(:func:`core.loc.rssi.crlb_static_position`), computed for all cells at once:

    g_i(p) = -(10 γ_i / ln 10) (p - p_i) / ‖p - p_i‖²      (0 within ``min_distance_m``)
    J(p)   = n Σ_i g_i gᵢᵀ / σ_i²,      bound(p) = sqrt(trace J⁻¹) = sqrt((J_xx + J_yy) / det J)

in metres, ∞ where J is singular (fewer than two APs not in line). Walls lower the received
power by a constant per wall, which moves no gradient: the bound has no wall term. The mean
bound counts an unobservable cell (and any bound above it) as ``max_bound_m``.

The suggestion tries one more AP at every cell of a ``candidate_cell_m`` grid (its γ and σ
the parameters' or the existing APs' mean), adds its rank-one term to J for every cell, and
keeps the candidate with the lowest mean bound; candidates are processed in blocks so the
work arrays stay a few megabytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core.loc.survey import SurveyParams
from core.maps.model import AccessPoint, Bounds
from core.types import FloatArray

__all__ = [
    "BoundGrid",
    "Suggestion",
    "bound_grid",
    "candidate_ap",
    "grid_centres",
    "suggest_access_point",
]

_TEN_OVER_LN10 = 10.0 / math.log(10.0)
_BLOCK_ELEMENTS = 400_000  # candidates x cells per block of the suggestion search


@dataclass(frozen=True, slots=True)
class BoundGrid:
    """``bound_m[row, col]`` (∞ where unobservable) over cells of ``cell_m`` from
    (``x0_m``, ``y0_m``), the lower-left corner; ``mean_bound_m`` as the module says."""

    x0_m: float
    y0_m: float
    cell_m: float
    bound_m: FloatArray
    mean_bound_m: float

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.bound_m.shape
        return int(rows), int(cols)


@dataclass(frozen=True, slots=True)
class Suggestion:
    """Where one more AP lowers the mean bound most, and the mean bound before and after."""

    x_m: float
    y_m: float
    mean_bound_m: float
    base_mean_bound_m: float
    access_point: AccessPoint


def grid_centres(bounds: Bounds, cell_m: float) -> tuple[FloatArray, FloatArray]:
    """The cell centres' x (cols,) and y (rows,) covering ``bounds``."""
    cols = max(1, math.ceil((bounds.xmax_m - bounds.xmin_m) / cell_m - 1e-9))
    rows = max(1, math.ceil((bounds.ymax_m - bounds.ymin_m) / cell_m - 1e-9))
    xs = bounds.xmin_m + (np.arange(cols) + 0.5) * cell_m
    ys = bounds.ymin_m + (np.arange(rows) + 0.5) * cell_m
    return xs.astype(np.float64), ys.astype(np.float64)


def _information(
    aps: Sequence[AccessPoint], x: FloatArray, y: FloatArray, p: SurveyParams
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(J_xx, J_xy, J_yy) at the points (x, y), any shape."""
    jxx = np.zeros(np.shape(x))
    jxy = np.zeros(np.shape(x))
    jyy = np.zeros(np.shape(x))
    for ap in aps:
        _add_ap(jxx, jxy, jyy, x - ap.x_m, y - ap.y_m, ap.gamma, ap.sigma_db, p)
    return jxx, jxy, jyy


def _add_ap(
    jxx: FloatArray,
    jxy: FloatArray,
    jyy: FloatArray,
    dx: FloatArray,
    dy: FloatArray,
    gamma: float | FloatArray,
    sigma_db: float | FloatArray,
    p: SurveyParams,
) -> None:
    d2 = dx * dx + dy * dy
    far = d2 >= p.min_distance_m * p.min_distance_m
    k = np.where(far, -_TEN_OVER_LN10 * gamma / np.where(far, d2, 1.0), 0.0)
    gx, gy = k * dx, k * dy
    w = p.n_samples / (np.asarray(sigma_db, dtype=np.float64) ** 2)
    jxx += w * gx * gx
    jxy += w * gx * gy
    jyy += w * gy * gy


def _bound(jxx: FloatArray, jxy: FloatArray, jyy: FloatArray) -> FloatArray:
    trace = jxx + jyy
    det = jxx * jyy - jxy * jxy
    singular = np.abs(det) < 1e-12 * np.maximum(trace * trace, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.sqrt(trace / np.where(singular, 1.0, det))
    return np.where(singular, np.inf, b)


def _mean(bound: FloatArray, p: SurveyParams, axis: int | None = None) -> FloatArray:
    return np.asarray(np.minimum(bound, p.max_bound_m).mean(axis=axis), dtype=np.float64)


def bound_grid(
    aps: Sequence[AccessPoint], bounds: Bounds, params: SurveyParams | None = None
) -> BoundGrid:
    """The bound at every cell centre (module docstring)."""
    p = params or SurveyParams()
    xs, ys = grid_centres(bounds, p.cell_m)
    X, Y = np.meshgrid(xs, ys)
    bound = _bound(*_information(aps, X, Y, p))
    return BoundGrid(bounds.xmin_m, bounds.ymin_m, p.cell_m, bound, float(_mean(bound, p)))


def candidate_ap(
    aps: Sequence[AccessPoint], x_m: float, y_m: float, params: SurveyParams | None = None
) -> AccessPoint:
    """A new AP at (x, y): the parameters' model, else the mean of ``aps`` (else the
    thesis's default AP)."""
    p = params or SurveyParams()
    default = AccessPoint("candidate", x_m, y_m)

    def mean(values: list[float], fallback: float) -> float:
        return float(np.mean(values)) if values else fallback

    return AccessPoint(
        "candidate",
        x_m,
        y_m,
        p.candidate_p0_dbm
        if p.candidate_p0_dbm is not None
        else mean([a.p0_dbm for a in aps], default.p0_dbm),
        p.candidate_gamma
        if p.candidate_gamma is not None
        else mean([a.gamma for a in aps], default.gamma),
        p.candidate_sigma_db
        if p.candidate_sigma_db is not None
        else mean([a.sigma_db for a in aps], default.sigma_db),
    )


def suggest_access_point(
    aps: Sequence[AccessPoint], bounds: Bounds, params: SurveyParams | None = None
) -> Suggestion:
    """The candidate cell (``candidate_cell_m`` grid over ``bounds``) whose AP gives the
    lowest mean bound over the ``cell_m`` grid; ties go to the first in row order."""
    p = params or SurveyParams()
    xs, ys = grid_centres(bounds, p.cell_m)
    X, Y = np.meshgrid(xs, ys)
    CX, CY = np.meshgrid(*grid_centres(bounds, p.candidate_cell_m))
    cx_all, cy_all = CX.ravel(), CY.ravel()
    x, y = X.ravel(), Y.ravel()
    jxx, jxy, jyy = _information(aps, x, y, p)
    base = float(_mean(_bound(jxx, jxy, jyy), p))
    model = candidate_ap(aps, 0.0, 0.0, p)
    block = max(1, _BLOCK_ELEMENTS // x.size)
    best_mean, best_i = math.inf, 0
    for start in range(0, cx_all.size, block):
        cx = cx_all[start : start + block, None]
        cy = cy_all[start : start + block, None]
        bxx = np.broadcast_to(jxx, (cx.shape[0], x.size)).copy()
        bxy = np.broadcast_to(jxy, (cx.shape[0], x.size)).copy()
        byy = np.broadcast_to(jyy, (cx.shape[0], x.size)).copy()
        _add_ap(bxx, bxy, byy, x[None, :] - cx, y[None, :] - cy, model.gamma, model.sigma_db, p)
        means = _mean(_bound(bxx, bxy, byy), p, axis=1)
        i = int(np.argmin(means))
        if float(means[i]) < best_mean:
            best_mean, best_i = float(means[i]), start + i
    bx, by = float(cx_all[best_i]), float(cy_all[best_i])
    return Suggestion(bx, by, best_mean, base, candidate_ap(aps, bx, by, p))
