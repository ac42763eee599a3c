"""What the store hands out: a finished run's summary (:class:`RunRecord`) and lists of them.

One record per run, built by :mod:`server.store.summary` when the run ends: the state's
``last_run``, a row of the ``runs`` table, an item of ``GET /api/runs``. Times are UTC in ISO
8601 (``2026-12-18T09:30:00.123Z``); ``time_s`` is simulated (or the robot's) time; the series
holds at most :data:`SERIES_POINTS` points, evenly spread over the run.

``result`` is ``reached`` or why the run ended without reaching the goal: ``stopped`` (stop,
e-stop or mode stop by the operator), ``collision`` (a stop on a collision), ``reset``,
``map_changed`` (another map loaded mid-run), ``fault`` (the loop stopped the robot),
``link_lost`` (the robot's driver stopped it) or ``shutdown`` (the server stopped mid-run);
``reason`` says it in words.
"""

from __future__ import annotations

from typing import Literal, get_args

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "RESULTS",
    "SERIES_POINTS",
    "RunGoal",
    "RunList",
    "RunRecord",
    "RunResult",
    "RunSeries",
    "RunStart",
]

RunResult = Literal[
    "reached", "stopped", "collision", "reset", "map_changed", "fault", "link_lost", "shutdown"
]
RESULTS: tuple[str, ...] = get_args(RunResult)
SERIES_POINTS = 200
"""The most points a run's series keeps."""


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RunStart(_Record):
    """Where the robot stood when the run began (``name``: the map's start it stood on, or
    empty when it began elsewhere)."""

    name: str
    x_m: float
    y_m: float
    heading_rad: float


class RunGoal(_Record):
    name: str
    x_m: float
    y_m: float


class RunSeries(_Record):
    """The run over time, for a plot: parallel lists of at most 200 points."""

    t_s: list[float] = Field(description="time since the run began (s)")
    speed_mps: list[float] = Field(description="speed over the ground (m/s)")
    x_m: list[float]
    y_m: list[float]


class RunRecord(_Record):
    """A finished run (see :mod:`server.store.records`)."""

    id: int
    started_utc: str
    ended_utc: str
    map: str
    robot: str
    controller: str
    planner: str
    result: RunResult
    reason: str
    time_s: float
    path_length_m: float
    collisions: int
    escapes: int
    start: RunStart
    goal: RunGoal | None
    params_version: int
    recording: str | None = Field(description="the recording's file name, when one was made")
    series: RunSeries


class RunList(_Record):
    """``GET /api/runs``: one page of the history, newest first, and how many match."""

    runs: list[RunRecord]
    total: int
