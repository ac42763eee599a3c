"""The WiFi survey of the console: RSSI recorded while the robot is driven, the fits, the
bound heat map and the one-more-AP suggestion (:mod:`core.loc.survey`, :mod:`core.loc.coverage`).

``start`` begins a survey on the map loaded now; every control cycle after it
(:meth:`SurveyRecorder.after_cycle`, in the control thread under the session's lock) takes
the RSSI readings that came in and the pose they were heard at, whatever drives the robot
(an auto run, teleop). Where they come from:

* ``sim``: a survey receiver on the simulator: the simulator's own RSSI model
  (:class:`core.sim.sensors.SensorSuite`, the session's sensor parameters) read at
  ``SurveyParams.rssi_rate_hz`` from the true motion, its own seeded random stream; the
  pose is the simulator's true pose. The planted models (the map's APs and the wall loss)
  are the ``truth`` of the answer, to check the fit against.
* ``hub``: a robot's sensor hub: each AP's newest reading once, at the localiser's estimate.

``stop`` ends it; the survey stays (for the fits, the heat map and the export) until the
next ``start``, and is saved in the session's data store (:mod:`server.store`, a SQLite
file with ``serve --data-dir``, else in memory) under the map's name.
Readers copy the samples under the lock and fit outside it, so the loop never waits for a fit.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import asdict, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from core.loc.coverage import BoundGrid, bound_grid, candidate_ap, suggest_access_point
from core.loc.survey import (
    PoseSource,
    SurveyFit,
    SurveyParams,
    SurveySample,
    fit_survey,
    survey_csv,
    survey_json,
)
from core.maps.model import AccessPoint, Map
from core.sim.sensors import SensorParams, SensorSuite, motion_of, world_map_sensors
from server.errors import InvalidInputError, NotAllowedError
from server.schemas import _Model

if TYPE_CHECKING:
    from server.session import RobotSession

__all__ = [
    "HeatmapOut",
    "SuggestOut",
    "SurveyApFit",
    "SurveyOut",
    "SurveyRecorder",
    "SurveySnapshot",
]

SurveySource = Literal["sim", "hub"]
_PLOT_POINTS = 300  # per AP, in the answer's RSSI-against-distance plot
_MAX_SAMPLES = 500_000


class SurveyApFit(_Model):
    name: str
    x_m: float
    y_m: float
    p0_dbm: float = Field(description="fitted power at 1 m")
    gamma: float = Field(description="fitted path-loss exponent")
    sigma_db: float = Field(description="residual standard deviation")
    n_samples: int
    min_distance_m: float
    max_distance_m: float
    p0_se_db: float | None = Field(description="standard error of p0_dbm")
    gamma_se: float | None = Field(description="standard error of gamma")


class SurveyTruthAp(_Model):
    name: str
    x_m: float
    y_m: float
    p0_dbm: float
    gamma: float
    sigma_db: float


class SurveyTruth(_Model):
    """The simulator's planted RSSI model (only when the survey runs on the simulator)."""

    aps: list[SurveyTruthAp]
    wall_loss_db: float


class SurveyPlotAp(_Model):
    name: str
    distance_m: list[float] = Field(description="at most 300 samples, evenly thinned")
    rssi_dbm: list[float]


class SurveySkip(_Model):
    ap: str
    reason: str


class SurveyOut(_Model):
    """The survey (``GET /api/survey`` and the answer of start and stop)."""

    type: Literal["survey"] = "survey"
    active: bool
    source: SurveySource | None = Field(description="where the readings come from")
    pose_source: PoseSource | None
    map: str | None = Field(description="the map the survey was made on")
    started_s: float | None = Field(description="the backend's clock at the start")
    elapsed_s: float
    n_samples: int
    counts: dict[str, int] = Field(description="samples per AP")
    fits: list[SurveyApFit]
    wall_loss_db: float | None = Field(description="fitted loss per wall crossed")
    wall_loss_se_db: float | None
    skipped: list[SurveySkip] = Field(description="APs not fitted, and why")
    truth: SurveyTruth | None
    plot: list[SurveyPlotAp]
    saved: bool = Field(description="the stopped survey is in the data store")


