"""The 3D view through the console's own address: a small proxy to the loopback viser server.

viser listens on loopback only (it has no access control). ``GET /view3d/...`` serves its
files and the websocket ``/view3d`` is bridged to its websocket (binary messages both ways,
viser's subprotocol passed through), so a browser on another machine sees the 3D view at
the console's address. The rule is the one of ``/ws``: loopback clients always, others with
the token, read as everywhere (:func:`server.api.security.presented_token`): the console
page's cookie reaches the iframe's requests and viser's websocket (same origin); a
``/view3d/?token=T`` opened directly sets that cookie too.

Either side may go away at any moment (a closed tab, a reload, a browser killed by a test
run, the 3D view shutting down): the bridge then ends quietly, closing the other side if it
is still there, with one debug line saying who left and no traceback.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import urllib.error
import urllib.request

from fastapi import APIRouter, Request, Response, WebSocket
from starlette.websockets import WebSocketDisconnect, WebSocketState
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake

from server.api.security import may_watch, presented_token, set_token_cookie, token_matches
from server.settings import Settings

__all__ = ["PREFIX", "router"]

PREFIX = "/view3d"
_log = logging.getLogger(__name__)
router = APIRouter()
_BROWSER_LEFT = "the browser left"
_VISER_LEFT = "the 3D view closed"


def _viser_port(request_app: object) -> int | None:
    view = getattr(getattr(request_app, "state", None), "viser", None)
    server = getattr(view, "server", None)
    return None if server is None else int(server.get_port())


def _fetch(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5.0) as r:
            return r.status, r.headers.get("content-type", "application/octet-stream"), r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers.get("content-type", "text/plain"), exc.read()


@router.get(PREFIX + "/{path:path}", include_in_schema=False)
async def view3d_files(path: str, request: Request) -> Response:
    settings: Settings = request.app.state.settings
    query_token = request.query_params.get("token")
    token = presented_token(request.headers, request.cookies, query_token)
    host = request.client.host if request.client else None
    if not may_watch(host, token, settings):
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
    if query_token is not None and token_matches(query_token, settings.token):
        set_token_cookie(response, query_token)
    return response


@router.websocket(PREFIX)
async def view3d_socket(ws: WebSocket) -> None:
    settings: Settings = ws.app.state.settings
    host = ws.client.host if ws.client else None
    token = presented_token(ws.headers, ws.cookies, ws.query_params.get("token"))
    if not may_watch(host, token, settings):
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
    except (OSError, InvalidHandshake, TimeoutError) as exc:
        # A close reason has at most 123 bytes.
        await _close_quietly(ws, 1011, f"the 3D view is not answering: {str(exc)[:60]}")
        return
    try:
        await ws.accept(subprotocol=upstream.subprotocol)
    except (WebSocketDisconnect, OSError, RuntimeError):
        upstream.transport.abort()
        _log.debug("view3d bridge closed: %s before the bridge opened", _BROWSER_LEFT)
        return
    reason = await _bridge(ws, upstream)
    if reason == _VISER_LEFT:
        await _close_quietly(ws, 1001, "the 3D view closed")
    _log.debug("view3d bridge closed: %s", reason)


async def _bridge(ws: WebSocket, upstream: ClientConnection) -> str:
    """Pass messages both ways until one side goes; which one left (and how)."""

    async def down() -> str:  # viser -> browser
        try:
            async for message in upstream:
                if isinstance(message, bytes):
                    await ws.send_bytes(message)
                else:
                    await ws.send_text(message)
        except ConnectionClosed:
            return _VISER_LEFT
        except (WebSocketDisconnect, OSError, RuntimeError):
            # Starlette: the send failed (the browser's connection is gone) or the socket
            # is already closed on our side.
            return _BROWSER_LEFT
        return _VISER_LEFT

    async def up() -> str:  # browser -> viser
        try:
            while True:
                event = await ws.receive()
                if event["type"] == "websocket.disconnect":
                    return f"{_BROWSER_LEFT} (code {event.get('code')})"
                data = event.get("bytes")
                await upstream.send(data if data is not None else event.get("text", ""))
        except ConnectionClosed:
            return _VISER_LEFT
        except (WebSocketDisconnect, OSError, RuntimeError):
            return _BROWSER_LEFT

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        done, _pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        reason = next(iter(done)).result()
    finally:
        for task in tasks:
            task.cancel()
        try:
            for task in tasks:
                with contextlib.suppress(asyncio.CancelledError):
                    await task
            with contextlib.suppress(ConnectionClosed, TimeoutError, OSError):
                await asyncio.wait_for(upstream.close(), 1.0)
        finally:
            # Even when the server shuts down mid-close: never leave the socket to the GC.
            upstream.transport.abort()
    return reason


async def _close_quietly(ws: WebSocket, code: int, reason: str) -> None:
    """Close the browser's side unless it is gone already (then there is no one to tell)."""
    if ws.client_state is WebSocketState.DISCONNECTED:
        return
    if ws.application_state is WebSocketState.DISCONNECTED:
        return
    with contextlib.suppress(WebSocketDisconnect, RuntimeError, OSError):
        await ws.close(code=code, reason=reason)
