"""The live Foxglove server: the recording's channels over foxglove-sdk's WebSocket server.

``nfnav serve --foxglove-port P`` starts :class:`LiveFoxglove`: a ``foxglove.Context`` with
the channels of :mod:`core.record.channels` (the very table a recording uses) and
foxglove-sdk's WebSocket server (protocol ``foxglove.websocket.v1``) as its sink. The
session's recording hub (:mod:`server.recording`) hands it every cycle's
:class:`~core.record.RecordFrame` and every event, on its writer thread, whether or not a
file is being recorded; it encodes them with the recorder's own
:class:`~core.record.encode.FrameEncoder`, so Foxglove (or Lichtblick) shows live what a
recording of the same cycles would hold.

Binding: loopback only (``127.0.0.1``). foxglove-sdk's server offers no hook to check a
token, a header or an origin on connection, so the console's token rule cannot be applied
to it; it advertises no client publishing, parameters or services, so a client can watch
and cannot act (docs/security.md).

Nothing is built for nobody: while no client subscribes to any channel the session builds
no frames for it, and a channel nobody subscribes to is not encoded. A client that
subscribes to ``/map``, ``/grid`` or ``/plan`` gets them at once (the map
again, the newest cycle re-encoded with its grid and plan), so a late viewer of a paused
robot sees the scene without waiting for the next change.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import replace
from typing import TYPE_CHECKING

import msgspec

from core.record import channels as ch
from core.record.encode import (
    FrameEncoder,
    Message,
    event_messages,
    json_enc_hook,
    map_message,
)
from core.record.events import EventDetector
from core.record.frame import GridView, RecordFrame

if TYPE_CHECKING:
    import foxglove
    from foxglove.websocket import ChannelView, Client, ServerListener

    from core.maps.model import Map
    from core.robots import RobotSpec

__all__ = ["FOXGLOVE_HOST", "LiveFoxglove", "LiveFoxgloveError"]

_log = logging.getLogger(__name__)

#: The only address the live server binds (see the module docstring).
FOXGLOVE_HOST = "127.0.0.1"

_SCENE_TOPICS = frozenset({ch.MAP, ch.GRID, ch.PLAN})


class LiveFoxgloveError(RuntimeError):
    """The live server cannot start (the port is taken ...); the message says what to do."""


def _listener(resend: threading.Event) -> ServerListener:
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        """The server's callbacks (on its own thread): they only set a flag."""

        def on_subscribe(self, client: Client, channel: ChannelView) -> None:
            if channel.topic in _SCENE_TOPICS:
                resend.set()

    return Listener()


class LiveFoxglove:
    """See the module docstring. :meth:`frame`, :meth:`event`, :meth:`map` and :meth:`poll`
    run on one thread (the recording hub's writer); the server's callbacks only set flags."""

    def __init__(self, robot: RobotSpec, *, port: int, name: str = "nfnav") -> None:
        import foxglove

        self.robot = robot
        self._context = foxglove.Context()
        self._channels: dict[str, foxglove.Channel] = ch.open_channels(
            self._context, metadata=ch.sensor_metadata(robot)
        )
        self._json = msgspec.json.Encoder(enc_hook=json_enc_hook)
        self._encoder = FrameEncoder(robot)
        self._events = EventDetector()
        self._map: Map | None = None
        self._last_frame: RecordFrame | None = None
        self._last_grid: GridView | None = None
        self._resend = threading.Event()
        self.messages = 0
        try:
            self._server = foxglove.start_server(
                name=name,
                host=FOXGLOVE_HOST,
                port=port,
                context=self._context,
                server_listener=_listener(self._resend),
            )
        except RuntimeError as exc:
            for channel in self._channels.values():
                channel.close()
            raise LiveFoxgloveError(
                f"--foxglove-port {port}: cannot listen on {FOXGLOVE_HOST}:{port} ({exc}); "
                "choose another port (0 picks a free one)"
            ) from None

    @property
    def port(self) -> int:
        return int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://{FOXGLOVE_HOST}:{self.port}"

    @property
    def context(self) -> foxglove.Context:
        return self._context

    @property
    def watched(self) -> bool:
        """Whether a client subscribes to any channel (else nobody needs frames)."""
        return any(channel.has_sinks() for channel in self._channels.values())

    # -- the writer thread ------------------------------------------------------------------
    def frame(self, frame: RecordFrame) -> None:
        """Publish one cycle (and the events it implies, as a recording marks them)."""
        self._last_frame = frame
        if frame.grid is not None:
            self._last_grid = frame.grid
        self._log(self._encoder.encode(frame))
        for e in self._events.update(frame):
            self._log(event_messages(frame.time_s, e.kind, e.detail, e.who, 3 if e.warning else 2))

    def event(
        self, kind: str, detail: str, who: str | None, time_s: float, warning: bool = False
    ) -> None:
        self._log(event_messages(time_s, kind, detail, who, 3 if warning else 2))

    def map(self, world_map: Map, time_s: float) -> None:
        self._map = world_map
        self._log([map_message(world_map, time_s)])

    def poll(self) -> None:
        """Answer new subscriptions to the scene: the map, and the newest cycle with its grid
        and plan (a fresh encoder, so both are written again)."""
        if not self._resend.is_set():
            return
        self._resend.clear()
        last = self._last_frame
        if self._map is not None:
            self._log([map_message(self._map, last.time_s if last is not None else 0.0)])
        if last is not None:
            self._encoder = FrameEncoder(self.robot)
            self._log(self._encoder.encode(replace(last, grid=self._last_grid)))

    def close(self) -> None:
        self._server.stop()
        for channel in self._channels.values():
            channel.close()

    def _log(self, messages: list[Message]) -> None:
        encode = self._json.encode
        channels = self._channels
        for topic, ns, msg in messages:
            channel = channels[topic]
            if channel.has_sinks():  # no client subscribes to it: nothing to encode
                channel.log(encode(msg), log_time=ns)
                self.messages += 1
