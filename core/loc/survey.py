"""WiFi survey: RSSI samples along a driven path, and each access point's fitted model.

A survey is a list of samples ``(t, pose, AP, RSSI)``: the receiver's pose (world m, x east,
y north; the simulator's true pose or the localiser's estimate, as ``pose_source`` says)
when access point ``ap`` was heard at ``rssi_dbm``. The access points' positions are known
(the map's); the fit finds each one's log-distance model (:mod:`core.loc.rssi`, thesis eq
4.15) and, when the map has walls, one loss per wall crossed shared by all of them (the
simulator's model, :mod:`core.sim.sensors`):

    z_ij = P0_i - 10 γ_i log10(max(d_ij, d_min)) - L k_ij + v,   v ~ N(0, σ_i²)

with ``k_ij`` the number of obstacles the straight line from AP i to the receiver meets.
The model is linear in (P0_1..P0_m, γ_1..γ_m, L): one least-squares solve over all samples;
σ_i is the RMS residual of AP i's samples over its degrees of freedom. L is fitted only when
some line of sight crosses a wall (otherwise it is not observable and is left out).

The export is JSON (parameters, fits, samples by column) or CSV (one sample a row).
"""

from __future__ import annotations

import csv
import io
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Literal

import numpy as np

from core.maps.model import AccessPoint, Obstacle
from core.types import FloatArray

__all__ = [
    "ApFit",
    "PoseSource",
    "Survey",
    "SurveyFit",
    "SurveyParams",
    "SurveySample",
    "fit_survey",
    "survey_csv",
    "survey_json",
    "survey_params_from_dict",
    "walls_crossed_many",
]

PoseSource = Literal["true", "estimate"]
CSV_COLUMNS = ("time_s", "x_m", "y_m", "heading_rad", "ap", "rssi_dbm", "pose_source")


