"""The websocket ``/ws``: a snapshot on connect, then deltas at the client's rate.

Subprotocol :data:`PROTOCOL` (``nfnav.v1``): a client must offer it; others are refused.
Query: ``rate_hz`` (default the server's ``ws_rate_hz``, 20 Hz). From non-loopback
addresses the handshake needs the token: an ``Authorization: Bearer T`` header, the
console page's cookie, or ``?token=T`` (:func:`server.api.security.presented_token`).

Server -> client messages (JSON text unless said otherwise):

- ``{"type": "snapshot", "protocol", "state", "world": {"map_version", "map"}}`` once;
- ``{"type": "delta", "seq", "stamp_unix_s", "changes": {key: value}}``: the top-level
  state keys (:mod:`server.telemetry`) whose value changed since this client's last message;
- ``{"type": "world", "map_version", "map"}`` when the live map changed;
- binary grid frames (:mod:`server.grid_codec`): full on connect and after a recentre,
  deltas of changed cells otherwise; a grid frame precedes the delta of the same state.

What is streamed is a :class:`server.stream.StreamSource`: the robot session, or in a
console started by ``nfnav replay`` the recording played back (:mod:`server.replay`),
with the same messages.

Newest-state streaming: each client's sender waits for a state newer than the one it last
sent, and at most ``rate_hz`` times a second builds its message from the session's current
state; nothing queues, so a slow client skips states instead of falling behind. Client ->
server: ``{"type": "ping", "t"}`` is answered with ``{"type": "pong", "t"}`` (``t`` echoed
when it is a finite number, a string of at most :data:`MAX_PING_T_CHARS` characters or null;
otherwise null); anything else, binary messages and messages longer than
:data:`MAX_CLIENT_MESSAGE_CHARS` included, is ignored (control goes through REST, where the
token and lease are checked): the first such message of a connection is answered with
``{"type": "error", "detail"}`` and logged in one line. :func:`reply_to_client` is that
parser.

Acknowledgements (optional flow control): a client may send ``{"type": "ack", "seq": N}``
when it has handled the snapshot or delta of ``seq`` N. From its first ack on, the server
keeps at most :data:`ACK_WINDOW` deltas unacknowledged on that connection and sends the
newest state once the client catches up, so a slow reader (a busy browser tab, a weak
link) gets fewer, fresh states, never a backlog: with a backlog its answers to the
keep-alive pings would queue behind minutes of stale messages and the server would drop
it. The console's page and the Python client acknowledge; a client that never does is
served as before.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import time
import weakref
from collections import OrderedDict, deque
from collections.abc import Coroutine
from typing import Any, TypeVar

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from core.maps import map_to_dict
from server.api.security import may_watch, presented_token
from server.grid_codec import GridFrame, encode_delta, encode_full
from server.settings import Settings
from server.stream import StreamSource

__all__ = ["ACK_WINDOW", "PROTOCOL", "acknowledged_seq", "router", "serve_until_one_ends"]

PROTOCOL = "nfnav.v1"
MAX_CLIENT_MESSAGE_CHARS = 4096
"""Client messages longer than this are ignored unread (a ping is about 40 characters)."""
ACK_WINDOW = 2
"""Deltas a client that acknowledges may have unacknowledged at once."""
MAX_PING_T_CHARS = 256
"""A ping's ``t`` string is echoed up to this length (longer: null)."""
_JS_SAFE_INT = 2**53  # integers beyond it lose precision in the browser

router = APIRouter()
_log = logging.getLogger(__name__)


def _world(session: StreamSource) -> dict[str, object]:
    return {"type": "world", "map_version": session.map_version, "map": map_to_dict(session.map)}


