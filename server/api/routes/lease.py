"""The control lease: acquire, release, take over (with a notice to the holder)."""

from __future__ import annotations

from fastapi import APIRouter, Header, Request

from server.api.deps import ClientId, SessionDep, SettingsDep, Viewer, token_of
from server.errors import ControlDenied
from server.schemas import LeaseIn, LeaseOut
from server.session import RobotSession

router = APIRouter(prefix="/api/lease", tags=["lease"], dependencies=[Viewer])


def lease_out(session: RobotSession, client: str) -> LeaseOut:
    lease = session.lease
    return LeaseOut(
        holder=lease.holder,
        holder_name=lease.holder_name,
        version=lease.version,
        notice=lease.notice,
        you_hold_it=lease.holder == client,
    )


def _check_token(request: Request, settings: SettingsDep, authorization: str | None) -> None:
    if token_of(authorization, request.query_params.get("token")) != settings.token:
        raise ControlDenied(
            "taking control needs the token printed by 'nfnav serve'", status_code=401
        )


@router.get("")
async def get_lease(session: SessionDep, client: ClientId) -> LeaseOut:
    return lease_out(session, client)


@router.post("")
async def acquire(
    body: LeaseIn,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    client: ClientId,
    authorization: str | None = Header(default=None),
) -> LeaseOut:
    _check_token(request, settings, authorization)
    if not session.lease.acquire(client, body.name):
        raise ControlDenied(
            f"control is held by {session.lease.holder_name}: take over with "
            "POST /api/lease/takeover",
            status_code=409,
        )
    session.touch()
    return lease_out(session, client)


@router.post("/takeover")
async def take_over(
    body: LeaseIn,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    client: ClientId,
    authorization: str | None = Header(default=None),
) -> LeaseOut:
    _check_token(request, settings, authorization)
    session.lease.take_over(client, body.name)
    session.touch()
    return lease_out(session, client)


@router.delete("")
async def release(session: SessionDep, client: ClientId) -> LeaseOut:
    if not session.lease.release(client):
        raise ControlDenied("you do not hold the lease, so there is nothing to release", 409)
    session.touch()
    return lease_out(session, client)
