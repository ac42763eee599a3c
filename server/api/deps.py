"""Named dependencies, so that routes read like prose.

``SessionDep`` is the one robot session; ``StoreDep`` the map store; ``Viewer`` allows a
request that may watch (loopback clients always, others with the token); ``Controller``
allows a request that may act (the token, and the lease if another client holds it);
``Actor`` is a ``Controller`` named as recordings and events show it (the lease holder's
display name when the caller holds the lease, else its ``X-Nfnav-Client``); ``Caller`` names
any request the same way without refusing it (stop and e-stop, which anyone may send);
``LeaseRate`` spends one request of the client address's lease budget (429 beyond it);
``LiveOnly`` refuses (409) what acts on a robot in a console that replays a recording
(``nfnav replay``: no robot runs there); ``StreamDep`` is what the console shows: the replay
there, the session otherwise;
the client's identity comes from the ``X-Nfnav-Client`` header (shown to viewers as the
lease holder's name when none is given, so it follows the same rule as a name: one line, no
control characters; 422 otherwise).

The token comes as ``Authorization: Bearer T`` (declared in the OpenAPI as the HTTP bearer
scheme), as the browser console's cookie, or as ``?token=T``
(:func:`server.api.security.presented_token`); it is compared in constant time
(:func:`token_matches`).
"""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import Depends, Header, Request
from fastapi.exceptions import RequestValidationError
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.api.security import RateLimiter, may_watch, presented_token, token_matches
from server.errors import ControlDenied, NotAllowedError, RateLimited
from server.maps_store import MapStore
from server.schemas import DISPLAY_NAME_MAX_CHARS, DISPLAY_NAME_PATTERN, display_name_problem
from server.session import RobotSession
from server.settings import Settings
from server.stream import StreamSource

__all__ = [
    "Actor",
    "Caller",
    "ClientId",
    "Controller",
    "LeaseRate",
    "LiveOnly",
    "SessionDep",
    "SettingsDep",
    "StoreDep",
    "StreamDep",
    "Token",
    "Viewer",
    "token_matches",
]


async def get_session(request: Request) -> RobotSession:
    session: RobotSession = request.app.state.session
    return session


async def get_store(request: Request) -> MapStore:
    store: MapStore = request.app.state.store
    return store


async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_stream(request: Request) -> StreamSource:
    source: StreamSource = getattr(request.app.state, "replay", None) or request.app.state.session
    return source


async def require_live(request: Request) -> None:
    replay = getattr(request.app.state, "replay", None)
    if replay is not None:
        files = ", ".join(getattr(replay, "files", ()))
        raise NotAllowedError(
            f"this console replays a recording ({files}): there is no robot to run, drive, "
            "edit, record or tune here; use the replay controls (/api/replay: play, pause, "
            "speed, seek, step), or start `nfnav serve` for a live session"
        )


SessionDep = Annotated[RobotSession, Depends(get_session)]
StreamDep = Annotated[StreamSource, Depends(get_stream)]
LiveOnly = Depends(require_live)
StoreDep = Annotated[MapStore, Depends(get_store)]
SettingsDep = Annotated[Settings, Depends(get_settings)]

_bearer = HTTPBearer(
    auto_error=False,
    description=(
        "The token printed by 'nfnav serve' (or given with --token / NFNAV_TOKEN). Acting "
        "always needs it; watching needs it only from another machine."
    ),
)


async def request_token(
    request: Request,
    # Declares the bearer scheme in the OpenAPI; the header itself is read below.
    _credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> str | None:
    return presented_token(request.headers, request.cookies, request.query_params.get("token"))


Token = Annotated[str | None, Depends(request_token)]


async def client_id(
    x_nfnav_client: Annotated[
        str | None,
        Header(
            description=(
                "who you are: the lease is held by this name, and it is shown to every "
                "viewer when you take control without giving one (the first "
                f"{DISPLAY_NAME_MAX_CHARS} characters, on one line, no control characters)"
            ),
            json_schema_extra={"pattern": DISPLAY_NAME_PATTERN},
        ),
    ] = None,
) -> str:
    if x_nfnav_client is not None and (problem := display_name_problem(x_nfnav_client)):
        where = ("header", "X-Nfnav-Client")
        error = {"type": "display_name", "loc": where, "msg": problem, "input": x_nfnav_client}
        raise RequestValidationError([error])
    return (x_nfnav_client or "anonymous")[:DISPLAY_NAME_MAX_CHARS]


ClientId = Annotated[str, Depends(client_id)]


async def require_viewer(request: Request, settings: SettingsDep, token: Token) -> None:
    host = request.client.host if request.client else None
    if not may_watch(host, token, settings):
        raise ControlDenied(
            "viewing from another machine needs the token: send 'Authorization: Bearer T'",
            status_code=401,
        )


async def require_control(
    settings: SettingsDep, session: SessionDep, client: ClientId, token: Token
) -> str:
    if not token_matches(token, settings.token):
        raise ControlDenied(
            "this action needs the token printed by 'nfnav serve': send 'Authorization: Bearer T'",
            status_code=401,
        )
    if not session.lease.allows(client):
        raise ControlDenied(
            f"control is held by {session.lease.holder_name}: ask them to release it, or take "
            "over with POST /api/lease/takeover",
            status_code=409,
        )
    return client


async def limit_lease_requests(request: Request, settings: SettingsDep) -> None:
    limiter: RateLimiter = request.app.state.lease_limiter
    host = request.client.host if request.client else "unknown"
    wait_s = limiter.take(host)
    if wait_s > 0.0:
        raise RateLimited(
            f"too many lease requests from {host}: wait {math.ceil(wait_s)} s and try again "
            f"(the limit is {settings.lease_burst} at once, then {settings.lease_rate_per_s:g} "
            "a second; NFNAV_LEASE_BURST and NFNAV_LEASE_RATE_PER_S set it)",
            retry_after_s=wait_s,
        )


Viewer = Depends(require_viewer)
Controller = Annotated[str, Depends(require_control)]
LeaseRate = Depends(limit_lease_requests)


def display_name(session: RobotSession, client: str) -> str:
    """How ``client`` is named in events: the lease's display name when it holds the lease."""
    lease = session.lease
    return lease.holder_name if lease.holder == client and lease.holder_name else client


async def actor(session: SessionDep, client: Controller) -> str:
    return display_name(session, client)


async def caller(request: Request, session: SessionDep) -> str:
    # Never refuses (stop always wins): the header is read as it is, not declared (which
    # would add a 422), and an unfit name is replaced, not rejected.
    raw = request.headers.get("x-nfnav-client") or "anonymous"
    if display_name_problem(raw) is not None:
        raw = "anonymous (unfit client name)"
    return display_name(session, raw[:DISPLAY_NAME_MAX_CHARS])


Actor = Annotated[str, Depends(actor)]
Caller = Annotated[str, Depends(caller)]
