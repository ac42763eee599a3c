"""Stored maps: list, get, create, replace, delete, import, export, load into the session."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Query
from fastapi.responses import Response

from core.maps import Map, MapFormatError, dumps_map, map_from_dict, map_to_dict
from server.api.deps import Actor, Controller, LiveOnly, SessionDep, StoreDep, Viewer
from server.api.map_rules import checked_map
from server.api.responses import errors
from server.errors import InvalidInputError
from server.schemas import MapList, MapSummary, Ok

# OpenAPI links, for clients and stateful fuzzing: a map just stored can be loaded, and a
# loaded map run.
_THEN_LOAD = {
    "links": {
        "LoadMap": {
            "operationId": "load_map",
            "parameters": {"name": "$request.path.name"},
            "description": "Make the stored map the live one.",
        }
    }
}
_THEN_START = {
    "links": {
        "StartRun": {"operationId": "start_run", "description": "Run on the map just loaded."}
    }
}

router = APIRouter(prefix="/api/maps", tags=["maps"], dependencies=[Viewer], responses=errors(401))


def _parse(document: dict[str, object], name: str) -> Map:
    try:
        m = map_from_dict(document, source=f"request body for map {name!r}")
    except MapFormatError as exc:
        raise InvalidInputError(str(exc)) from exc
    return checked_map(m)


@router.get("")
async def list_maps(store: StoreDep, session: SessionDep) -> MapList:
    out = []
    for name, builtin in store.names():
        m, _b = store.get(name)
        out.append(
            MapSummary(
                name=name, builtin=builtin, obstacles=len(m.obstacles), description=m.description
            )
        )
    return MapList(maps=out, current=session.map.name)


@router.get("/{name}", responses=errors(404, 422))
async def get_map(name: str, store: StoreDep) -> dict[str, object]:
    m, _b = store.get(name)
    return map_to_dict(m)


@router.post("/{name}", status_code=201, responses={201: _THEN_LOAD, **errors(400, 409, 413, 422)})
def create_map(
    name: str, document: Annotated[dict[str, object], Body()], store: StoreDep, _c: Controller
) -> Ok:
    store.put(name, _parse(document, name), create=True)
    return Ok(message=f"map {name!r} created")


@router.put("/{name}", responses=errors(400, 409, 413, 422))
def replace_map(
    name: str, document: Annotated[dict[str, object], Body()], store: StoreDep, _c: Controller
) -> Ok:
    store.put(name, _parse(document, name), create=False)
    return Ok(message=f"map {name!r} saved")


@router.delete("/{name}", responses=errors(404, 409, 422))
def delete_map(name: str, store: StoreDep, _c: Controller) -> Ok:
    store.delete(name)
    return Ok(message=f"map {name!r} deleted")


@router.post(
    "/{name}/import", status_code=201, responses={201: _THEN_LOAD, **errors(409, 413, 422)}
)
def import_map(
    name: str,
    data: Annotated[bytes, Body(media_type="application/octet-stream")],
    store: StoreDep,
    _c: Controller,
    format: Annotated[str, Query(description="file suffix: .json .png .pgm .map")] = ".json",
    size_m: Annotated[str | None, Query(description="bitmaps: WxH in metres")] = None,
    resolution_m: Annotated[float | None, Query(gt=0.0)] = None,
) -> Ok:
    """Import a file of any supported format (the raw file as the body) as map ``name``."""
    size: tuple[float, float] | None = None
    if size_m is not None:
        try:
            w, h = (float(p) for p in size_m.lower().split("x"))
        except ValueError:
            raise InvalidInputError(f"size_m {size_m!r}: give WxH in metres, e.g. 16x16") from None
        size = (w, h)
    m = checked_map(store.parse_upload(data, format, name, size, resolution_m))
    store.put(name, m, create=False)
    return Ok(message=f"map {name!r} imported with {len(m.obstacles)} obstacles")


@router.get("/{name}/export", responses=errors(404, 422))
async def export_map(name: str, store: StoreDep) -> Response:
    m, _b = store.get(name)
    return Response(
        dumps_map(m),
        media_type="application/json",
        headers={"Content-Disposition": f'attachment; filename="{name}.json"'},
    )


@router.post(
    "/{name}/load",
    operation_id="load_map",
    dependencies=[LiveOnly],
    responses={200: _THEN_START, **errors(404, 409, 422)},
)
def load_into_session(name: str, store: StoreDep, session: SessionDep, who: Actor) -> Ok:
    """Make ``name`` the live map (a fresh run at its first start)."""
    m, _b = store.get(name)
    session.load_map(m, who=who)
    return Ok(message=f"map {name!r} is live")


@router.post("/current/save", responses=errors(409, 422))
def save_current(
    store: StoreDep, session: SessionDep, _c: Controller, name: str | None = None
) -> Ok:
    """Save the live map (with its edits) under ``name`` (default: its own name)."""
    target = name or session.map.name
    store.put(target, session.map, create=False)
    return Ok(message=f"live map saved as {target!r}")
