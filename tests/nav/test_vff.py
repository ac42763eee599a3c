"""VFF: repulsion of grid cells, attraction of the goal, speed reduction."""

import math

import numpy as np
import pytest

from core.nav.vff import RepulsionField, VFFNavigator, load_vff_params
from core.robots import load_robot
from core.types import Observation, Pose2D


def test_a_cell_pushes_away_with_c_over_d_squared() -> None:
    field = RepulsionField(33, 0.1, constant=0.1, min_distance_m=0.2)
    window = np.zeros((33, 33))
    window[16, 16 + 5] = 4.0  # 0.5 m east
    fx, fy = field.force(window)
    assert fx == pytest.approx(-0.1 * 4.0 / 0.25)
    assert fy == pytest.approx(0.0, abs=1e-12)
    window[16 + 3, 16 - 4] = 2.0  # 0.4 m west, 0.3 m north: d = 0.5
    fx2, fy2 = field.force(window)
    assert fx2 - fx == pytest.approx(0.1 * 2.0 / 0.25 * 0.8)
    assert fy2 - fy == pytest.approx(-0.1 * 2.0 / 0.25 * 0.6)


def observe(pose: Pose2D, goal: tuple[float, float]) -> Observation:
    return Observation(0.0, pose, np.full(16, 5.0), np.zeros(16, dtype=bool), goal)


def test_free_space_steers_at_the_goal_at_full_speed() -> None:
    nav = VFFNavigator(load_robot("p3at"))
    cmd = nav.step(observe(Pose2D(0.0, 0.0, 0.0), (2.0, 0.2)))
    ex = nav.explain()
    forces = ex["forces"]
    assert isinstance(forces, dict)
    assert forces["resultant_direction_deg"] == pytest.approx(math.degrees(math.atan2(0.2, 2.0)))
    assert cmd.speed_mps == pytest.approx(0.3)
    assert cmd.turn_rate_radps == pytest.approx(1.5 * math.atan2(0.2, 2.0))


def test_obstacle_ahead_left_deflects_right_and_slows() -> None:
    nav = VFFNavigator(load_robot("car"))
    pose = Pose2D(0.0, 0.0, 0.0)
    nav.step(observe(pose, (4.0, 0.0)))
    for y in np.arange(-0.1, 0.61, 0.1):
        row, col = nav.grid.cell_of(0.6, float(y))
        nav.grid.cells[row, col] = 4.0
    cmd = nav.step(observe(pose, (4.0, 0.0)))
    p = load_vff_params()
    assert cmd.steering_rad is not None and cmd.steering_rad < 0.0
    assert p.min_speed_factor * 0.3 <= cmd.speed_mps < 0.3
    forces = nav.explain()["forces"]
    assert isinstance(forces, dict) and forces["repulsive"][0] < 0.0