@dataclass(frozen=True, slots=True)
class SurveyParams:
    """The survey's parameters (all plain data, JSON via :func:`survey_params_from_dict`).

    ``min_distance_m``: the model's distance floor (the simulator's and the localiser's);
    ``min_samples_per_ap``: fewer samples leave that AP unfitted; ``fit_wall_loss``: fit L
    when the map has walls; ``cell_m``: the heat map's cell; ``candidate_cell_m``: the grid
    of places tried for one more AP; ``n_samples``: readings per AP behind one fix (the
    CRLB's n); ``max_bound_m``: what an unobservable cell (bound = ∞) counts as in the mean
    and shows as; ``rssi_rate_hz``: how often a simulated survey receiver reads every AP
    (a receiver listening to beacons, 10 per second; the localiser's own scan is slower);
    ``candidate_*``: the model of a new AP (None: the mean of the fitted ones,
    else of the map's).
    """

    min_distance_m: float = 0.1
    min_samples_per_ap: int = 10
    fit_wall_loss: bool = True
    cell_m: float = 0.5
    candidate_cell_m: float = 1.0
    rssi_rate_hz: float = 10.0
    n_samples: int = 1
    max_bound_m: float = 50.0
    candidate_p0_dbm: float | None = None
    candidate_gamma: float | None = None
    candidate_sigma_db: float | None = None

    def __post_init__(self) -> None:
        for name in ("min_distance_m", "cell_m", "candidate_cell_m", "max_bound_m", "rssi_rate_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"survey.{name} must be a positive number, got {value}")
        if self.min_samples_per_ap < 3:
            raise ValueError("survey.min_samples_per_ap must be >= 3 (P0, γ and σ)")
        if self.n_samples < 1:
            raise ValueError("survey.n_samples must be >= 1")
        if self.candidate_sigma_db is not None and not self.candidate_sigma_db > 0.0:
            raise ValueError("survey.candidate_sigma_db must be > 0 (or null: the APs' mean)")


def survey_params_from_dict(data: Mapping[str, Any]) -> SurveyParams:
    """Parameters from JSON; unknown keys are refused by name, missing ones default."""
    known = {f.name for f in fields(SurveyParams)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"survey: unknown field(s) {', '.join(unknown)}; known: {sorted(known)}")
    return SurveyParams(**dict(data))


@dataclass(frozen=True, slots=True)
class SurveySample:
    time_s: float
    x_m: float
    y_m: float
    heading_rad: float
    ap: str
    rssi_dbm: float
    pose_source: PoseSource = "true"


@dataclass(frozen=True, slots=True)
class ApFit:
    """One AP's fitted model: P0 (dBm at 1 m), γ, σ (dB), from ``n_samples`` between
    ``min_distance_m`` and ``max_distance_m`` of it; ``*_se``: the standard errors of P0 and
    γ (the least-squares covariance σ_i² (AᵀWA)⁻¹ with each row weighted by 1/σ_i²)."""

    name: str
    x_m: float
    y_m: float
    p0_dbm: float
    gamma: float
    sigma_db: float
    n_samples: int
    min_distance_m: float
    max_distance_m: float
    p0_se_db: float = math.nan
    gamma_se: float = math.nan

    def access_point(self) -> AccessPoint:
        return AccessPoint(self.name, self.x_m, self.y_m, self.p0_dbm, self.gamma, self.sigma_db)


@dataclass(frozen=True, slots=True)
class SurveyFit:
    """The fits (APs with enough samples), the loss per wall (dB, None when not fitted),
    and the APs left out with the reason."""

    aps: tuple[ApFit, ...]
    wall_loss_db: float | None
    skipped: tuple[tuple[str, str], ...] = ()
    wall_loss_se_db: float | None = None


@dataclass
class Survey:
    """Samples as they come (append-only); :meth:`arrays` gives them by column."""

    samples: list[SurveySample] = field(default_factory=list)

    def add(self, sample: SurveySample) -> None:
        self.samples.append(sample)

    def extend(self, samples: Iterable[SurveySample]) -> None:
        self.samples.extend(samples)

    def __len__(self) -> int:
        return len(self.samples)

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for s in self.samples:
            out[s.ap] = out.get(s.ap, 0) + 1
        return out


def _ccw(ax: Any, ay: Any, bx: Any, by: Any, cx: Any, cy: Any) -> Any:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _points_in_polygon(x: FloatArray, y: FloatArray, pts: Sequence[tuple[float, float]]) -> Any:
    inside = np.zeros(x.shape, dtype=bool)
    n = len(pts)
    for i in range(n):
        xa, ya = pts[i]
        xb, yb = pts[(i - 1) % n]
        if ya == yb:
            continue
        straddles = (ya > y) != (yb > y)
        x_cross = xa + (y - ya) * (xb - xa) / (yb - ya)
        inside ^= straddles & (x < x_cross)
    return inside


def _segments_cross(
    a: FloatArray, b: FloatArray, p: tuple[float, float], q: tuple[float, float]
) -> Any:
    """Whether each segment a[k]-b[k] crosses p-q (touching counts), as the simulator's."""
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    d1 = _ccw(p[0], p[1], q[0], q[1], ax, ay)
    d2 = _ccw(p[0], p[1], q[0], q[1], bx, by)
    d3 = _ccw(ax, ay, bx, by, p[0], p[1])
    d4 = _ccw(ax, ay, bx, by, q[0], q[1])
    return (d1 * d2 <= 0.0) & (d3 * d4 <= 0.0) & ~((d1 == 0.0) & (d2 == 0.0))


def walls_crossed_many(obstacles: Sequence[Obstacle], a: FloatArray, b: FloatArray) -> Any:
    """How many obstacles each straight segment a[k]-b[k] (world m, (n, 2)) meets: the
    vectorised :func:`core.sim.sensors.walls_crossed` (a disc when the segment passes within
    its radius, a polygon when an end is inside or an edge is crossed, a polyline when one
    of its segments is crossed)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    count = np.zeros(a.shape[0], dtype=np.int64)
    if a.shape[0] == 0:
        return count
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    for o in obstacles:
        pts = o.points
        if o.kind == "circle":
            c = np.asarray(pts[0], dtype=np.float64)
            d = b - a
            length_sq = np.einsum("ij,ij->i", d, d)
            t = np.where(
                length_sq > 0.0,
                np.einsum("ij,ij->i", c - a, d) / np.where(length_sq > 0.0, length_sq, 1.0),
                0.0,
            )
            t = np.clip(t, 0.0, 1.0)
            nearest = a + t[:, None] * d
            count += np.hypot(*(nearest - c).T) <= o.radius_m
            continue
        box = np.asarray(pts, dtype=np.float64)
        bmin, bmax = box.min(axis=0), box.max(axis=0)
        near = np.all(hi >= bmin, axis=1) & np.all(lo <= bmax, axis=1)
        if not near.any():
            continue
        an, bn = a[near], b[near]
        hit = np.zeros(an.shape[0], dtype=bool)
        if o.kind == "polygon":
            hit |= _points_in_polygon(an[:, 0], an[:, 1], pts)
            hit |= _points_in_polygon(bn[:, 0], bn[:, 1], pts)
            ring = (*pts, pts[0])
        else:
            ring = pts
        for p, q in itertools.pairwise(ring):
            hit |= _segments_cross(an, bn, p, q)
        count[np.flatnonzero(near)] += hit
    return count


def fit_survey(
    samples: Sequence[SurveySample],
    access_points: Sequence[AccessPoint],
    obstacles: Sequence[Obstacle] = (),
    params: SurveyParams | None = None,
) -> SurveyFit:
    """Least-squares (P0_i, γ_i) of every AP with enough samples, L when walls are crossed,
    and each AP's residual σ_i (module docstring). APs heard but not in ``access_points``
    (their position unknown) and APs with too few samples or one distance are skipped."""
    p = params or SurveyParams()
    by_name = {ap.name: ap for ap in access_points}
    groups: dict[str, list[SurveySample]] = {}
    skipped: list[tuple[str, str]] = []
    for s in samples:
        if math.isfinite(s.rssi_dbm) and math.isfinite(s.x_m) and math.isfinite(s.y_m):
            groups.setdefault(s.ap, []).append(s)
    used: list[tuple[AccessPoint, FloatArray, FloatArray, Any]] = []
    for name in sorted(groups):
        rows = groups[name]
        ap = by_name.get(name)
        if ap is None:
            skipped.append((name, "not an access point of the map (its position is unknown)"))
            continue
        if len(rows) < p.min_samples_per_ap:
            skipped.append((name, f"{len(rows)} samples, fewer than {p.min_samples_per_ap}"))
            continue
        xy = np.array([(s.x_m, s.y_m) for s in rows], dtype=np.float64)
        z = np.array([s.rssi_dbm for s in rows], dtype=np.float64)
        d = np.maximum(np.hypot(xy[:, 0] - ap.x_m, xy[:, 1] - ap.y_m), p.min_distance_m)
        if float(np.ptp(np.log10(d))) < 1e-3:
            skipped.append((name, "every sample at the same distance: drive nearer and farther"))
            continue
        walls = (
            walls_crossed_many(obstacles, np.broadcast_to([ap.x_m, ap.y_m], xy.shape), xy)
            if obstacles and p.fit_wall_loss
            else np.zeros(len(rows), dtype=np.int64)
        )
        used.append((ap, d, z, walls))
    if not used:
        return SurveyFit((), None, tuple(skipped))
    m = len(used)
    n = sum(len(z) for _, _, z, _ in used)
    with_walls = any(int(w.max()) > 0 for *_, w in used)
    A = np.zeros((n, 2 * m + (1 if with_walls else 0)))
    y = np.empty(n)
    row = 0
    for i, (_, d, z, w) in enumerate(used):
        k = len(z)
        A[row : row + k, i] = 1.0
        A[row : row + k, m + i] = -10.0 * np.log10(d)
        if with_walls:
            A[row : row + k, 2 * m] = -w
        y[row : row + k] = z
        row += k
    theta, *_ = np.linalg.lstsq(A, y, rcond=None)
    residual = y - A @ theta
    # Each AP's σ: its residuals over its share of the degrees of freedom (two of its own,
    # and the shared wall loss spread over all samples).
    wall_dof = (1.0 / n) if with_walls else 0.0
    fits: list[ApFit] = []
    row = 0
    for i, (ap, d, z, _) in enumerate(used):
        k = len(z)
        r = residual[row : row + k]
        row += k
        dof = max(k - 2.0 - wall_dof * k, 1.0)
        fits.append(
            ApFit(
                ap.name,
                ap.x_m,
                ap.y_m,
                float(theta[i]),
                float(theta[m + i]),
                math.sqrt(float(r @ r) / dof),
                k,
                float(d.min()),
                float(d.max()),
            )
        )
    # Covariance of the estimate with each row weighted by its AP's residual variance.
    weights = np.concatenate(
        [
            np.full(len(z), 1.0 / max(f.sigma_db, 1e-9) ** 2)
            for f, (_, _, z, _) in zip(fits, used, strict=True)
        ]
    )
    info = A.T @ (A * weights[:, None])
    try:
        cov = np.linalg.inv(info)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(A.shape[1], math.nan)
    fits = [
        replace(f, p0_se_db=float(se[i]), gamma_se=float(se[m + i])) for i, f in enumerate(fits)
    ]
    wall = float(theta[2 * m]) if with_walls else None
    wall_se = float(se[2 * m]) if with_walls else None
    return SurveyFit(tuple(fits), wall, tuple(skipped), wall_se)


def survey_csv(samples: Sequence[SurveySample]) -> str:
    """One sample a row, the header :data:`CSV_COLUMNS`."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for s in samples:
        w.writerow(
            (
                f"{s.time_s:.3f}",
                f"{s.x_m:.4f}",
                f"{s.y_m:.4f}",
                f"{s.heading_rad:.5f}",
                s.ap,
                f"{s.rssi_dbm:.3f}",
                s.pose_source,
            )
        )
    return out.getvalue()


def survey_json(
    samples: Sequence[SurveySample],
    fit: SurveyFit | None,
    params: SurveyParams,
    extra: Mapping[str, object] | None = None,
) -> dict[str, object]:
    """The survey as plain data: parameters, fits, and the samples by column."""
    columns: dict[str, list[object]] = {c: [] for c in CSV_COLUMNS}
    for s in samples:
        for c in CSV_COLUMNS:
            columns[c].append(getattr(s, c))
    out: dict[str, object] = {
        "type": "nfnav.survey",
        "version": 1,
        "params": asdict(params),
        "fits": [] if fit is None else [asdict(a) for a in fit.aps],
        "wall_loss_db": None if fit is None else fit.wall_loss_db,
        "skipped": [] if fit is None else [{"ap": a, "reason": r} for a, r in fit.skipped],
        "n_samples": len(samples),
        "samples": columns,
    }
    if extra:
        out.update(extra)
    safe: dict[str, object] = _json_safe(out)
    return safe


def _json_safe(value: Any) -> Any:
    """NaN and infinities (JSON has neither) become null."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value
