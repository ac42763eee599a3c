"""Playback of a recording in a console started by ``nfnav replay``: status, play, pause,
speed, seek, step.

Every answer is the replay's status (:class:`~server.schemas.ReplayOut`: the state's
``replay`` key, with the events and the second recording's path). The controls change what
every viewer sees, so they need the token and the lease, as every control does; the status
needs only to be allowed to watch. A live console
(``nfnav serve``) has nothing to play back: these routes answer 409 there and say how to
start a replay.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request

from server.api.deps import Actor, Viewer
from server.api.responses import errors
from server.errors import InvalidInputError, NotAllowedError
from server.replay import ReplaySource
from server.schemas import ReplayOut, ReplaySeekIn, ReplaySpeedIn, ReplayStepIn

router = APIRouter(
    prefix="/api/replay", tags=["replay"], dependencies=[Viewer], responses=errors(401)
)

NOT_A_REPLAY = (
    "this console serves a live session, not a replay: start `nfnav replay FILE.mcap` to play "
    "a recording back (`nfnav run --record FILE.mcap` and the console's Record button make "
    "one)"
)


async def get_replay(request: Request) -> ReplaySource:
    replay: ReplaySource | None = getattr(request.app.state, "replay", None)
    if replay is None:
        raise NotAllowedError(NOT_A_REPLAY)
    return replay


ReplayDep = Annotated[ReplaySource, Depends(get_replay)]


def replay_out(replay: ReplaySource) -> ReplayOut:
    return ReplayOut.model_validate(replay.status(full=True))


@router.get("", responses=errors(409, 422))
async def get_replay_status(replay: ReplayDep) -> ReplayOut:
    """The files, the time shown and the span, playing or not, the speed, the events, the
    second recording's path."""
    return replay_out(replay)


@router.post("/play", responses=errors(409, 422))
async def play(replay: ReplayDep, _who: Actor) -> ReplayOut:
    """Play from the time shown, in real time times the speed (from the start at the end)."""
    replay.play()
    return replay_out(replay)


@router.post("/pause", responses=errors(409, 422))
async def pause(replay: ReplayDep, _who: Actor) -> ReplayOut:
    replay.pause()
    return replay_out(replay)


@router.put("/speed", responses=errors(409, 422))
async def set_speed(body: ReplaySpeedIn, replay: ReplayDep, _who: Actor) -> ReplayOut:
    """The playback speed, × real time (0.1 to 20)."""
    try:
        replay.set_speed(body.speed)
    except ValueError as exc:
        raise InvalidInputError(str(exc)) from None
    return replay_out(replay)


@router.put("/seek", responses=errors(409, 422))
async def seek(body: ReplaySeekIn, replay: ReplayDep, _who: Actor) -> ReplayOut:
    """Show the cycle at or before ``time_s`` (the recording's clock, clamped to its span);
    playing goes on from there."""
    replay.seek(body.time_s)
    return replay_out(replay)


@router.post("/step", responses=errors(409, 422))
async def step(replay: ReplayDep, _who: Actor, body: ReplayStepIn | None = None) -> ReplayOut:
    """Move ``cycles`` cycles (1 forward, -1 back; default 1) and pause there."""
    replay.step(1 if body is None else body.cycles)
    return replay_out(replay)
