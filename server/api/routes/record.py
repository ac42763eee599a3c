"""Recording: start and stop (token and lease, as every control), the state, the files.

``POST /api/record/start`` opens ``NAME.mcap`` (``?name=``; default: the UTC date and time,
the map and the controller) in the record folder and records every cycle and event until
``POST /api/record/stop`` (or, for a recording ``serve --record`` began, the end of the
run). ``POST /api/record/demo`` marks, in the recording, a demonstration for one of the
behaviours from now on (``end`` ends it; stopping the recording does too), which
``nfnav train`` learns from. ``GET /api/recordings`` lists the folder's recordings and
``GET /api/recordings/{name}`` downloads one: only a plain file name of that folder ending
in ``.mcap`` is accepted (no folders, no '..'), so nothing outside it can be reached.
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import FileResponse

from server.api.deps import Actor, LiveOnly, SessionDep, Viewer
from server.api.responses import errors
from server.errors import InvalidInputError, NotAllowedError, NotFoundError
from server.recording import (
    DEMO_BEHAVIOURS,
    RECORDING_NAME_MAX_CHARS,
    RECORDING_NAME_PATTERN,
    recording_name_problem,
)
from server.schemas import DemoIn, RecordingList, RecordingSummary, RecordOut
from server.session import RobotSession

router = APIRouter(prefix="/api", tags=["record"], dependencies=[Viewer], responses=errors(401))

_STOP_WAIT_S = 10.0
_MCAP = "application/octet-stream"


def record_out(session: RobotSession) -> RecordOut:
    hub = session.recording
    status = hub.status()
    folder = session.record_folder()
    live = hub.live
    return RecordOut.model_validate(
        {
            **status,
            "folder": None if folder is None else str(folder),
            "foxglove_url": None if live is None else live.url,
            "demo_behaviours": list(DEMO_BEHAVIOURS),
            **hub.costs(),
        }
    )


@router.get("/record")
async def get_record(session: SessionDep) -> RecordOut:
    """Whether a recording runs, its file, size, messages, dropped frames and since when."""
    return record_out(session)


@router.post("/record/start", dependencies=[LiveOnly], responses=errors(409, 422))
def start_record(
    session: SessionDep,
    who: Actor,
    name: Annotated[
        str | None,
        Query(
            max_length=RECORDING_NAME_MAX_CHARS,
            description=(
                "the file's name in the record folder (.mcap is added): letters, digits, "
                "'.', '_' and '-'; default: the UTC date and time, the map and the controller"
            ),
            json_schema_extra={"pattern": RECORDING_NAME_PATTERN},
        ),
    ] = None,
) -> RecordOut:
    """Record every cycle and event from now on (409 while a recording runs)."""
    session.start_recording(name, who=who)
    return record_out(session)


@router.post("/record/stop", responses=errors(409, 422))
async def stop_record(session: SessionDep, who: Actor) -> RecordOut:
    """Close the recording (its summary and index are written); answers once it is closed."""
    done = await asyncio.to_thread(session.stop_recording, who=who)
    await asyncio.to_thread(done.wait, _STOP_WAIT_S)
    return record_out(session)


@router.post("/record/demo", dependencies=[LiveOnly], responses=errors(409, 422))
def mark_demo(body: DemoIn, session: SessionDep, who: Actor) -> RecordOut:
    """From now on the operator demonstrates ``behaviour`` (teleop): a ``demo`` event in the
    recording, until the next mark; ``end`` ends it (409 when nothing is recorded)."""
    session.mark_demo(body.behaviour, who=who)
    return record_out(session)


def _listed(folder: Path, current: str | None) -> list[RecordingSummary]:
    out: list[RecordingSummary] = []
    for path in folder.glob("*.mcap"):
        if recording_name_problem(path.name) is not None or not path.is_file():
            continue
        try:
            st = path.stat()
        except OSError:
            continue
        out.append(
            RecordingSummary(
                name=path.name,
                bytes=st.st_size,
                modified_unix_s=st.st_mtime,
                recording=path.name == current,
            )
        )
    out.sort(key=lambda r: (r.modified_unix_s, r.name), reverse=True)
    return out


@router.get("/recordings")
async def list_recordings(session: SessionDep) -> RecordingList:
    """The recordings in the record folder, newest first."""
    folder = session.record_folder()
    if folder is None or not folder.is_dir():
        return RecordingList(folder=None if folder is None else str(folder), recordings=[])
    listed = await asyncio.to_thread(_listed, folder, session.recording.current_file)
    return RecordingList(folder=str(folder), recordings=listed)


@router.get(
    "/recordings/{name}",
    response_class=FileResponse,
    responses={200: {"content": {_MCAP: {}}}, **errors(404, 409, 422)},
)
async def download_recording(name: str, session: SessionDep) -> FileResponse:
    """One recording, as the MCAP file (``name`` as listed by ``GET /api/recordings``)."""
    problem = recording_name_problem(name)
    if problem is not None or not name.endswith(".mcap"):
        raise InvalidInputError(
            f"recording {name!r}: give a file name as GET /api/recordings lists it"
            + (f" (the name {problem})" if problem else " (it ends in .mcap)")
        )
    folder = session.record_folder()
    missing = NotFoundError(f"no recording {name!r}: GET /api/recordings lists them")
    if folder is None:
        raise missing
    path = folder / name
    # The name has no separators; this is the second lock on the same door.
    if path.resolve().parent != folder.resolve() or not path.is_file():
        raise missing
    if name == session.recording.current_file:
        raise NotAllowedError(
            f"{name} is being recorded: stop it first (POST /api/record/stop), then download it"
        )
    return FileResponse(path, media_type=_MCAP, filename=name)
