"""The control lease: acquire, release, take over (with a notice to the holder).

Acquiring, taking over and releasing are rate limited per client address (``LeaseRate``,
before the token is checked, so guessing tokens here is slow too): 429 with Retry-After.
"""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import ClientId, LeaseRate, SessionDep, SettingsDep, Token, Viewer
from server.api.responses import errors
from server.api.security import token_matches
from server.errors import ControlDenied
from server.schemas import LeaseIn, LeaseOut
from server.session import RobotSession

router = APIRouter(prefix="/api/lease", tags=["lease"], responses=errors(401))

_LIMITED = [LeaseRate, Viewer]


def lease_out(session: RobotSession, client: str) -> LeaseOut:
    lease = session.lease
    return LeaseOut(
        holder=lease.holder,
        holder_name=lease.holder_name,
        version=lease.version,
        notice=lease.notice,
        you_hold_it=lease.holder == client,
    )


def _mark_change(session: RobotSession, version_before: int) -> None:
    """A new holder: an event for the recording (the lease's notice says who from whom)."""
    lease = session.lease
    if lease.version != version_before:
        session.mark("lease", lease.notice, lease.holder_name)


def _check_token(settings: SettingsDep, token: str | None) -> None:
    if not token_matches(token, settings.token):
        raise ControlDenied(
            "taking control needs the token printed by 'nfnav serve': send "
            "'Authorization: Bearer T'",
            status_code=401,
        )


@router.get("", dependencies=[Viewer], responses=errors(422))
async def get_lease(session: SessionDep, client: ClientId) -> LeaseOut:
    return lease_out(session, client)


@router.post("", dependencies=_LIMITED, responses=errors(400, 409, 413, 422, 429))
def acquire(
    body: LeaseIn, session: SessionDep, settings: SettingsDep, client: ClientId, token: Token
) -> LeaseOut:
    _check_token(settings, token)
    version = session.lease.version
    if not session.lease.acquire(client, body.name):
        raise ControlDenied(
            f"control is held by {session.lease.holder_name}: take over with "
            "POST /api/lease/takeover",
            status_code=409,
        )
    _mark_change(session, version)
    session.touch()
    return lease_out(session, client)


@router.post("/takeover", dependencies=_LIMITED, responses=errors(400, 413, 422, 429))
def take_over(
    body: LeaseIn, session: SessionDep, settings: SettingsDep, client: ClientId, token: Token
) -> LeaseOut:
    _check_token(settings, token)
    version = session.lease.version
    session.lease.take_over(client, body.name)
    _mark_change(session, version)
    session.touch()
    return lease_out(session, client)


@router.delete("", dependencies=_LIMITED, responses=errors(409, 422, 429))
def release(session: SessionDep, client: ClientId) -> LeaseOut:
    who = session.lease.holder_name
    if not session.lease.release(client):
        raise ControlDenied("you do not hold the lease, so there is nothing to release", 409)
    session.mark("lease", session.lease.notice, who)
    session.touch()
    return lease_out(session, client)
