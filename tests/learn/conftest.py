"""A short real demonstration shared by the learning tests.

:func:`record_partial_demo` drives the car in the built-in ``parallel_walls`` world for a
few simulated seconds, recorded with the real recorder: BBFH drives, except in the window
``OPERATOR_S`` where the scripted wall-following expert takes over (as an operator
grabbing the joystick would), and the recording is marked as a demonstration for
``wall_following_left``. :class:`Keeping` remembers, per cycle, who drove, the command sent
and what BBFH fed its networks, so the tests compare what the loader finds with the truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from core.bench.episode import EpisodeConfig, run_episode
from core.learn import ScriptedExpert
from core.loop import ControlLoop, Cycle
from core.maps import StartPose
from core.maps.loader import load_map
from core.nav.bbfh import BBFHNavigator
from core.record import EpisodeRecorder, Recorder, RecordParams
from core.robots import load_robot
from core.types import Command

BEHAVIOUR = "wall_following_left"
#: the operator drives from (inclusive) .. to (exclusive), simulated seconds
OPERATOR_S = (1.0, 3.5)
DURATION_S = 5.0


@dataclass
class Truth:
    """Per cycle: time, whether the operator drove, the command sent, BBFH's inputs."""

    times: list[float] = field(default_factory=list)
    operator: list[bool] = field(default_factory=list)
    commands: list[Command] = field(default_factory=list)
    inputs: list[dict[str, dict[str, float]]] = field(default_factory=list)


class PartTimeOperator:
    """The expert's command inside the window, None (the navigator drives) outside."""

    def __init__(self, window: tuple[float, float]) -> None:
        self.window = window
        self.expert = ScriptedExpert(BEHAVIOUR)

    def command(self, loop: ControlLoop) -> Command | None:
        t = loop.sim.time_s
        if self.window[0] - 1e-9 <= t < self.window[1] - 1e-9:
            return self.expert.command(loop)
        return None


class Keeping(EpisodeRecorder):
    def __init__(self, recorder: Recorder, truth: Truth, window: tuple[float, float]) -> None:
        super().__init__(recorder, explain=False)
        self.truth = truth
        self.window = window

    def on_cycle(self, loop: ControlLoop, cycle: Cycle) -> None:
        super().on_cycle(loop, cycle)
        t = cycle.observation.time_s
        self.truth.times.append(t)
        self.truth.operator.append(self.window[0] - 1e-9 <= t < self.window[1] - 1e-9)
        self.truth.commands.append(cycle.command)
        nav = loop.navigator
        assert isinstance(nav, BBFHNavigator)
        self.truth.inputs.append(nav.behaviour_inputs())


@dataclass
class Demo:
    path: Path
    truth: Truth


def record_partial_demo(
    path: Path,
    *,
    window: tuple[float, float] = OPERATOR_S,
    duration_s: float = DURATION_S,
    mark: str | None = BEHAVIOUR,
) -> Demo:
    from core.bench.runner import default_maps_dir

    world = load_map(default_maps_dir() / "parallel_walls.json")
    robot = load_robot("car")
    start = StartPose("S", -4.0, -0.2, 0.0)  # in the corridor, the north wall on the left
    truth = Truth()
    meta: dict[str, object] = {"map": world.name, "test": True}
    with Recorder(path, robot=robot, meta=meta, params=RecordParams(overwrite=True)) as rec:
        rec.write_map(world)
        if mark is not None:
            rec.mark_demo(mark, who="operator", time_s=0.0)
        run_episode(
            world, robot, start, world.goals[0], BBFHNavigator(robot), None,
            EpisodeConfig(max_time_s=duration_s), observer=Keeping(rec, truth, window),
            driver=PartTimeOperator(window),
        )  # fmt: skip
    return Demo(path, truth)


@pytest.fixture(scope="package")
def partial_demo(tmp_path_factory: pytest.TempPathFactory) -> Demo:
    return record_partial_demo(tmp_path_factory.mktemp("demo") / "demo.mcap")
