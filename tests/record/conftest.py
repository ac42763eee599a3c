"""A short real recorded run shared by the recording tests.

:func:`record_run` drives the P3-AT on the built-in ``u_trap`` world (it has access points,
so the localiser takes RSSI as well as IMU and encoders) with sonar and laser for a few
simulated seconds, recording everything; :class:`KeepingRecorder` is the real episode
recorder that also keeps a copy of every frame it wrote (and the grid as it was), so the
tests compare what reads back with what was written.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from cli.args import resolve_goal, resolve_map, resolve_start, sim_config
from core.bench.episode import EpisodeConfig, EpisodeResult, run_episode
from core.loop import ControlLoop, Cycle
from core.plan.factory import make_controller
from core.record import EpisodeRecorder, LaserView, Recorder, RecordFrame, RecordParams
from core.record.encode import quantise_grid
from core.robots import load_robot

#: the operator event the run marks at its tenth cycle
TELEOP = ("teleop", "joystick forward", "operator")


@dataclass
class Written:
    """Copies of what the recorder was given: frames (arrays copied) and quantised grids."""

    frames: list[RecordFrame] = field(default_factory=list)
    grids: list[tuple[float, npt.NDArray[np.uint8], tuple[float, float], float]] = field(
        default_factory=list
    )
    teleop_time_s: float = 0.0


class KeepingRecorder(EpisodeRecorder):
    """The real episode recorder, also keeping copies of each frame it writes."""

    def __init__(self, recorder: Recorder, written: Written) -> None:
        super().__init__(recorder)
        self.written = written

    def frame(self, loop: ControlLoop, cycle: Cycle) -> RecordFrame:
        f = super().frame(loop, cycle)
        laser = f.laser
        if laser is not None:
            laser = LaserView(
                laser.ranges_m.copy(), laser.angles_rad.copy(), laser.origin_m, laser.max_range_m
            )
        self.written.frames.append(
            replace(
                f,
                sonar_ranges_m=f.sonar_ranges_m.copy(),
                sonar_fresh=f.sonar_fresh.copy(),
                laser=laser,
                grid=None,
            )
        )
        if f.grid is not None:
            g = f.grid
            self.written.grids.append((f.time_s, quantise_grid(g.cells), g.origin_xy_m, g.cell_m))
        return f

    def on_cycle(self, loop: ControlLoop, cycle: Cycle) -> None:
        super().on_cycle(loop, cycle)
        if len(self.written.frames) == 10:
            self.recorder.event(*TELEOP[:2], who=TELEOP[2])
            self.written.teleop_time_s = cycle.observation.time_s


@dataclass
class RecordedRun:
    path: Path
    result: EpisodeResult
    written: Written


def run_u_trap(
    path: Path | None,
    *,
    max_time_s: float = 4.0,
    chunk_size_bytes: int = 64 * 1024,
) -> tuple[EpisodeResult, Written]:
    """The run (recorded to ``path``, or not recorded when ``path`` is None)."""
    world = resolve_map("u_trap", None, None)
    start = resolve_start(world, None)
    goal = resolve_goal(world, None, start)
    robot = load_robot("p3at")
    nav = make_controller("bbfh", robot, "map", "cone")
    sim_cfg = sim_config("none", 0, "sonar+laser", robot.name)
    cfg = EpisodeConfig(max_time_s=max_time_s)
    written = Written()
    if path is None:
        res = run_episode(world, robot, start, goal, nav, sim_cfg, cfg, pose_source="estimate")
        return res, written
    params = RecordParams(chunk_size_bytes=chunk_size_bytes, overwrite=True)
    with Recorder(path, robot=robot, meta={"map": world.name, "test": True}, params=params) as rec:
        rec.write_map(world)
        observer = KeepingRecorder(rec, written)
        res = run_episode(
            world, robot, start, goal, nav, sim_cfg, cfg, pose_source="estimate", observer=observer
        )
    return res, written


@pytest.fixture(scope="package")
def recorded_run(tmp_path_factory: pytest.TempPathFactory) -> RecordedRun:
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    res, written = run_u_trap(path)
    return RecordedRun(path, res, written)