class HeatmapOut(_Model):
    """The RSSI position-error bound (CRLB, m) per cell, rows from ``y0_m`` upwards."""

    type: Literal["survey_heatmap"] = "survey_heatmap"
    x0_m: float
    y0_m: float
    cell_m: float
    rows: int
    cols: int
    bound_m: list[float] = Field(
        description="row-major, rows*cols values; an unobservable cell is max_bound_m"
    )
    max_bound_m: float
    mean_bound_m: float
    aps: list[SurveyTruthAp] = Field(description="the models used (fitted, else the map's)")
    candidate: SurveyTruthAp | None
    compute_ms: float


class SuggestOut(_Model):
    type: Literal["survey_suggest"] = "survey_suggest"
    x_m: float
    y_m: float
    mean_bound_m: float = Field(description="the mean bound with the suggested AP")
    base_mean_bound_m: float = Field(description="the mean bound of the APs there are")
    ap: SurveyTruthAp
    candidates: int
    compute_ms: float


def _ap_out(ap: AccessPoint) -> SurveyTruthAp:
    return SurveyTruthAp(
        name=ap.name, x_m=ap.x_m, y_m=ap.y_m, p0_dbm=ap.p0_dbm, gamma=ap.gamma, sigma_db=ap.sigma_db
    )


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


