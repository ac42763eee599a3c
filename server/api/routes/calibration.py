"""The magnetometer calibration wizard (:mod:`server.calibration`).

``POST /api/calibration/start`` (token and lease) begins a turn: the wizard drives the robot
in place (``drive``, the default) or the operator turns it; ``GET /api/calibration`` is the
state (collecting / fitted / refused with the reason / accepted / cancelled), the readings
(at most 400), the live fit and the correction in use; ``POST /api/calibration/accept``
applies the fit to the localiser's magnetometer and answers the CLI flags that give it to
``run`` / ``serve``; ``POST /api/calibration/cancel`` ends a turn (the robot stops).
"""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import Actor, ClientId, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.calibration import CalibrationAcceptOut, CalibrationOut, CalibrationStartIn

router = APIRouter(
    prefix="/api/calibration", tags=["calibration"], dependencies=[Viewer], responses=errors(401)
)


@router.get("")
def get_calibration(session: SessionDep) -> CalibrationOut:
    """The wizard's state, readings and live fit."""
    with session.between_cycles():
        return session.calibration.snapshot(session)


@router.post("/start", dependencies=[LiveOnly], responses=errors(409, 422))
def start_calibration(
    body: CalibrationStartIn, session: SessionDep, who: Actor, client: ClientId
) -> CalibrationOut:
    """Begin collecting (409 while a calibration collects, or without a magnetometer)."""
    with session.between_cycles():
        session.calibration.start(session, body, client, who)
        return session.calibration.snapshot(session)


@router.post("/accept", dependencies=[LiveOnly], responses=errors(409, 422))
def accept_calibration(session: SessionDep, who: Actor) -> CalibrationAcceptOut:
    """Use the fit from now on; the answer carries the flags for ``--hard-iron/--soft-iron``."""
    with session.between_cycles():
        return session.calibration.accept(session, who)


@router.post("/cancel", dependencies=[LiveOnly], responses=errors(409, 422))
def cancel_calibration(session: SessionDep, who: Actor) -> CalibrationOut:
    """End the collection; a turn the wizard drives stops."""
    with session.between_cycles():
        session.calibration.cancel(session, who)
        return session.calibration.snapshot(session)
