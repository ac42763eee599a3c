"""The one navigator interface every controller implements."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from core.maps.model import Map
from core.types import Command, Observation


@runtime_checkable
class Navigator(Protocol):
    """A controller: observation in, command out, internals on request.

    ``reset`` starts a new run (a reactive navigator ignores the map; planners use it).
    ``step`` is called once per control cycle and must never raise on odd input: a
    navigator that cannot decide returns ``Command.stop()``. ``explain`` returns the
    internals of the last step as plain JSON-able data.
    """

    name: str

    def reset(self, world_map: Map | None = None) -> None: ...

    def step(self, observation: Observation) -> Command: ...

    def explain(self) -> dict[str, object]: ...

    @property
    def goal_reached(self) -> bool: ...
