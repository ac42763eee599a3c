"""What the websocket streams: a live session or a replay, behind one small protocol.

:class:`StreamSource` is what :mod:`server.ws` (and the read-only state routes) need of the
thing they show: the newest state and certainty grid, the sequence number that orders
states, the map and its version, the lock under which a state and its grid are read
together, the pair when it can be had at once (:meth:`StreamSource.ready_snapshot`), and a
way to wait for a newer state. :class:`server.session.RobotSession` (a
robot or the simulator) and :class:`server.replay.ReplaySource` (a recording played back)
both satisfy it, so viewers get the same snapshot, delta, world and grid messages from
either.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from core.maps.model import Map
    from server.grid_codec import GridFrame

__all__ = ["StreamSource"]


class StreamSource(Protocol):
    """See the module docstring."""

    @property
    def lock(self) -> AbstractContextManager[Any]: ...

    @property
    def seq(self) -> int: ...

    @property
    def map_version(self) -> int: ...

    @property
    def map(self) -> Map: ...

    def state(self) -> dict[str, object]: ...

    def grid_frame(self) -> GridFrame | None: ...

    def ready_snapshot(self) -> tuple[dict[str, object], GridFrame | None] | None:
        """The newest state and the grid of the same ``seq`` when both can be had without
        waiting for another thread (built already, or built where no other thread holds
        :attr:`lock`); ``None`` otherwise: the caller then reads them under :attr:`lock`,
        off the event loop."""
        ...

    async def wait_newer(self, seq: int, timeout_s: float) -> None: ...
