"""The baselines behind the Navigator interface: registry, odd input, explanations, files."""

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from core.maps.model import Bounds, Map, rectangle
from core.nav.base import Navigator
from core.nav.bbfh import BBFHNavigator
from core.nav.crbc import load_crbc_params
from core.nav.drive_command import steering_command
from core.nav.grid import CertaintyGrid
from core.nav.registry import controller_names, make_navigator
from core.nav.sonar_grid import SonarGridUpdater, SonarRing
from core.nav.vff import load_vff_params
from core.nav.vfh import VFHNavigator, load_vfh_params
from core.nav.vfhplus import load_vfhplus_params
from core.robots import load_robot
from core.sim import SimConfig, Simulator, parse_noise
from core.types import Command, Observation, Pose2D

BASELINES = ("vff", "vfh", "vfhplus", "crbc")


def observe(
    pose: Pose2D, n: int = 16, goal: tuple[float, float] | None = (3.0, 0.0)
) -> Observation:
    return Observation(0.0, pose, np.full(n, 1.0), np.ones(n, dtype=bool), goal)


@pytest.mark.parametrize("name", BASELINES)
def test_registered_and_a_navigator(name: str) -> None:
    assert name in controller_names()
    nav = make_navigator(name, load_robot("p3at"))
    assert isinstance(nav, Navigator)
    assert nav.name == name
    json.dumps(nav.explain(), allow_nan=False)  # before any step too


@pytest.mark.parametrize("robot_name", ["p3at", "car"])
@pytest.mark.parametrize("name", BASELINES)
def test_odd_input_stops_instead_of_raising(name: str, robot_name: str) -> None:
    nav = make_navigator(name, load_robot(robot_name))
    assert nav.step(observe(Pose2D(0.0, 0.0, 0.0), n=3)).is_stop
    assert "sonar" in str(nav.explain()["error"])
    assert nav.step(observe(Pose2D(math.nan, 0.0, 0.0))).is_stop
    assert nav.step(observe(Pose2D(0.0, 0.0, 0.0), goal=None)).is_stop
    assert not nav.goal_reached
    moving = nav.step(observe(Pose2D(0.0, 0.0, 0.0)))
    assert moving.speed_mps > 0.0
    json.dumps(nav.explain(), allow_nan=False)


@pytest.mark.parametrize("name", BASELINES)
def test_goal_reached_stops_and_reset_clears_it(name: str) -> None:
    nav = make_navigator(name, load_robot("p3at"))
    assert nav.step(observe(Pose2D(2.8, 0.0, 0.0))).is_stop
    assert nav.goal_reached
    assert nav.step(observe(Pose2D(0.0, 0.0, 0.0))).is_stop  # stays reached until reset
    nav.reset()
    assert not nav.goal_reached


def test_drive_mapping_is_bbfh_s() -> None:
    for robot_name in ("p3at", "car"):
        robot = load_robot(robot_name)
        bbfh = BBFHNavigator(robot)
        for steering_deg, speed in [(0.0, 1.0), (12.5, 0.4), (-30.0, 0.0), (-7.0, -0.5)]:
            ours = steering_command(robot, steering_deg, speed, bbfh.params.skid_turn_gain)
            theirs = bbfh.to_command(steering_deg, speed)
            assert ours == theirs


def test_shared_sonar_update_builds_bbfh_s_grid() -> None:
    """Same observations, same grid: the baselines see the world exactly as BBFH does."""
    world = Map("box", Bounds(-3.0, -3.0, 3.0, 3.0), obstacles=(rectangle(1.0, -0.5, 1.3, 0.8),))
    robot = load_robot("p3at")
    sim = Simulator(world, robot, Pose2D(-1.0, 0.0, 0.3), SimConfig(noise=parse_noise("thesis")))
    bbfh = BBFHNavigator(robot)
    vfh = VFHNavigator(robot)
    assert vfh.params.grid == bbfh.params.grid
    assert vfh.params.range_median_window == bbfh.params.range_median_window
    for _ in range(30):
        scan = sim.sense()
        obs = Observation(sim.time_s, sim.pose, scan.ranges_m, scan.fresh, (2.5, 2.5))
        bbfh.step(obs)
        vfh.step(obs)
        sim.step(Command(0.1, 0.3), 0.1)
    assert bbfh.grid.cells.sum() > 0.0
    assert np.array_equal(bbfh.grid.cells, vfh.grid.cells)


def test_updater_ignores_stale_and_far_readings() -> None:
    robot = load_robot("p3at")
    grid = CertaintyGrid()
    updater = SonarGridUpdater(SonarRing(robot), grid)
    ranges = np.full(16, 4.5)  # beyond the 3.3 m update range: clears, adds nothing
    ranges[[3, 4]] = 1.0
    fresh = np.ones(16, dtype=bool)
    fresh[4] = False  # sonar 4's 1 m echo is an old reading
    hits = updater.update(Observation(0.0, Pose2D(0.0, 0.0, 0.0), ranges, fresh, None))
    assert hits == 1 and grid.cells.sum() == 1.0


@pytest.mark.parametrize(
    ("loader", "fmt"),
    [
        (load_vff_params, "nfnav-vff"),
        (load_vfh_params, "nfnav-vfh"),
        (load_vfhplus_params, "nfnav-vfhplus"),
        (load_crbc_params, "nfnav-crbc"),
    ],
)
def test_parameter_files_document_and_validate(
    loader: Callable[..., Any], fmt: str, tmp_path: Path
) -> None:
    params = loader()
    assert "Borenstein" in params.comment or "thesis" in params.comment
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": fmt, "no_such_key": 1}))
    with pytest.raises(ValueError, match="no_such_key"):
        loader(bad)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"format": "nfnav-bbfh"}))
    with pytest.raises(ValueError, match="format"):
        loader(wrong)