class SurveyRecorder:
    """See the module docstring. Routes call ``start``/``stop``/``snapshot`` under the
    session's lock; the control thread calls ``after_cycle`` under it."""

    def __init__(self, params: SurveyParams | None = None, seed: int = 0) -> None:
        self.params = params or SurveyParams()
        self.seed = seed
        self.active = False
        self.samples: list[SurveySample] = []
        self.map: Map | None = None
        self.source: SurveySource | None = None
        self.pose_source: PoseSource | None = None
        self.started_s: float | None = None
        self.elapsed_s = 0.0
        self.truth_wall_loss_db: float | None = None
        self.saved = False
        self._suite: SensorSuite | None = None
        self._sensor_params: SensorParams | None = None
        self._rng = np.random.default_rng(seed)
        self._last_t = -math.inf
        self._hub_seen_s: dict[str, float] = {}
        self._fit_lock = threading.Lock()
        self._fit_cache: tuple[int, int, SurveyFit] | None = None

    # -- the routes (under the session's lock) ----------------------------------------------
    def start(self, session: RobotSession, who: str) -> None:
        if self.active:
            raise NotAllowedError(
                "a survey is already recording: stop it first (POST /api/survey/stop)"
            )
        world_map = session.map
        if not world_map.access_points:
            raise NotAllowedError(
                f"the map {world_map.name!r} has no access points: load a map with some "
                "(e.g. autolab16) or add them to the map's access_points"
            )
        backend = session.backend
        if getattr(backend, "sim", None) is not None:
            base = getattr(backend, "sensor_params", None) or SensorParams()
            self._sensor_params = replace(
                base, rssi=replace(base.rssi, rate_hz=self.params.rssi_rate_hz)
            )
            self.source, self.pose_source = "sim", "true"
            self.truth_wall_loss_db = base.rssi.wall_attenuation_db
            self._suite = None
        elif getattr(getattr(backend, "robot", None), "hub", None) is not None:
            self.source, self.pose_source = "hub", "estimate"
            self.truth_wall_loss_db = None
        else:
            raise NotAllowedError(
                "nothing reads RSSI here: survey in the simulator, or connect a sensor hub"
            )
        self.samples = []
        self.map = world_map
        self.active = True
        self.saved = False
        self.started_s = backend.time_s
        self.elapsed_s = 0.0
        self._last_t = -math.inf
        self._hub_seen_s = {}
        self._fit_cache = None
        session.mark("survey", f"started on {world_map.name} ({self.source})", who)
        session.touch()

    def stop(self, session: RobotSession, who: str) -> None:
        if not self.active:
            raise NotAllowedError("no survey is recording: start one (POST /api/survey/start)")
        self.active = False
        if self.started_s is not None:
            self.elapsed_s = session.backend.time_s - self.started_s
        session.mark("survey", f"stopped: {len(self.samples)} samples", who)
        self._suite = None
        session.touch()

    def save(self, session: RobotSession, snap: SurveySnapshot, fit: SurveyFit) -> None:
        """Into the data store, under the map's name (the stop route calls it)."""
        store = getattr(session, "datastore", None)
        if store is None or not hasattr(store, "save_survey"):
            return
        doc = survey_json(
            snap.samples, fit, snap.params, {"map": snap.map.name, "saved_unix_s": time.time()}
        )
        store.save_survey(snap.map.name, doc)
        self.saved = True

    # -- the control cycle (control thread, under the session's lock) ------------------------
    def after_cycle(self, session: RobotSession) -> None:
        """Take this cycle's readings (never raises: a survey must not stop the loop)."""
        if not self.active or len(self.samples) >= _MAX_SAMPLES:
            return
        try:
            if self.source == "sim":
                self._from_sim(session)
            elif self.source == "hub":
                self._from_hub(session)
        except Exception as exc:  # the loop goes on; the survey says why
            self.active = False
            session.mark("survey", f"stopped: {type(exc).__name__}: {exc}", "survey", warning=True)

    def _from_sim(self, session: RobotSession) -> None:
        sim = getattr(session.backend, "sim", None)
        if sim is None or self.map is None or self._sensor_params is None:
            return
        t = sim.time_s
        if self._suite is None or t < self._last_t:
            # A new run moved the clock back (or the first cycle): a fresh receiver.
            self._suite = world_map_sensors(
                self.map, session.robot, self._sensor_params, self._rng.spawn(1)[0]
            )
        self._last_t = t
        frame = self._suite.poll(motion_of(sim))
        if frame.rssi is None:
            return
        p = sim.pose
        for name, dbm in frame.rssi.dbm:
            self.samples.append(
                SurveySample(frame.rssi.time_s, p.x_m, p.y_m, p.heading_rad, name, dbm, "true")
            )

    def _from_hub(self, session: RobotSession) -> None:
        loop = session.backend.loop
        reading = getattr(loop, "last_reading", None)
        hub = getattr(reading, "hub", None)
        estimate = loop.estimate
        if hub is None or estimate is None:
            return
        p = estimate.pose
        t = session.backend.time_s
        for ap, heard in hub.rssi.items():
            stamp = float(heard.host_time_s)
            if stamp > self._hub_seen_s.get(ap, -math.inf):
                self._hub_seen_s[ap] = stamp
                s = heard.sample
                self.samples.append(
                    SurveySample(t, p.x_m, p.y_m, p.heading_rad, s.ap_id, s.dbm, "estimate")
                )

    # -- readers: snapshot under the lock, compute outside -----------------------------------
    def snapshot(self, session: RobotSession) -> SurveySnapshot:
        world_map = session.map
        return SurveySnapshot(self, self.map or world_map, session.backend.time_s)

    def fit(self, snap: SurveySnapshot) -> SurveyFit:
        key = (id(snap.map), len(snap.samples))
        with self._fit_lock:
            cached = self._fit_cache
            if cached is not None and cached[:2] == key:
                return cached[2]
        fit = fit_survey(snap.samples, snap.map.access_points, snap.map.obstacles, snap.params)
        with self._fit_lock:
            self._fit_cache = (*key, fit)
        return fit

    def out(self, snap: SurveySnapshot, fit: SurveyFit) -> SurveyOut:
        counts: dict[str, int] = {}
        for s in snap.samples:
            counts[s.ap] = counts.get(s.ap, 0) + 1
        truth = None
        if snap.source == "sim" and snap.wall_loss_db is not None:
            truth = SurveyTruth(
                aps=[_ap_out(a) for a in snap.map.access_points], wall_loss_db=snap.wall_loss_db
            )
        return SurveyOut(
            active=snap.active,
            source=snap.source,
            pose_source=snap.pose_source,
            map=None if snap.source is None else snap.map.name,
            started_s=snap.started_s,
            elapsed_s=snap.elapsed_s,
            n_samples=len(snap.samples),
            counts=counts,
            fits=[
                SurveyApFit.model_validate(
                    {**asdict(a), "p0_se_db": _finite(a.p0_se_db), "gamma_se": _finite(a.gamma_se)}
                )
                for a in fit.aps
            ],
            wall_loss_db=fit.wall_loss_db,
            wall_loss_se_db=None if fit.wall_loss_se_db is None else _finite(fit.wall_loss_se_db),
            skipped=[SurveySkip(ap=a, reason=r) for a, r in fit.skipped],
            truth=truth,
            plot=_plot(snap),
            saved=snap.saved,
        )

    def models(self, snap: SurveySnapshot, fit: SurveyFit) -> list[AccessPoint]:
        """The fitted model of each AP of the map, its planned (map) model where unfitted."""
        fitted = {a.name: a.access_point() for a in fit.aps}
        return [fitted.get(a.name, a) for a in snap.map.access_points]

    def heatmap(
        self, snap: SurveySnapshot, fit: SurveyFit, candidate_xy_m: tuple[float, float] | None
    ) -> HeatmapOut:
        aps = self.models(snap, fit)
        b = snap.map.bounds
        cand = None
        if candidate_xy_m is not None:
            x, y = candidate_xy_m
            if not (b.xmin_m <= x <= b.xmax_m and b.ymin_m <= y <= b.ymax_m):
                raise InvalidInputError(
                    f"candidate ({x:g}, {y:g}) m is outside the map's bounds x {b.xmin_m:g}.."
                    f"{b.xmax_m:g}, y {b.ymin_m:g}..{b.ymax_m:g}: put it inside"
                )
            cand = candidate_ap(aps, x, y, snap.params)
        t0 = time.perf_counter()
        grid: BoundGrid = bound_grid([*aps, cand] if cand else aps, b, snap.params)
        ms = (time.perf_counter() - t0) * 1000.0
        rows, cols = grid.shape
        cap = snap.params.max_bound_m
        values = np.round(np.minimum(grid.bound_m, cap), 3).ravel().tolist()
        return HeatmapOut(
            x0_m=grid.x0_m,
            y0_m=grid.y0_m,
            cell_m=grid.cell_m,
            rows=rows,
            cols=cols,
            bound_m=values,
            max_bound_m=cap,
            mean_bound_m=grid.mean_bound_m,
            aps=[_ap_out(a) for a in aps],
            candidate=None if cand is None else _ap_out(cand),
            compute_ms=ms,
        )

    def suggest(self, snap: SurveySnapshot, fit: SurveyFit) -> SuggestOut:
        aps = self.models(snap, fit)
        t0 = time.perf_counter()
        s = suggest_access_point(aps, snap.map.bounds, snap.params)
        ms = (time.perf_counter() - t0) * 1000.0
        b, c = snap.map.bounds, snap.params.candidate_cell_m
        n = math.ceil((b.xmax_m - b.xmin_m) / c - 1e-9) * math.ceil(
            (b.ymax_m - b.ymin_m) / c - 1e-9
        )
        return SuggestOut(
            x_m=s.x_m,
            y_m=s.y_m,
            mean_bound_m=s.mean_bound_m,
            base_mean_bound_m=s.base_mean_bound_m,
            ap=_ap_out(s.access_point),
            candidates=n,
            compute_ms=ms,
        )

    def export(self, snap: SurveySnapshot, fit: SurveyFit, fmt: str) -> str | dict[str, object]:
        if fmt == "csv":
            return survey_csv(snap.samples)
        return survey_json(
            snap.samples,
            fit,
            snap.params,
            {"map": snap.map.name, "source": snap.source, "pose_source": snap.pose_source},
        )


