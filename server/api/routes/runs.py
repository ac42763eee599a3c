"""The run history (:mod:`server.store`): list and filter the finished runs, read one, run
one again.

``GET /api/runs`` answers the newest first, ``limit`` from ``offset``, with ``total`` (how many
match); the filters are exact names (``map``, ``controller``, ``planner``, ``result``) and a
UTC date or date-time for ``since`` (runs started then or later) and ``until`` (before it; a
date means up to the end of that day). ``POST /api/runs/{id}/again`` (token and lease) loads
that run's map, controller, planner, start and goal and starts it
(:func:`server.store.again.run_again` says what it refuses).
"""

from __future__ import annotations

import asyncio
from datetime import UTC, date, datetime, timedelta
from typing import Annotated

from fastapi import APIRouter, Path, Query

from server.api.deps import Actor, LiveOnly, SessionDep, StoreDep, Viewer
from server.api.responses import errors
from server.errors import InvalidInputError, NotFoundError
from server.session import RobotSession
from server.store import RunFilter, RunList, RunRecord, RunResult
from server.store.again import run_again

router = APIRouter(prefix="/api/runs", tags=["runs"], dependencies=[Viewer], responses=errors(401))

_MAX_LIMIT = 500
_MAX_OFFSET = 1_000_000_000
_MAX_ID = 2**62
_NAME = Query(max_length=200)
RunId = Annotated[int, Path(ge=1, le=_MAX_ID, description="the run's id (GET /api/runs)")]


def _utc(text: str | None, field: str, *, end: bool) -> str | None:
    """An ISO date or date-time as the store writes times (a date: its start, or with
    ``end`` the next day's)."""
    if text is None:
        return None
    try:
        if len(text) == 10:
            day = date.fromisoformat(text)
            when = datetime(day.year, day.month, day.day, tzinfo=UTC)
            if end:
                when += timedelta(days=1)
        else:
            when = datetime.fromisoformat(text)
            when = when.replace(tzinfo=UTC) if when.tzinfo is None else when.astimezone(UTC)
    except (ValueError, OverflowError):
        raise InvalidInputError(
            f"{field} {text!r}: give a UTC date (2026-12-18) or date-time (2026-12-18T09:30:00Z)"
        ) from None
    return when.isoformat(timespec="milliseconds").replace("+00:00", "Z")


@router.get("", responses=errors(422))
async def list_runs(
    session: SessionDep,
    map: Annotated[str | None, _NAME] = None,
    controller: Annotated[str | None, _NAME] = None,
    planner: Annotated[str | None, _NAME] = None,
    result: RunResult | None = None,
    since: Annotated[
        str | None, Query(max_length=40, description="UTC date or date-time: started then or later")
    ] = None,
    until: Annotated[
        str | None, Query(max_length=40, description="UTC date or date-time: started before")
    ] = None,
    limit: Annotated[int, Query(ge=1, le=_MAX_LIMIT)] = 50,
    offset: Annotated[int, Query(ge=0, le=_MAX_OFFSET)] = 0,
) -> RunList:
    """The finished runs, newest first, filtered; ``total`` counts every match."""
    where = RunFilter(
        map=map,
        controller=controller,
        planner=planner,
        result=result,
        since_utc=_utc(since, "since", end=False),
        until_utc=_utc(until, "until", end=True),
    )
    runs, total = await asyncio.to_thread(
        session.datastore.list_runs, where, limit=limit, offset=offset
    )
    return RunList(runs=[RunRecord.model_validate(r) for r in runs], total=total)


def _stored(session: RobotSession, run_id: int) -> RunRecord:
    found = session.datastore.get_run(run_id)
    if found is None:
        raise NotFoundError(f"no run {run_id}: GET /api/runs lists them")
    return RunRecord.model_validate(found)


@router.get("/{run_id}", responses=errors(404, 422))
async def get_run(session: SessionDep, run_id: RunId) -> RunRecord:
    """One finished run: its summary, series and parameters version."""
    return await asyncio.to_thread(_stored, session, run_id)


@router.post("/{run_id}/again", dependencies=[LiveOnly], responses=errors(404, 409, 422))
async def again(session: SessionDep, maps: StoreDep, who: Actor, run_id: RunId) -> RunRecord:
    """Load the run's map, controller, planner, start and goal, and start it; answers the
    stored run (the new one is summarised when it ends)."""
    run = await asyncio.to_thread(_stored, session, run_id)
    await asyncio.to_thread(run_again, session, maps, run, who)
    return run
