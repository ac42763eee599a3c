"""The 3D view through the console's own address: a small proxy to the loopback viser server.

viser listens on loopback only (it has no access control). ``GET /view3d/...`` serves its
files and the websocket ``/view3d`` is bridged to its websocket (binary messages both ways,
viser's subprotocol passed through), so a browser on another machine sees the 3D view at
the console's address. The rule is the one of ``/ws``: loopback clients always, others with
the token. The page gives the token once as ``?token=T`` in the iframe's URL; the answer
keeps it in an HttpOnly cookie scoped to ``/view3d``, because viser's client opens its
websocket at the page's URL without the query.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import urllib.error
import urllib.request

from fastapi import APIRouter, Request, Response, WebSocket
from starlette.websockets import WebSocketDisconnect
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from server.settings import Settings, is_loopback

__all__ = ["COOKIE", "PREFIX", "router"]

PREFIX = "/view3d"
COOKIE = "nfnav_view3d"
_log = logging.getLogger(__name__)
router = APIRouter()


def _viser_port(request_app: object) -> int | None:
    view = getattr(getattr(request_app, "state", None), "viser", None)
    server = getattr(view, "server", None)
    return None if server is None else int(server.get_port())


def _allowed(host: str | None, token: str | None, cookie: str | None, settings: Settings) -> bool:
    return is_loopback(host) or settings.token in (token, cookie)


def _fetch(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5.0) as r:
            return r.status, r.headers.get("content-type", "application/octet-stream"), r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers.get("content-type", "text/plain"), exc.read()


@router.get(PREFIX + "/{path:path}", include_in_schema=False)
async def view3d_files(path: str, request: Request) -> Response:
    settings: Settings = request.app.state.settings
    token = request.query_params.get("token")
    host = request.client.host if request.client else None
    if not _allowed(host, token, request.cookies.get(COOKIE), settings):
        return Response(
            "the 3D view from another machine needs the token: open the console with "
            "?token=T (printed by 'nfnav serve')",
            status_code=401,
            media_type="text/plain",
        )
    port = _viser_port(request.app)
    if port is None:
        return Response("the 3D view is off (nfnav serve --no-3d)", 404, media_type="text/plain")
    status, kind, body = await asyncio.to_thread(_fetch, f"http://127.0.0.1:{port}/{path}")
    response = Response(body, status_code=status, media_type=kind)
    if token == settings.token:
        response.set_cookie(COOKIE, token, httponly=True, samesite="strict", path=PREFIX)
    return response


@router.websocket(PREFIX)
async def view3d_socket(ws: WebSocket) -> None:
    settings: Settings = ws.app.state.settings
    host = ws.client.host if ws.client else None
    if not _allowed(host, ws.query_params.get("token"), ws.cookies.get(COOKIE), settings):
        await ws.close(code=1008, reason="the 3D view needs the token")
        return
    port = _viser_port(ws.app)
    if port is None:
        await ws.close(code=1011, reason="the 3D view is off")
        return
    asked = list(ws.scope.get("subprotocols", []))
    try:
        upstream = await connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=asked or None,
            max_size=None,
        )
    except OSError as exc:
        await ws.close(code=1011, reason=f"the 3D view is not answering: {exc}")
        return
    await ws.accept(subprotocol=upstream.subprotocol)

    async def down() -> None:  # viser -> browser
        async for message in upstream:
            if isinstance(message, bytes):
                await ws.send_bytes(message)
            else:
                await ws.send_text(message)

    async def up() -> None:  # browser -> viser
        while True:
            event = await ws.receive()
            if event["type"] == "websocket.disconnect":
                return
            data = event.get("bytes")
            await upstream.send(data if data is not None else event.get("text", ""))

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        try:
            for task in tasks:
                with contextlib.suppress(
                    asyncio.CancelledError, ConnectionClosed, WebSocketDisconnect, RuntimeError
                ):
                    await task
            with contextlib.suppress(ConnectionClosed, TimeoutError, OSError):
                await asyncio.wait_for(upstream.close(), 1.0)
        finally:
            # Even when the server shuts down mid-close: never leave the socket to the GC.
            upstream.transport.abort()
    with contextlib.suppress(RuntimeError):
        await ws.close()