class SurveySnapshot:
    """What a reader took under the lock: the samples and the survey's context."""

    def __init__(self, rec: SurveyRecorder, world_map: Map, now_s: float) -> None:
        self.samples = tuple(rec.samples)
        self.map = world_map
        self.active = rec.active
        self.source = rec.source
        self.pose_source = rec.pose_source
        self.started_s = rec.started_s
        self.elapsed_s = (
            (now_s - rec.started_s) if rec.active and rec.started_s is not None else rec.elapsed_s
        )
        self.wall_loss_db = rec.truth_wall_loss_db
        self.saved = rec.saved
        self.params = rec.params


def _plot(snap: SurveySnapshot) -> list[SurveyPlotAp]:
    by_ap: dict[str, list[SurveySample]] = {}
    for s in snap.samples:
        by_ap.setdefault(s.ap, []).append(s)
    where = {a.name: a for a in snap.map.access_points}
    out: list[SurveyPlotAp] = []
    for name in sorted(by_ap):
        ap = where.get(name)
        if ap is None:
            continue
        rows = by_ap[name]
        step = max(1, math.ceil(len(rows) / _PLOT_POINTS))
        kept = rows[::step]
        out.append(
            SurveyPlotAp(
                name=name,
                distance_m=[round(math.hypot(s.x_m - ap.x_m, s.y_m - ap.y_m), 3) for s in kept],
                rssi_dbm=[round(s.rssi_dbm, 2) for s in kept],
            )
        )
    return out
