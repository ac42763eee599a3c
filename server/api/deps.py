"""Named dependencies, so that routes read like prose.

``SessionDep`` is the one robot session; ``StoreDep`` the map store; ``Viewer`` allows a
request that may watch (loopback clients always, others with the token); ``Controller``
allows a request that may act (the token, and the lease if another client holds it); the
client's identity comes from the ``X-Nfnav-Client`` header.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Header, Request

from server.errors import ControlDenied
from server.maps_store import MapStore
from server.session import RobotSession
from server.settings import Settings, is_loopback

__all__ = [
    "ClientId",
    "Controller",
    "SessionDep",
    "SettingsDep",
    "StoreDep",
    "Viewer",
    "token_of",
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


SessionDep = Annotated[RobotSession, Depends(get_session)]
StoreDep = Annotated[MapStore, Depends(get_store)]
SettingsDep = Annotated[Settings, Depends(get_settings)]


def token_of(authorization: str | None, query_token: str | None) -> str | None:
    if authorization and authorization.lower().startswith("bearer "):
        return authorization[7:].strip()
    return query_token


async def client_id(x_nfnav_client: Annotated[str | None, Header()] = None) -> str:
    return (x_nfnav_client or "anonymous")[:64]


ClientId = Annotated[str, Depends(client_id)]


async def require_viewer(
    request: Request,
    settings: SettingsDep,
    authorization: Annotated[str | None, Header()] = None,
) -> None:
    host = request.client.host if request.client else None
    if is_loopback(host):
        return
    if token_of(authorization, request.query_params.get("token")) != settings.token:
        raise ControlDenied(
            "viewing from another machine needs the token: send 'Authorization: Bearer T'",
            status_code=401,
        )


async def require_control(
    request: Request,
    settings: SettingsDep,
    session: SessionDep,
    client: ClientId,
    authorization: Annotated[str | None, Header()] = None,
) -> str:
    if token_of(authorization, request.query_params.get("token")) != settings.token:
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


Viewer = Depends(require_viewer)
Controller = Annotated[str, Depends(require_control)]
