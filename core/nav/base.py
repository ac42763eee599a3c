"""The one navigator interface every controller implements."""

from __future__ import annotations

import math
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


ODD_INPUT_ERRORS = (ValueError, FloatingPointError, IndexError)


class NavigatorShell:
    """What every navigator here shares: a ``step`` that never raises on odd input.

    Subclasses implement ``_step``, which sees only finite positions: a NaN pose (checked
    here) or a sonar array of the wrong length raises one of :data:`ODD_INPUT_ERRORS`,
    which ``step`` turns into a stop (recording the error for ``explain``), so the control
    loop never dies of bad input.
    """

    _goal_reached: bool = False
    _last_error: str = ""
    _speed_factor: float = 0.0
    _command: Command = Command()

    @property
    def goal_reached(self) -> bool:
        return self._goal_reached

    def step(self, observation: Observation) -> Command:
        try:
            pose = observation.pose
            if not (math.isfinite(pose.x_m) and math.isfinite(pose.y_m)):
                raise ValueError("pose is not finite")
            command = self._step(observation)
        except ODD_INPUT_ERRORS as exc:
            self._last_error = f"{type(exc).__name__}: {exc}"
            self._speed_factor = 0.0
            command = Command.stop()
        self._command = command
        return command

    def _step(self, observation: Observation) -> Command:
        raise NotImplementedError
