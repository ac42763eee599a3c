"""The planning layer's obstacle layer: an inverse sonar model over the whole cone, in log-odds.

Frame: ``log_odds[row, col]``, row ``i`` along world y, column ``j`` along world x, square
cells of ``cell_m`` metres, cell (0, 0)'s lower-left corner at ``origin_xy_m`` (the
convention of :class:`core.nav.grid.CertaintyGrid` and :class:`core.nav.astar.OccupancyGrid`).
SI units throughout; sonar mounts are in the robot frame (x forward, y left) and are turned
into the world with the observation's pose.

Model (Elfes 1989, Moravec 1988; specular handling after Konolige 1997). A beam leaves
``o`` along the unit vector ``e`` with cone half-angle ``α`` and reads ``r``. For a cell
centre ``c``: ``ρ = |c - o|``, ``a = (c - o)·e`` (along), ``b = |(c - o) × e|`` (across).
The cell lies in the cone of half-angle ``β`` when ``a >= 0`` and ``b <= w_β(a) =
max(a·tan β, τ)``, ``τ = cell_m·√2/2`` (so a laser's 0.25° beam still marks the cells it
crosses). The reading is an *echo* when ``r < R_max`` (the sensor's no-echo range), a
*hit* when also ``r <= R_hit``, *trusted* when also ``r <= R_trust``; long and no-echo
readings are *suspect* (a specular bounce reads long).

- arc (hits only): the cells in the cone ``α`` with ``|ρ - r| <= h``, ``h = max(t,
  cell_m)/2`` for the arc thickness ``t``, and the cell holding the echo point ``o + r·e``.
  The echo came from one of them; cell ``k``'s share is ``s_k = g(u_k) · odds_k^κ`` with
  ``g(u) = exp(-u² / (2σ²))``, ``u = b / w_α(a)`` (0 on the axis, 1 at the edge; ``g = 1``
  for the echo cell), ``odds_k = exp(l_k)`` before the sweep and ``κ = explain_away``
  (cells already known free explain little of the echo, known walls much), and
  ``Δl_k = l_hit · w_r · n(r) · s_k / max_k s_k``; ``n(r) = min(1, A_ref / (2 r tan α))``
  spreads a wide arc's evidence over its cells (Moravec's normalisation);
- inside: the cells in the cone ``β`` with ``ρ < r_free``, ``r_free = r - t`` (at most
  ``R_clear`` when the reading is not a hit): ``Δl = l_free · w_f``;
- trusted readings: ``w_r = w_f = 1``, ``β = α``; suspect ones: ``w_r``, ``w_f`` = the
  ``suspect_*_weight`` values, ``β = α · suspect_cone_fraction``, and their free update
  skips an occupied cell whose surface (the principal axis of the occupied cells around
  it) the beam meets at more than ``specular_incidence_rad``: a specular miss explains
  the long reading, so it is no proof that the wall has gone;
- a sweep: ``l <- clamp(l + Σ_beams Δl, l_min, l_max)``: a cell on one beam's arc and
  inside another beam's cone gets both (free wins where ``|l_free|`` beats the arc's share,
  which keeps a doorway seen at an angle open); occupied means ``l >= l_occupied``.

Names: ``R_hit`` = ``max_hit_range_m``, ``R_trust`` = ``trust_range_m``, ``R_clear`` =
``far_clear_range_m``, ``t`` = ``arc_thickness_m``, ``σ`` = ``arc_sigma_fraction``,
``A_ref`` = ``arc_reference_m``; ranges in metres, angles in radians, log-odds
``l = ln(p / (1 - p))``.

The loop is :mod:`core.plan._sonar_layer_kernel` (numba; the same code runs as plain Python
without it). ``add_beams`` is the sensor-agnostic entry that ``update`` uses (a laser gives
its own half-angle and maximum range, and ``trusted_to_m``). ``changed_bounds`` reports the
box touched since the last call, so a costmap can refresh only that (as Nav2's layers do).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from core.plan import _sonar_layer_kernel as kernel
from core.robots import RobotSpec
from core.types import BoolArray, FloatArray, Observation

if TYPE_CHECKING:
    from core.plan.costmap import Frame

__all__ = ["SonarLayerParams", "SonarOccupancyLayer", "load_sonar_layer_params"]

PARAMS_FILE = Path(__file__).parent / "params" / "sonar_layer.json"
Bounds = tuple[int, int, int, int]


#: What every value must satisfy, as the error message says it, and the test.
_CHECKS: tuple[tuple[str, tuple[str, ...], Callable[[float], bool]], ...] = (
    ("> 0", ("cell_m", "l_hit", "l_max", "l_occupied", "max_hit_range_m", "trust_range_m",
             "far_clear_range_m", "arc_thickness_m", "arc_sigma_fraction", "arc_reference_m"),
     lambda v: v > 0.0),
    ("< 0", ("l_free", "l_min"), lambda v: v < 0.0),
    ("in [0, 1]", ("suspect_hit_weight", "suspect_free_weight"), lambda v: 0.0 <= v <= 1.0),
    ("in (0, 1]", ("suspect_cone_fraction",), lambda v: 0.0 < v <= 1.0),
    ("in (0, pi/2]", ("specular_incidence_rad",), lambda v: 0.0 < v <= 0.5 * math.pi),
    ("in [0, 2]", ("explain_away",), lambda v: 0.0 <= v <= 2.0),
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class SonarLayerParams:
    """The model's constants (see the module docstring); ``sonar_layer.json`` says why."""

    cell_m: float = 0.1
    l_hit: float = 0.85
    l_free: float = -0.4
    l_min: float = -2.0
    l_max: float = 3.5
    l_occupied: float = 1.0
    max_hit_range_m: float = 3.5
    trust_range_m: float = 2.5
    far_clear_range_m: float = 2.0
    arc_thickness_m: float = 0.1
    arc_sigma_fraction: float = 0.75
    arc_reference_m: float = 0.5
    suspect_hit_weight: float = 0.5
    suspect_free_weight: float = 0.5
    suspect_cone_fraction: float = 0.35
    specular_incidence_rad: float = 0.6981317007977318  # 40 deg
    explain_away: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"sonar_layer.{f.name}: must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"sonar_layer.{f.name}: must be finite, got {value}")
        for rule, names, ok in _CHECKS:
            for name in names:
                if not ok(getattr(self, name)):
                    raise ValueError(
                        f"sonar_layer.{name}: must be {rule}, got {getattr(self, name)}"
                    )
        if self.l_occupied > self.l_max:
            raise ValueError(
                f"sonar_layer.l_occupied ({self.l_occupied}) must not exceed l_max "
                f"({self.l_max}): no cell could ever be occupied"
            )
        if self.arc_thickness_m < 0.5 * self.cell_m:
            raise ValueError(
                f"sonar_layer.arc_thickness_m ({self.arc_thickness_m}) must be at least half "
                f"a cell ({0.5 * self.cell_m} m), or the arc and the free cone would overlap"
            )

    def model_vector(self) -> FloatArray:
        """The constants as the kernel reads them (indices in :mod:`_sonar_layer_kernel`)."""
        m = np.zeros(kernel.MODEL_SIZE, dtype=np.float64)
        k = kernel
        values = {
            k.L_HIT: self.l_hit, k.L_FREE: self.l_free, k.L_MIN: self.l_min,
            k.L_MAX: self.l_max, k.L_OCCUPIED: self.l_occupied,
            k.ARC_HALF_M: 0.5 * max(self.arc_thickness_m, self.cell_m),
            k.FREE_GAP_M: self.arc_thickness_m, k.SIGMA_FRACTION: self.arc_sigma_fraction,
            k.ARC_REFERENCE_M: self.arc_reference_m, k.EXPLAIN_AWAY: self.explain_away,
            k.SUSPECT_HIT_W: self.suspect_hit_weight, k.SUSPECT_FREE_W: self.suspect_free_weight,
            k.SUSPECT_CONE_FRACTION: self.suspect_cone_fraction,
            k.FAR_CLEAR_M: self.far_clear_range_m,
            k.COS_SPECULAR: math.cos(self.specular_incidence_rad),
        }  # fmt: skip
        for index, value in values.items():
            m[index] = value
        return m