class _Fanout:
    """What every viewer of a session would build from the same states, built once.

    Most viewers send the same step (from the state they last sent to the newest): the
    delta's JSON, the grid frame and the world message are the same bytes for all of them,
    so fifty viewers cost about one. Keyed by sequence numbers (a grid frame is the one
    taken with the state of that ``seq``); a few recent steps are kept.
    """

    _KEEP = 8

    def __init__(self) -> None:
        self._deltas: OrderedDict[tuple[int, int], str] = OrderedDict()
        self._grids: OrderedDict[tuple[int, int], bytes | None] = OrderedDict()
        self._world: tuple[int, str] | None = None

    def _keep(self, cache: OrderedDict[tuple[int, int], _V], key: tuple[int, int], value: _V) -> _V:
        cache[key] = value
        if len(cache) > self._KEEP:
            cache.popitem(last=False)
        return value

    def delta_text(self, last: dict[str, object], state: dict[str, object]) -> str:
        key = (_seq(last), _seq(state))
        text = self._deltas.get(key)
        if text is None:
            changes = {k: v for k, v in state.items() if last.get(k) != v}
            message = {
                "type": "delta",
                "seq": state["seq"],
                "stamp_unix_s": state["stamp_unix_s"],
                "changes": changes,
            }
            text = self._keep(self._deltas, key, json.dumps(message, allow_nan=False))
        return text

    def grid_bytes(
        self, last: GridFrame | None, last_seq: int, grid: GridFrame, seq: int
    ) -> bytes | None:
        key = (last_seq, seq)
        if key in self._grids:
            return self._grids[key]
        return self._keep(self._grids, key, encode_delta(last, grid))

    def full_grid(self, grid: GridFrame, seq: int) -> bytes:
        """The whole grid of ``seq`` (a viewer that connects, or after a recentre)."""
        key = (-1, seq)
        data = self._grids.get(key)
        if data is None:
            data = encode_full(grid)
            self._keep(self._grids, key, data)
        return data

    def snapshot_text(self, session: StreamSource, state: dict[str, object]) -> str:
        """The snapshot message: the state and the world message as it is sent on its own
        (built once per map version)."""
        head = json.dumps(
            {"type": "snapshot", "protocol": PROTOCOL, "state": state}, allow_nan=False
        )
        return f'{head[:-1]}, "world": {self.world_text(session)}}}'

    def world_text(self, session: StreamSource) -> str:
        if self._world is None or self._world[0] != session.map_version:
            self._world = (session.map_version, json.dumps(_world(session), allow_nan=False))
        return self._world[1]


_V = TypeVar("_V")
_fanouts: weakref.WeakKeyDictionary[StreamSource, _Fanout] = weakref.WeakKeyDictionary()


def _seq(state: dict[str, object]) -> int:
    return int(str(state["seq"]))


def _locked_snapshot(session: StreamSource) -> tuple[dict[str, object], GridFrame | None]:
    with session.lock:
        return session.state(), session.grid_frame()


async def _snapshot(session: StreamSource) -> tuple[dict[str, object], GridFrame | None]:
    """The state and the grid of the same cycle (the control thread runs beside us). Built
    already, they are read at once; otherwise under the session's lock in a worker thread,
    so the event loop (every other viewer) never waits for a control cycle to end."""
    ready = session.ready_snapshot()
    if ready is not None:
        return ready
    return await asyncio.to_thread(_locked_snapshot, session)


class _Flow:
    """One connection's acknowledgements (see the module docstring)."""

    def __init__(self) -> None:
        self.active = False  # the client has acknowledged at least once
        self.outstanding: deque[int] = deque()  # seqs sent, not yet acknowledged
        self.changed = asyncio.Event()

    def sent(self, seq: int) -> None:
        self.outstanding.append(seq)
        if len(self.outstanding) > 4 * ACK_WINDOW:  # a client that does not acknowledge
            self.outstanding.popleft()

    def ack(self, seq: int) -> None:
        self.active = True
        while self.outstanding and self.outstanding[0] <= seq:
            self.outstanding.popleft()
        self.changed.set()

    async def room(self) -> None:
        """Return when another delta may go out."""
        while self.active and len(self.outstanding) >= ACK_WINDOW:
            self.changed.clear()
            await self.changed.wait()


def acknowledged_seq(message: str | bytes) -> int | None:
    """The ``seq`` of an ack message, ``None`` when the message is not one. Never raises."""
    if not isinstance(message, str) or len(message) > MAX_CLIENT_MESSAGE_CHARS:
        return None
    if '"ack"' not in message:
        return None  # cheap: most messages are acks or pings; only acks carry this
    try:
        msg = json.loads(message)
    except (ValueError, RecursionError):
        return None
    if not isinstance(msg, dict) or msg.get("type") != "ack":
        return None
    seq = msg.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= _JS_SAFE_INT:
        return None
    return seq


async def _sender(ws: WebSocket, session: StreamSource, rate_hz: float, flow: _Flow) -> None:
    period = 1.0 / rate_hz
    fanout = _fanouts.setdefault(session, _Fanout())
    state, grid = await _snapshot(session)
    await ws.send_text(fanout.snapshot_text(session, state))
    flow.sent(_seq(state))
    last_grid: GridFrame | None = grid
    last_grid_seq = _seq(state)
    if grid is not None:
        await ws.send_bytes(fanout.full_grid(grid, last_grid_seq))
    last_state = state
    last_map = session.map_version
    last_sent = time.monotonic()
    while True:
        await flow.room()
        await session.wait_newer(_seq(last_state), timeout_s=1.0)
        wait = last_sent + period - time.monotonic()
        if wait > 0:
            await asyncio.sleep(wait)
        state, grid = await _snapshot(session)
        if state["seq"] == last_state["seq"]:
            continue
        if session.map_version != last_map:
            last_map = session.map_version
            await ws.send_text(fanout.world_text(session))
        if grid is not None:
            data = fanout.grid_bytes(last_grid, last_grid_seq, grid, _seq(state))
            if data is not None:
                await ws.send_bytes(data)
            last_grid, last_grid_seq = grid, _seq(state)
        await ws.send_text(fanout.delta_text(last_state, state))
        flow.sent(_seq(state))
        last_state = state
        last_sent = time.monotonic()


