"""CRBC: sector forces from the current scan only, through BBFH's behaviours."""

import json

import numpy as np
import pytest

from core.nav.crbc import CRBCNavigator, load_crbc_params
from core.robots import load_robot
from core.types import Observation, Pose2D


def scan(ranges: dict[int, float], fresh: bool = True) -> tuple[np.ndarray, np.ndarray]:
    r = np.full(16, 5.0)
    for i, v in ranges.items():
        r[i] = v
    return r, np.full(16, fresh)


def observe(ranges: dict[int, float], goal: tuple[float, float] = (5.0, 0.0)) -> Observation:
    r, f = scan(ranges)
    return Observation(0.0, Pose2D(0.0, 0.0, 0.0), r, f, goal)


def test_one_echo_ahead_is_a_north_force_of_kf_c_over_d_squared() -> None:
    robot = load_robot("p3at")
    nav = CRBCNavigator(robot)
    p = load_crbc_params()
    nav.step(observe({3: 0.755}))  # sonar 3 at (0.245, 0.027) m, 10 deg: echo ~1 m ahead
    ex = nav.explain()
    forces = ex["forces"]
    assert isinstance(forces, dict) and ex["echoes"] == 1
    # The echo lands on the cell 1.0 m ahead, 0.16 m left (rounded to 0.1 m cells).
    d2 = 1.0**2 + 0.2**2
    assert forces["north"] == pytest.approx(p.sectors.force_constant * p.echo_certainty / d2)
    assert forces["north_west"] == pytest.approx(forces["north"])
    assert forces["west"] == 0.0 and forces["east"] == 0.0


def test_forces_forget_the_previous_scan() -> None:
    nav = CRBCNavigator(load_robot("p3at"))
    nav.step(observe({3: 0.8, 4: 0.8}))
    nav.step(observe({}))
    forces = nav.explain()["forces"]
    assert isinstance(forces, dict) and all(v == 0.0 for v in forces.values())


def test_wall_close_ahead_makes_the_arbiter_avoid() -> None:
    nav = CRBCNavigator(load_robot("p3at"))
    ranges = {2: 0.55, 3: 0.35, 4: 0.35, 5: 0.4}  # a wall 0.6 m ahead, nearer on the right
    cmd = nav.step(observe(ranges))
    ex = nav.explain()
    assert ex["mode"] == "obstacle_avoidance"
    assert cmd.speed_mps < 0.3
    behaviour = ex["behaviour"]
    assert isinstance(behaviour, dict) and behaviour["turn_deg"] > 0.0  # away, to the left
    json.dumps(ex, allow_nan=False)


def test_clear_scan_seeks_the_goal() -> None:
    nav = CRBCNavigator(load_robot("car"))
    cmd = nav.step(observe({}, goal=(3.0, 3.0)))
    assert nav.explain()["mode"] == "goal_seeking"
    assert cmd.steering_rad is not None and cmd.steering_rad > 0.0
