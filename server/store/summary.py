"""The run summary: what a run was, built while it goes and stored when it ends.

:class:`RunTracker` follows one session. The session calls :meth:`~RunTracker.begin` when a
run begins (start, teleop or a single step from idle or finished, motion asked for again after
a stop; a no-op while a run is under way, so a resume after a pause continues it),
:meth:`~RunTracker.sample` every cycle with the robot's pose (a few additions: it runs in the
control loop), and :meth:`~RunTracker.end` when the run ends, with the result and the reason
(:mod:`server.store.records`; a stop whose reason names a collision is a ``collision``). The
end builds a :class:`~server.store.records.RunRecord`, keeps it as :attr:`~RunTracker.last`
(the state's ``last_run``) and queues it to the :class:`~server.store.db.DataStore`; nothing
here touches the disk or may raise into the loop.

Measures: ``time_s`` is the session's clock (simulated time, or the robot's) from begin to end;
``path_length_m`` the sum of the distances between the poses of successive cycles (the
simulator's true pose; a robot's odometry); ``collisions`` and ``escapes`` the simulator's
contact count and the navigator's escape count over the run. The series keeps every
``stride``-th cycle's point, halving itself and doubling the stride when it reaches twice
:data:`~server.store.records.SERIES_POINTS`, so it stays small however long the run; a
point's speed is the distance travelled since the previous point over the time it took.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from pydantic import ValidationError

from server.store.db import DataStore, utc_now
from server.store.records import SERIES_POINTS, RunRecord

if TYPE_CHECKING:
    from core.maps.model import Goal, Map, StartPose
    from core.robots import RobotSpec
    from core.types import Pose2D
    from server.backends import Backend
    from server.recording import RecordHub

__all__ = ["RunSource", "RunTracker", "thin_series"]

_log = logging.getLogger(__name__)
_ON_START_M = 0.05  # the robot stands on the map's start when this close to it
_DIGITS = 3  # mm, ms, mm/s in the series
_STOPS = ("stopped", "fault", "link_lost")  # results a collision stop may come as


class RunSource(Protocol):
    """What the tracker reads of a session (read-only)."""

    @property
    def backend(self) -> Backend: ...

    @property
    def robot(self) -> RobotSpec: ...

    @property
    def map(self) -> Map: ...

    @property
    def controller(self) -> str: ...

    @property
    def planner(self) -> str: ...

    @property
    def params_version(self) -> int: ...

    @property
    def recording(self) -> RecordHub: ...

    @property
    def start(self) -> StartPose: ...

    @property
    def goal(self) -> Goal | None: ...

    def navigator_explain(self) -> Mapping[str, object]: ...


def thin_series(
    columns: dict[str, list[float]], points: int = SERIES_POINTS
) -> dict[str, list[float]]:
    """At most ``points`` rows of the parallel ``columns``, evenly spread, first and last kept."""
    n = len(next(iter(columns.values()), []))
    if n <= points:
        return {k: list(v) for k, v in columns.items()}
    keep = sorted({round(i * (n - 1) / (points - 1)) for i in range(points)})
    return {k: [v[i] for i in keep] for k, v in columns.items()}


@dataclass(slots=True)
class _Run:
    started_utc: str
    t0_s: float
    start: dict[str, Any]
    map: str
    robot: str
    controller: str
    planner: str
    params_version: int
    recording: str | None
    collisions0: int
    escapes0: int
    x_m: float
    y_m: float
    path_m: float = 0.0
    stride: int = 1
    since_kept: int = 0
    kept_t_s: float = 0.0
    kept_path_m: float = 0.0
    series: dict[str, list[float]] = field(default_factory=dict)

    def keep(self, t_s: float) -> None:
        dt = t_s - self.kept_t_s
        speed = (self.path_m - self.kept_path_m) / dt if dt > 0 else 0.0
        s = self.series
        s["t_s"].append(round(t_s, _DIGITS))
        s["speed_mps"].append(round(speed, _DIGITS))
        s["x_m"].append(round(self.x_m, _DIGITS))
        s["y_m"].append(round(self.y_m, _DIGITS))
        self.kept_t_s, self.kept_path_m, self.since_kept = t_s, self.path_m, 0


def _collisions(backend: Backend) -> int:
    count = getattr(getattr(backend, "sim", None), "collisions", 0)
    return count if isinstance(count, int) else 0


def _escapes(session: RunSource) -> int:
    try:
        escape = session.navigator_explain().get("escape")
    except Exception:  # a navigator that cannot explain itself has no escapes to count
        _log.debug("explain failed while counting escapes", exc_info=True)
        return 0
    count = escape.get("count", 0) if isinstance(escape, Mapping) else 0
    return int(count) if isinstance(count, int | float) and math.isfinite(count) else 0


class RunTracker:
    """See the module docstring."""

    def __init__(
        self,
        session: RunSource,
        store: DataStore,
        params: Callable[[], Mapping[str, Any]] | None = None,
    ) -> None:
        self._session = session
        self._store = store
        self._params = params  # the parameter set in use, to store with its version
        self._run: _Run | None = None
        #: The summary of the last run that ended (a RunRecord's dict), None before.
        self.last: dict[str, Any] | None = None

    @property
    def active(self) -> bool:
        return self._run is not None

    def begin(self) -> None:
        """A run begins now (no-op while one is under way)."""
        if self._run is not None:
            return
        try:
            self._begin()
        except Exception:  # the run goes on without a summary
            _log.warning("the run summary could not begin", exc_info=True)

    def _begin(self) -> None:
        s = self._session
        pose = s.backend.pose
        on_start = math.hypot(pose.x_m - s.start.x_m, pose.y_m - s.start.y_m) <= _ON_START_M
        self._save_params()
        run = _Run(
            started_utc=utc_now(),
            t0_s=s.backend.time_s,
            start={
                "name": s.start.name if on_start else "",
                "x_m": pose.x_m,
                "y_m": pose.y_m,
                "heading_rad": pose.heading_rad,
            },
            map=s.map.name,
            robot=s.robot.name,
            controller=s.controller,
            planner=s.planner,
            params_version=s.params_version,
            recording=s.recording.current_file,
            collisions0=_collisions(s.backend),
            escapes0=_escapes(s),
            x_m=pose.x_m,
            y_m=pose.y_m,
            series={"t_s": [], "speed_mps": [], "x_m": [], "y_m": []},
        )
        run.keep(0.0)
        self._run = run

    def _save_params(self) -> None:
        """The parameter set in use, stored once per version (the run refers to it)."""
        version = self._session.params_version
        if self._params is None or version in self._store.params_saved:
            return
        self._store.save_params(version, self._params())

    def sample(self, time_s: float, pose: Pose2D) -> None:
        """The robot's pose after a cycle (the control loop: cheap, never raises)."""
        run = self._run
        if run is None:
            return
        x, y = pose.x_m, pose.y_m
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        run.path_m += math.hypot(x - run.x_m, y - run.y_m)
        run.x_m, run.y_m = x, y
        run.since_kept += 1
        if run.since_kept >= run.stride:
            run.keep(time_s - run.t0_s)
            if len(run.series["t_s"]) >= 2 * SERIES_POINTS:
                run.series = {k: v[::2] for k, v in run.series.items()}
                run.stride *= 2

    def end(self, result: str, reason: str) -> dict[str, Any] | None:
        """The run ends (no-op without one): its summary, kept as :attr:`last` and stored."""
        run, self._run = self._run, None
        if run is None:
            return None
        if result in _STOPS and "collision" in reason.lower():
            result = "collision"  # a stop on a collision, whoever stopped the robot
        try:
            record = self._summary(run, result, reason)
        except (ValidationError, ValueError, TypeError, AttributeError):
            _log.warning("the run summary could not be built", exc_info=True)
            return None
        self.last = record
        self._store.save_run(record)
        return record

    def _summary(self, run: _Run, result: str, reason: str) -> dict[str, Any]:
        s = self._session
        t_s = max(0.0, s.backend.time_s - run.t0_s)
        if run.series["t_s"][-1] < round(t_s, _DIGITS):
            run.keep(t_s)  # the last pose is in the series
        hub = s.recording
        goal = s.goal
        record = RunRecord.model_validate(
            {
                "id": self._store.allocate_run_id(),
                "started_utc": run.started_utc,
                "ended_utc": utc_now(),
                "map": run.map,
                "robot": run.robot,
                "controller": run.controller,
                "planner": run.planner,
                "result": result,
                "reason": reason,
                "time_s": round(t_s, _DIGITS),
                "path_length_m": round(run.path_m, _DIGITS),
                "collisions": max(0, _collisions(s.backend) - run.collisions0),
                "escapes": max(0, _escapes(s) - run.escapes0),
                "start": run.start,
                "goal": None
                if goal is None
                else {"name": goal.name, "x_m": goal.x_m, "y_m": goal.y_m},
                "params_version": run.params_version,
                "recording": hub.current_file if hub.recording else run.recording,
                "series": thin_series(run.series),
            }
        )
        return record.model_dump()
