"""Telemetry: the ``/ws`` websocket as an iterator of full :class:`StateOut` states.

The server sends a snapshot on connect, then deltas (the state keys that changed), a
``world`` message when the live map changes, and binary certainty-grid frames. This
module keeps the merged state and yields it, validated, once per snapshot or delta; grid
frames are counted and skipped, the newest world is kept in :attr:`Telemetry.world`.

The server publishes only new states: an idle session sends nothing after the snapshot,
so bound a read with ``timeout_s`` (:meth:`Telemetry.next_state`) or ``duration_s``
(:meth:`Telemetry.states`). Stop with :meth:`Telemetry.close` (also from another thread:
a blocked read then ends the iteration), or leave the ``with`` block.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Iterator
from types import TracebackType
from typing import Any
from urllib.parse import urlencode, urlsplit

from pydantic import ValidationError
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

from client.errors import (
    ProtocolError,
    ServerUnreachableError,
    TelemetryError,
    TelemetryTimeoutError,
)
from client.models import StateOut, WorldMsg
from client.routes import PROTOCOL, WEBSOCKET_PATH

__all__ = ["Telemetry", "websocket_url"]

_MAX_MESSAGE_BYTES = 1 << 24  # a snapshot carries the whole map


def websocket_url(base_url: str, *, rate_hz: float | None) -> str:
    """``ws(s)://HOST/ws?rate_hz=..`` for the console at ``base_url`` (the token goes in
    the handshake's ``Authorization`` header, never in the URL)."""
    parts = urlsplit(base_url)
    scheme = "wss" if parts.scheme == "https" else "ws"
    query = {}
    if rate_hz is not None:
        query["rate_hz"] = f"{rate_hz:g}"
    tail = f"?{urlencode(query)}" if query else ""
    return f"{scheme}://{parts.netloc}{parts.path.rstrip('/')}{WEBSOCKET_PATH}{tail}"


class Telemetry:
    """One telemetry websocket. Iterate it (or :meth:`states`) for :class:`StateOut`."""

    def __init__(
        self,
        base_url: str,
        *,
        token: str | None = None,
        client_id: str = "",
        rate_hz: float | None = None,
        open_timeout_s: float = 10.0,
    ) -> None:
        self.url = url = websocket_url(base_url, rate_hz=rate_hz)
        headers = {"X-Nfnav-Client": client_id} if client_id else {}
        if token:
            headers["Authorization"] = f"Bearer {token}"
        try:
            self._ws: ClientConnection = connect(
                url,
                subprotocols=[Subprotocol(PROTOCOL)],
                additional_headers=headers,
                open_timeout=open_timeout_s,
                max_size=_MAX_MESSAGE_BYTES,
            )
        except InvalidStatus as exc:
            code = exc.response.status_code
            raise TelemetryError(
                f"the server at {self.url} refused the telemetry websocket (HTTP {code}): "
                "from another machine it needs the token"
            ) from exc
        except (OSError, TimeoutError, InvalidHandshake) as exc:
            raise ServerUnreachableError(self.url, str(exc) or type(exc).__name__) from exc
        if self._ws.subprotocol != PROTOCOL:
            self._ws.close()
            raise TelemetryError(f"{self.url}: the server does not speak {PROTOCOL}")
        self._closing = False
        self._state: dict[str, Any] = {}
        self._pending: StateOut | None = None
        #: The newest live map (from the snapshot, then every ``world`` message).
        self.world: WorldMsg | None = None
        #: The protocol the snapshot announced.
        self.protocol = ""
        #: Keys that changed in the last message (every key for the snapshot).
        self.last_changes: frozenset[str] = frozenset()
        #: Binary grid frames received (and skipped).
        self.grid_frames = 0
        try:
            self._pending = self._read(open_timeout_s)
        except BaseException:
            self.close()
            raise
        if self._pending is None:  # closed before the snapshot
            raise TelemetryError(f"{self.url}: closed before the snapshot")

    # -- lifetime -------------------------------------------------------------------------
    def close(self) -> None:
        """Stop: close the websocket (a read blocked in another thread ends)."""
        self._closing = True
        self._ws.close()

    stop = close

    @property
    def closed(self) -> bool:
        return self._closing

    def __enter__(self) -> Telemetry:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- reading --------------------------------------------------------------------------
    def _parse_state(self) -> StateOut:
        try:
            return StateOut.model_validate(self._state)
        except ValidationError as exc:
            raise ProtocolError(f"{self.url}: the state does not match StateOut: {exc}") from exc

    def _read(self, timeout_s: float | None) -> StateOut | None:
        """The next state; ``None`` once closed by us. Raises on timeout or a server close."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                raw = self._ws.recv(timeout=remaining)
            except TimeoutError:
                raise TelemetryTimeoutError(
                    f"{self.url}: no new state within {timeout_s:g} s"
                ) from None
            except ConnectionClosed as exc:
                if self._closing:
                    return None
                raise TelemetryError(
                    f"the server at {self.url} closed the telemetry websocket "
                    f"(code {exc.rcvd.code if exc.rcvd else 'none'}: "
                    f"{exc.rcvd.reason if exc.rcvd else 'no reason'})"
                ) from exc
            if isinstance(raw, bytes):
                self.grid_frames += 1
                continue
            try:
                msg = json.loads(raw)
            except ValueError as exc:
                raise ProtocolError(f"{self.url}: a text message is not JSON") from exc
            kind = msg.get("type") if isinstance(msg, dict) else None
            if kind == "snapshot":
                self.protocol = str(msg.get("protocol", ""))
                self._state = dict(msg["state"])
                self.world = WorldMsg.model_validate(msg["world"])
                self.last_changes = frozenset(self._state)
                return self._acknowledged(self._parse_state())
            if kind == "delta":
                changes = msg.get("changes", {})
                self._state.update(changes)
                self.last_changes = frozenset(changes)
                return self._acknowledged(self._parse_state())
            if kind == "world":
                self.world = WorldMsg.model_validate(msg)
            # pong and anything newer: nothing to yield

    def _acknowledged(self, state: StateOut) -> StateOut:
        """Tell the server this state was taken: a reader slower than the stream then gets
        the newest state when it asks again, not a backlog (``server.ws``)."""
        with contextlib.suppress(ConnectionClosed):
            self._ws.send(json.dumps({"type": "ack", "seq": state.seq}))
        return state

    def next_state(self, timeout_s: float | None = None) -> StateOut:
        """The next state (the snapshot first). Raises :class:`TelemetryTimeoutError` after
        ``timeout_s`` without one and :class:`TelemetryError` once closed."""
        pending, self._pending = self._pending, None
        if pending is not None:
            return pending
        state = None if self._closing else self._read(timeout_s)
        if state is None:
            raise TelemetryError(f"{self.url}: the telemetry was closed")
        return state

    def states(
        self, *, max_messages: int | None = None, duration_s: float | None = None
    ) -> Iterator[StateOut]:
        """States until ``max_messages`` were yielded, ``duration_s`` passed (wall time) or
        the telemetry was closed, whichever comes first."""
        end = None if duration_s is None else time.monotonic() + duration_s
        count = 0
        while max_messages is None or count < max_messages:
            remaining = None if end is None else end - time.monotonic()
            if remaining is not None and remaining <= 0:
                return
            if self._pending is not None:
                state: StateOut | None
                state, self._pending = self._pending, None
            else:
                if self._closing:
                    return
                try:
                    state = self._read(remaining)
                except TelemetryTimeoutError:
                    return
            if state is None:
                return
            count += 1
            yield state

    def __iter__(self) -> Iterator[StateOut]:
        return self.states()