def load_sonar_layer_params(path: str | Path | None = None) -> SonarLayerParams:
    """Load ``sonar_layer.json`` (or a file of the same format); errors name the field."""
    p = Path(path) if path is not None else PARAMS_FILE
    data: Any = json.loads(p.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or data.get("format") != "nfnav-sonar-layer":
        raise ValueError(f"{p}: not an nfnav-sonar-layer parameter file (format missing or wrong)")
    values = {k: v for k, v in data.items() if k not in {"format", "version", "comment"}}
    names = {f.name for f in fields(SonarLayerParams)} - {"specular_incidence_rad"}
    names.add("specular_incidence_deg")  # degrees in the file, radians inside
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"{p}: unknown keys {unknown}; expected some of {sorted(names)}")
    if "specular_incidence_deg" in values:
        deg = values.pop("specular_incidence_deg")
        if isinstance(deg, bool) or not isinstance(deg, int | float):
            raise ValueError(f"{p}: specular_incidence_deg: must be a number, got {deg!r}")
        values["specular_incidence_rad"] = math.radians(deg)
    try:
        return SonarLayerParams(**values)
    except ValueError as err:
        raise ValueError(f"{p}: {err}") from None


class SonarOccupancyLayer:
    """Log-odds occupancy from sonar (or laser) beams; see the module docstring.

    Call :meth:`reset` (or :meth:`reset_frame`) first: until then the frame is empty and
    every beam falls outside it. ``compiled=False`` runs the kernel as plain Python.
    """

    def __init__(
        self, robot: RobotSpec, params: SonarLayerParams | None = None, *, compiled: bool = True
    ) -> None:
        self.robot = robot
        self.params = params or SonarLayerParams()
        self._sweep = kernel.COMPILED if compiled and kernel.COMPILED else kernel.sweep
        self._any = kernel.ANY_COMPILED if compiled and kernel.ANY_COMPILED else kernel.any_at_least
        self._model = self.params.model_vector()
        #: Sonar mounts in the robot frame, one row (x_m, y_m, heading_rad) each.
        self._mounts = np.array(
            [(m.x_m, m.y_m, m.heading_rad) for m in robot.sonars], dtype=np.float64
        ).reshape(-1, 3)
        self._pose = np.zeros(3, dtype=np.float64)
        self._half_angle_rad = 0.5 * robot.sonar_cone_rad
        self._bounds = np.full(4, -1, dtype=np.intp)
        self.reset((0.0, 0.0), (0, 0))

    # -- frame ----------------------------------------------------------------------------
    def reset(self, origin_xy_m: tuple[float, float], shape: tuple[int, int]) -> None:
        """A new frame, nothing seen (all log-odds 0); the whole frame counts as changed."""
        rows, cols = int(shape[0]), int(shape[1])
        if rows < 0 or cols < 0:
            raise ValueError(f"frame shape must be >= 0 cells each way, got {shape}")
        self._origin_xy_m = (float(origin_xy_m[0]), float(origin_xy_m[1]))
        self.log_odds: FloatArray = np.zeros((rows, cols), dtype=np.float64)
        self._delta: FloatArray = np.zeros((rows, cols), dtype=np.float64)
        self._changed: Bounds | None = (0, rows, 0, cols) if rows and cols else None

    def reset_frame(self, frame: Frame) -> None:
        """:meth:`reset` on a costmap :class:`~core.plan.costmap.Frame` of the same cell size."""
        if abs(frame.cell_m - self.params.cell_m) > 1e-9:
            raise ValueError(
                f"the sonar layer has {self.params.cell_m} m cells, the frame {frame.cell_m} m: "
                "give both the same cell size"
            )
        self.reset(frame.origin_xy_m, frame.shape)

    @property
    def origin_xy_m(self) -> tuple[float, float]:
        return self._origin_xy_m

    @property
    def cell_m(self) -> float:
        return self.params.cell_m

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.log_odds.shape[0]), int(self.log_odds.shape[1])

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(row, column) of the cell holding a world point (may lie outside the frame)."""
        w = self.params.cell_m
        return (
            math.floor((y_m - self._origin_xy_m[1]) / w),
            math.floor((x_m - self._origin_xy_m[0]) / w),
        )

    # -- updates --------------------------------------------------------------------------
    def update(self, obs: Observation) -> None:
        """Add the observation's fresh sonar readings at or above the sonar's minimum range,
        and its laser scan when it carries one (:meth:`add_beams`, a cone of half a beam
        step, trusted to the laser's range)."""
        ranges = np.ascontiguousarray(obs.sonar_ranges_m, dtype=np.float64)
        fresh = np.ascontiguousarray(obs.sonar_fresh, dtype=np.bool_)
        n = self._mounts.shape[0]
        if ranges.shape != (n,) or fresh.shape != (n,):
            raise ValueError(
                f"observation has {ranges.size} sonar ranges and {fresh.size} fresh flags, "
                f"robot {self.robot.name} has {n} sonars"
            )
        pose, robot = self._pose, self.robot
        pose[0], pose[1], pose[2] = obs.pose.x_m, obs.pose.y_m, obs.pose.heading_rad
        sensor = (robot.sonar_min_range_m, self._half_angle_rad, robot.sonar_max_range_m)
        self._run(pose, self._mounts, ranges, fresh, *sensor)
        self._add_laser(obs)

    def _add_laser(self, obs: Observation) -> None:
        ranges, angles = obs.laser_ranges_m, obs.laser_angles_rad
        if ranges is None or angles is None or obs.laser_max_range_m <= 0.0:
            return
        pose = obs.pose
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        mx, my = obs.laser_origin_m
        n = len(ranges)
        step = abs(float(angles[1] - angles[0])) if n > 1 else math.radians(1.0)
        self.add_beams(
            np.full(n, pose.x_m + c * mx - s * my),
            np.full(n, pose.y_m + s * mx + c * my),
            pose.heading_rad + np.asarray(angles),
            np.asarray(ranges),
            0.5 * step,
            obs.laser_max_range_m,
            trusted_to_m=obs.laser_max_range_m,
        )

    def add_beams(
        self,
        origins_x_m: FloatArray,
        origins_y_m: FloatArray,
        headings_rad: FloatArray,
        ranges_m: FloatArray,
        half_angle_rad: float,
        max_range_m: float,
        *,
        trusted_to_m: float | None = None,
    ) -> None:
        """One sweep of beams (world origins and headings); ranges at or beyond
        ``max_range_m`` mean "no echo", NaN or non-positive ranges are skipped.

        ``trusted_to_m`` replaces the sonar's trust, hit and clearing ranges (``trust_range_m``,
        ``max_hit_range_m``, ``far_clear_range_m``) for these beams: a laser passes its own
        maximum range, since its long readings are not specular bounces."""
        ox, oy, heading, ranges = (
            np.ascontiguousarray(a, dtype=np.float64)
            for a in (origins_x_m, origins_y_m, headings_rad, ranges_m)
        )
        if ranges.ndim != 1 or any(a.shape != ranges.shape for a in (ox, oy, heading)):
            raise ValueError(
                "add_beams needs four 1-d arrays of one length, got shapes "
                f"{[a.shape for a in (ox, oy, heading, ranges)]}"
            )
        if not (0.0 < half_angle_rad < 0.5 * math.pi and max_range_m > 0.0):
            raise ValueError(
                f"add_beams: half_angle_rad must be in (0, pi/2) and max_range_m > 0, got "
                f"{half_angle_rad} and {max_range_m}"
            )
        # A zero pose: the kernel takes the beams' world origins and headings as mounts.
        beams = np.column_stack((ox, oy, heading))
        fresh = np.ones(ranges.shape, dtype=np.bool_)
        sensor = (0.0, half_angle_rad, max_range_m)
        self._run(np.zeros(3), beams, ranges, fresh, *sensor, trusted_to_m)

    def _run(self, pose: FloatArray, mounts: FloatArray, ranges: FloatArray, fresh: BoolArray,
             min_range_m: float, half_angle_rad: float, max_range_m: float,
             trusted_to_m: float | None = None) -> None:  # fmt: skip
        p, model = self.params, self._model
        trust_m, hit_m = p.trust_range_m, p.max_hit_range_m
        if trusted_to_m is not None:
            trust_m = hit_m = float(trusted_to_m)
            model = model.copy()
            model[kernel.FAR_CLEAR_M] = trust_m
        grid = (self.log_odds, self._delta, *self._origin_xy_m, p.cell_m)
        sensor = (min_range_m, half_angle_rad, max_range_m, trust_m, hit_m)
        self._sweep(*grid, pose, mounts, ranges, fresh, *sensor, model, self._bounds)
        b = self._bounds
        if b[0] >= 0:
            self._touch((int(b[0]), int(b[1]), int(b[2]), int(b[3])))

    def clear_disc(self, x_m: float, y_m: float, radius_m: float) -> None:
        """Forget (log-odds 0) every cell whose centre lies within ``radius_m`` of (x, y)."""
        if not (math.isfinite(x_m) and math.isfinite(y_m) and radius_m >= 0.0):
            return
        rows, cols = self.shape
        w = self.params.cell_m
        x0, y0 = self._origin_xy_m
        r0 = max(0, math.floor((y_m - radius_m - y0) / w))
        r1 = min(rows, math.floor((y_m + radius_m - y0) / w) + 1)
        c0 = max(0, math.floor((x_m - radius_m - x0) / w))
        c1 = min(cols, math.floor((x_m + radius_m - x0) / w) + 1)
        if r0 >= r1 or c0 >= c1:
            return
        cy = y0 + (np.arange(r0, r1) + 0.5) * w - y_m
        cx = x0 + (np.arange(c0, c1) + 0.5) * w - x_m
        disc = cy[:, None] ** 2 + cx[None, :] ** 2 <= radius_m * radius_m
        self.log_odds[r0:r1, c0:c1][disc] = 0.0
        self._touch((r0, r1, c0, c1))

    # -- reading ----------------------------------------------------------------------------
    def occupied(self) -> BoolArray:
        """Cells with log-odds at or above ``l_occupied``."""
        return self.log_odds >= self.params.l_occupied

    def occupied_box(self, r0: int, r1: int, c0: int, c1: int) -> BoolArray:
        """The cells [r0, r1) x [c0, c1) of :meth:`occupied` (a window, no full copy)."""
        return self.log_odds[r0:r1, c0:c1] >= self.params.l_occupied

    def occupied_within(self, x_m: float, y_m: float, radius_m: float) -> bool:
        """Whether an occupied cell's centre lies within ``radius_m`` of (x, y)."""
        x0, y0 = self._origin_xy_m
        p = self.params
        return bool(self._any(self.log_odds, p.l_occupied, x0, y0, p.cell_m, x_m, y_m, radius_m))

    def changed_bounds(self) -> Bounds | None:
        """The box (r0, r1, c0, c1; r1, c1 exclusive) changed since the last call, or None."""
        changed, self._changed = self._changed, None
        return changed

    def _touch(self, box: Bounds) -> None:
        o = self._changed or box
        self._changed = (min(o[0], box[0]), max(o[1], box[1]), min(o[2], box[2]), max(o[3], box[3]))
