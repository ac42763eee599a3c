"""What the session drives: the simulator or a robot, behind one small interface.

:class:`Backend` is what :class:`server.session.RobotSession` needs of either: the control
loop to cycle, a snapshot to publish, and the few operations whose meaning differs between
a simulated and a physical robot (placing it, stopping it, its link). ``make_backend``
builds the one named by ``Settings.backend``:

- ``sim`` (:mod:`.sim`): the pymunk simulator, paced by the session's clock; placing the
  robot moves it, the map is the world.
- ``p3at`` (:mod:`.p3at`): a P3-AT (real, emulated or AMRISim) over ``Settings.robot_url``,
  paced by its SIPs; placing it says where it stands (odometry is re-anchored), the map is a
  backdrop, and the link's state and stop reason are published.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from core.loc.localiser import Estimate, LocaliserParams
from core.loc.mag_calibration import MagCorrection
from core.loop import Cycle
from core.maps.model import Map
from core.nav.base import Navigator
from core.sim import SimSnapshot
from core.types import Command, Pose2D

__all__ = ["Backend", "CycleLoop"]


class CycleLoop(Protocol):
    """The part of :class:`core.loop.ControlLoop` / :class:`core.robot_loop.RobotLoop` the
    session uses."""

    goal_xy_m: tuple[float, float] | None
    control_period_s: float

    @property
    def estimate(self) -> Estimate | None: ...

    def cycle(self, override: Command | None = None, act: bool = True) -> Cycle: ...

    def act(self, command: Command) -> None: ...


class Backend(Protocol):
    kind: str
    #: True: cycles follow the robot's packets and never stop (the robot lives in real
    #: time); the session only decides whether the navigator's command goes out.
    paced_by_robot: bool
    has_localiser: bool

    @property
    def loop(self) -> CycleLoop: ...

    @property
    def time_s(self) -> float: ...

    @property
    def pose(self) -> Pose2D: ...

    def snapshot(self) -> SimSnapshot: ...

    def odometry_pose(self) -> Pose2D | None:
        """The wheels' dead reckoning in the world frame (None when nothing measures it)."""

    def rewire(
        self,
        navigator: Navigator,
        goal_xy_m: tuple[float, float] | None,
        localiser_params: LocaliserParams | None,
    ) -> None:
        """A fresh loop for ``navigator`` (and a fresh localiser at the robot's pose when
        ``localiser_params`` is given and the backend can localise)."""

    def reset(self, start: Pose2D) -> None:
        """A new run from ``start``: the simulator moves there; a robot stays put."""

    def place(self, pose: Pose2D) -> None:
        """The robot is at ``pose`` now (the simulator moves it, a robot re-anchors)."""

    def set_map(self, world_map: Map) -> None:
        """The live map changed (the simulator's walls move; a robot's map is a backdrop)."""

    def load_map(self, world_map: Map, start: Pose2D) -> None:
        """Another map, the robot at ``start`` in it."""

    def set_noise(self, spec: str) -> None: ...

    def halt(self, reason: str) -> None:
        """Stop now and stay stopped until :meth:`release`."""

    def e_stop(self, reason: str) -> None: ...

    def release(self) -> None:
        """Allow motion again (raises ``NotAllowedError`` when the robot cannot move)."""

    def come_to_rest(self, record: Callable[[], None]) -> None:
        """At the goal: bring the robot to a standstill (``record()`` after each step)."""

    def link(self) -> dict[str, object] | None:
        """The link's state for telemetry (``None`` for the simulator)."""

    def link_stop_reason(self) -> str | None:
        """Why the backend stopped the robot on its own (lost link, no packets), or None."""

    def wait_tick(self, timeout_s: float) -> bool:
        """Block until the next packet (robot backends; the simulator returns at once)."""

    @property
    def magnetometer_available(self) -> bool:
        """Whether :meth:`magnetometer_readings` has readings to give (a hub or the simulator)."""

    def magnetometer_readings(self) -> list[tuple[float, float, float]]:
        """The raw magnetometer readings (µT, body FRD) since the previous call, in order."""

    @property
    def mag_correction(self) -> MagCorrection:
        """The correction the localiser applies to the magnetometer."""

    def set_mag_correction(self, correction: MagCorrection) -> None:
        """Correct the magnetometer so from now on (and after a rewire)."""

    def close(self) -> None: ...