def _echoed(t: object) -> float | int | str | None:
    """A ping's ``t`` if it can be sent back as it came, else ``None``."""
    if isinstance(t, bool) or t is None:
        return None
    if isinstance(t, int):
        return t if abs(t) <= _JS_SAFE_INT else None
    if isinstance(t, float):
        return t if math.isfinite(t) else None
    if isinstance(t, str):
        return t if len(t) <= MAX_PING_T_CHARS else None
    return None


def reply_to_client(message: str | bytes) -> str | None:
    """The answer to one client message (a pong's JSON text), ``None`` to ignore it.

    Never raises, whatever the message: not JSON, deeply nested, huge numbers, NaN, binary.
    """
    if not isinstance(message, str) or len(message) > MAX_CLIENT_MESSAGE_CHARS:
        return None
    try:
        msg = json.loads(message)
    except (ValueError, RecursionError):  # not JSON, a number past the digit limit, nesting
        return None
    if not isinstance(msg, dict) or msg.get("type") != "ping":
        return None
    return json.dumps({"type": "pong", "t": _echoed(msg.get("t"))}, allow_nan=False)


IGNORED_DETAIL = (
    'message ignored: this websocket only takes {"type": "ping"} and {"type": "ack", "seq"} '
    "(control goes through the REST API, /docs); further messages it cannot use are ignored "
    "silently"
)


async def _receiver(ws: WebSocket, flow: _Flow) -> None:
    """Take acks, answer pings. The first message it cannot use gets one error answer and
    one log line (a viewer sending garbage is told, and cannot flood the log); the stream
    goes on."""
    told = False
    while True:
        event = await ws.receive()
        if event["type"] == "websocket.disconnect":
            return
        text = event.get("text")
        acked = acknowledged_seq(text) if text is not None else None
        if acked is not None:
            flow.ack(acked)
            continue
        reply = reply_to_client(text if text is not None else event.get("bytes") or b"")
        if reply is not None:
            await ws.send_text(reply)
        elif not told:
            told = True
            who = ws.client.host if ws.client else "?"
            what = "binary" if text is None else f"{len(text)} characters"
            _log.info("viewer %s sent a message /ws cannot use (%s): ignored", who, what)
            await ws.send_text(json.dumps({"type": "error", "detail": IGNORED_DETAIL}))


@router.websocket("/ws")
async def websocket_endpoint(ws: WebSocket) -> None:
    # A replay console (nfnav replay) streams the recording instead of its idle session.
    session: StreamSource = getattr(ws.app.state, "replay", None) or ws.app.state.session
    settings: Settings = ws.app.state.settings
    if PROTOCOL not in ws.scope.get("subprotocols", []):
        await ws.close(code=1002, reason=f"offer the subprotocol {PROTOCOL}")
        return
    host = ws.client.host if ws.client else None
    token = presented_token(ws.headers, ws.cookies, ws.query_params.get("token"))
    if not may_watch(host, token, settings):
        await ws.close(
            code=1008,
            reason="viewing from another machine needs the token (Authorization: Bearer T)",
        )
        return
    try:
        rate = float(ws.query_params.get("rate_hz", settings.ws_rate_hz))
    except ValueError:
        rate = settings.ws_rate_hz
    rate = min(max(rate, 0.5), 100.0)
    await ws.accept(subprotocol=PROTOCOL)
    flow = _Flow()
    await serve_until_one_ends(_sender(ws, session, rate, flow), _receiver(ws, flow))


async def serve_until_one_ends(*coroutines: Coroutine[Any, Any, object]) -> None:
    """Run one connection's coroutines (sender, receiver, ...) until the first ends, then
    cancel the others. The client leaving (``WebSocketDisconnect``, or ``RuntimeError``
    from a send after it left) ends the connection quietly; any other error is raised."""
    tasks = [asyncio.create_task(c) for c in coroutines]
    try:
        done, _pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for t in done:
            exc = t.exception()
            if exc is not None and not isinstance(exc, WebSocketDisconnect | RuntimeError):
                raise exc
    finally:
        for t in tasks:
            t.cancel()
        for t in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError):
                await t
