"""The WiFi survey (:mod:`server.survey`).

``POST /api/survey/start`` (token and lease) records the RSSI of the map's access points
every cycle while the robot is driven (an auto run, teleop) until ``POST /api/survey/stop``,
which saves the survey in the data store. ``GET /api/survey`` is the count, each AP's fit
(P0, γ, σ and their standard errors), the wall loss, the simulator's planted models and a
thinned RSSI-against-distance plot; ``GET /api/survey/heatmap`` the position-error bound of
RSSI localisation per cell (fitted models, the map's where unfitted; ``candidate_x_m`` and
``candidate_y_m`` add one more AP there); ``GET /api/survey/suggest`` where one more AP
lowers the mean bound most; ``GET /api/survey/export?format=json|csv`` the samples.
"""

from __future__ import annotations

import asyncio
import re
from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse, PlainTextResponse

from server.api.deps import Actor, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.errors import InvalidInputError
from server.session import RobotSession
from server.survey import HeatmapOut, SuggestOut, SurveyOut, SurveySnapshot

router = APIRouter(
    prefix="/api/survey", tags=["survey"], dependencies=[Viewer], responses=errors(401)
)


async def _snapshot(session: RobotSession) -> SurveySnapshot:
    """The survey's samples, copied between two control cycles in a worker thread (the
    event loop never waits for a cycle)."""

    def take() -> SurveySnapshot:
        with session.between_cycles():
            return session.survey.snapshot(session)

    return await asyncio.to_thread(take)


def _start(session: RobotSession, who: str) -> SurveySnapshot:
    with session.between_cycles():
        session.survey.start(session, who)
        return session.survey.snapshot(session)


def _stop(session: RobotSession, who: str) -> SurveySnapshot:
    with session.between_cycles():
        session.survey.stop(session, who)
        return session.survey.snapshot(session)


@router.get("")
async def get_survey(session: SessionDep) -> SurveyOut:
    """The survey: samples per AP, the fits, the planted models in the simulator, a plot."""
    rec = session.survey
    snap = await _snapshot(session)
    fit = await asyncio.to_thread(rec.fit, snap)
    return rec.out(snap, fit)


@router.post("/start", dependencies=[LiveOnly], responses=errors(409, 422))
async def start_survey(session: SessionDep, who: Actor) -> SurveyOut:
    """Record from now on (409 while one records, or when the map has no access points)."""
    rec = session.survey
    snap = await asyncio.to_thread(_start, session, who)
    return rec.out(snap, await asyncio.to_thread(rec.fit, snap))


@router.post("/stop", dependencies=[LiveOnly], responses=errors(409, 422))
async def stop_survey(session: SessionDep, who: Actor) -> SurveyOut:
    """Stop recording; the survey is kept (and saved in the data store)."""
    rec = session.survey
    snap = await asyncio.to_thread(_stop, session, who)
    fit = await asyncio.to_thread(rec.fit, snap)
    await asyncio.to_thread(rec.save, session, snap, fit)
    snap = await _snapshot(session)
    return rec.out(snap, fit)


@router.get("/heatmap", responses=errors(422))
async def get_heatmap(
    session: SessionDep,
    candidate_x_m: Annotated[
        float | None,
        Query(description="x of one more AP (with candidate_y_m)", allow_inf_nan=False),
    ] = None,
    candidate_y_m: Annotated[
        float | None,
        Query(description="y of one more AP (with candidate_x_m)", allow_inf_nan=False),
    ] = None,
) -> HeatmapOut:
    """The bound (m) per cell and its mean; with a candidate AP added when given."""
    if (candidate_x_m is None) != (candidate_y_m is None):
        raise InvalidInputError(
            "candidate_x_m and candidate_y_m go together: give both (or neither)"
        )
    rec = session.survey
    snap = await _snapshot(session)
    fit = await asyncio.to_thread(rec.fit, snap)
    cand = (
        None if candidate_x_m is None or candidate_y_m is None else (candidate_x_m, candidate_y_m)
    )
    return await asyncio.to_thread(rec.heatmap, snap, fit, cand)


@router.get("/suggest")
async def get_suggestion(session: SessionDep) -> SuggestOut:
    """Where one more AP lowers the mean bound most, and the mean bound before and after."""
    rec = session.survey
    snap = await _snapshot(session)
    fit = await asyncio.to_thread(rec.fit, snap)
    return await asyncio.to_thread(rec.suggest, snap, fit)


@router.get(
    "/export",
    responses={
        **errors(422),
        200: {
            "description": "the survey as JSON (parameters, fits, samples by column) or CSV",
            "content": {"application/json": {}, "text/csv": {}},
        },
    },
    response_model=None,
)
async def export_survey(
    session: SessionDep,
    format: Annotated[Literal["json", "csv"], Query(description="json or csv")] = "json",
) -> JSONResponse | PlainTextResponse:
    """Download the survey: JSON or CSV (one sample a row)."""
    rec = session.survey
    snap = await _snapshot(session)
    fit = await asyncio.to_thread(rec.fit, snap)
    doc = rec.export(snap, fit, format)
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", snap.map.name)[:80] or "map"
    name = f"survey-{stem}.{format}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if isinstance(doc, str):
        return PlainTextResponse(doc, media_type="text/csv", headers=headers)
    return JSONResponse(doc, headers=headers)
