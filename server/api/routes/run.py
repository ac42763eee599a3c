"""Run control: start, pause, step, reset, speed; stop and e-stop from any client."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import Actor, Caller, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.errors import InvalidInputError
from server.schemas import RunOut, SpeedIn
from server.session import RobotSession
from server.settings import SettingsError, parse_speed

router = APIRouter(prefix="/api/run", tags=["run"], dependencies=[Viewer], responses=errors(401))


def run_out(session: RobotSession) -> RunOut:
    k = session.speed_factor
    return RunOut(
        run_state=session.run_state,  # type: ignore[arg-type]
        mode=session.mode,
        time_s=session.backend.time_s,
        speed="max" if k is None else f"{k:g}",
    )


@router.get("")
async def get_run(session: SessionDep) -> RunOut:
    return run_out(session)


@router.post(
    "/start", operation_id="start_run", dependencies=[LiveOnly], responses=errors(409, 422)
)
def start(session: SessionDep, who: Actor) -> RunOut:
    """Run the loop; in mode stop this also switches to auto (the navigator drives)."""
    session.start_run(who=who)
    return run_out(session)


@router.post("/pause", dependencies=[LiveOnly], responses=errors(409, 422))
def pause(session: SessionDep, who: Actor) -> RunOut:
    session.pause(who=who)
    return run_out(session)


@router.post("/step", dependencies=[LiveOnly], responses=errors(409, 422))
def step(session: SessionDep, who: Actor) -> RunOut:
    """One control cycle while paused or idle."""
    session.step_once(who=who)
    return run_out(session)


@router.post("/reset", dependencies=[LiveOnly], responses=errors(409, 422))
def reset(session: SessionDep, who: Actor) -> RunOut:
    session.reset(who=who)
    return run_out(session)


@router.put("/speed", dependencies=[LiveOnly], responses=errors(400, 409, 413, 422))
def set_speed(body: SpeedIn, session: SessionDep, who: Actor) -> RunOut:
    try:
        session.set_speed(parse_speed(body.speed), who=who)
    except SettingsError as exc:
        raise InvalidInputError(str(exc)) from None
    return run_out(session)


@router.post("/stop")
def stop(session: SessionDep, who: Caller) -> RunOut:
    """Stop the robot now. Needs no token or lease: stop always wins."""
    session.stop(who=who)
    return run_out(session)


@router.post("/estop")
def estop(session: SessionDep, who: Caller) -> RunOut:
    """Emergency stop: mode stop and the run paused. Needs no token or lease."""
    session.estop(who=who)
    return run_out(session)
