"""The phone as the robot's IMU: the websocket ``/phone/ws`` the ``/phone`` page streams to.

``nfnav serve --backend p3at --port URL --hub phone`` makes a phone the sensor hub
(:class:`core.drivers.hub.phone.PhoneHub`); its page (``/phone``, web/phone.html) sends one
JSON message per motion sample (the format and the frames are in :mod:`core.drivers.hub.phone`).

Who may send: sending sensor data moves the robot's estimate, so it is acting
(docs/security.md): the handshake needs the token from every address, loopback included
(``Authorization: Bearer T``, the console's cookie, which opening ``/phone?token=T`` sets,
or ``?token=T``), and no lease (the phone is the robot's sensor, not an operator: the
operator who holds the lease drives while the phone feeds the estimate). Without it the
socket is closed with code 1008; on a console whose hub is not the phone, with 1008 too,
the reason saying how to start one. Subprotocol :data:`PHONE_PROTOCOL` (``nfnav.phone.v1``).

Server -> page: ``{"type": "status", "samples", "state", "clock_offset_s", "delay_s"}`` once a
second (``delay_s``: how much longer than the window's fastest message the newest took);
``{"type": "error", "detail"}`` for the first bad message of a connection (logged in one
line; later bad ones are counted in the link's ``bad_lines`` and ignored silently, as
``/ws`` does).
"""

from __future__ import annotations

import asyncio
import json
import logging
import time

from fastapi import APIRouter, WebSocket

from core.drivers.errors import DecodeError
from core.drivers.hub.phone import PHONE_HUB_URL, PhoneHub
from server.api.security import presented_token, token_matches
from server.settings import Settings
from server.ws import serve_until_one_ends

__all__ = ["PHONE_PROTOCOL", "phone_hub", "router"]

PHONE_PROTOCOL = "nfnav.phone.v1"
_STATUS_PERIOD_S = 1.0

router = APIRouter()
_log = logging.getLogger(__name__)


def phone_hub(app_state: object) -> PhoneHub | None:
    """The session's phone hub, ``None`` when the console's hub is not the phone."""
    backend = getattr(getattr(app_state, "session", None), "backend", None)
    hub = getattr(getattr(backend, "robot", None), "hub", None)
    return hub if isinstance(hub, PhoneHub) else None


async def _status(ws: WebSocket, hub: PhoneHub) -> None:
    while True:
        await asyncio.sleep(_STATUS_PERIOD_S)
        offset = hub.clock_offset_s
        await ws.send_text(
            json.dumps(
                {
                    "type": "status",
                    "samples": hub.samples,
                    "state": hub.state.value,
                    "clock_offset_s": offset,
                    "delay_s": hub.last_delay_s,
                }
            )
        )


async def _receive(ws: WebSocket, hub: PhoneHub) -> None:
    told = False
    while True:
        event = await ws.receive()
        if event["type"] == "websocket.disconnect":
            return
        text = event.get("text")
        try:
            hub.feed(text if text is not None else event.get("bytes") or b"", time.monotonic())
        except DecodeError as exc:
            if not told:
                told = True
                who = ws.client.host if ws.client else "?"
                _log.info("phone %s sent a message /phone/ws cannot use: %s", who, exc)
                detail = (
                    f"message ignored: {exc}; the page sends "
                    '{"type": "imu", "t_ms", "accel_mps2", "rotation_rate_dps", "mag_ut", '
                    '"heading_deg"}; further bad messages are ignored silently'
                )
                await ws.send_text(json.dumps({"type": "error", "detail": detail}))


@router.websocket("/phone/ws")
async def phone_endpoint(ws: WebSocket) -> None:
    settings: Settings = ws.app.state.settings
    if PHONE_PROTOCOL not in ws.scope.get("subprotocols", []):
        await ws.close(code=1002, reason=f"offer the subprotocol {PHONE_PROTOCOL}")
        return
    token = presented_token(ws.headers, ws.cookies, ws.query_params.get("token"))
    if not token_matches(token, settings.token):
        await ws.close(
            code=1008,
            reason="sending sensor data is acting: open /phone?token=T (the console's token)",
        )
        return
    hub = phone_hub(ws.app.state)
    if hub is None:
        await ws.close(
            code=1008,
            reason=f"this console's hub is not the phone: serve --backend p3at --port URL "
            f"--hub {PHONE_HUB_URL}",
        )
        return
    await ws.accept(subprotocol=PHONE_PROTOCOL)
    who = ws.client.host if ws.client else "?"
    _log.info("phone %s connected", who)
    try:
        await serve_until_one_ends(_receive(ws, hub), _status(ws, hub))
    finally:
        hub.disconnected()
