"""VFH+: enlargement, hysteresis, turning mask and candidate costs."""

import math

import numpy as np
import pytest

from core.nav.vfh import PolarGeometry, Valley
from core.nav.vfhplus import (
    EnlargedPolarHistogram,
    VFHPlusNavigator,
    binary_histogram,
    candidate_directions,
    load_vfhplus_params,
    masked_histogram,
)
from core.robots import load_robot
from core.types import Observation, Pose2D

N = 72


def test_paper_cost_weights_are_on_file() -> None:
    p = load_vfhplus_params()
    assert (p.mu1, p.mu2, p.mu3) == (5.0, 2.0, 2.0)
    assert p.tau_low < p.tau_high


def test_a_cell_is_enlarged_over_asin_r_over_d() -> None:
    g = PolarGeometry(33, 0.1, 5.0)
    hist = EnlargedPolarHistogram(g, enlarge_radius_m=0.5, magnitude_a=5.0)
    window = np.zeros((33, 33))
    window[16, 16 + 10] = 2.0  # 1 m due east: bearing 0, gamma = asin(0.5) = 30 deg
    h = hist(window)
    b = 4.0 / g.max_distance_m**2
    value = 4.0 * (5.0 - b * 1.0)
    covered = np.flatnonzero(h)
    # Sector centres within 30 deg of 0: 2.5 .. 27.5 and -2.5 .. -27.5 -> 6 + 6 sectors.
    assert sorted(covered.tolist()) == [*range(6), *range(N - 6, N)]
    assert np.allclose(h[covered], value)
    # The farthest cell still counts (a - b d_max^2 = 1).
    corner = np.zeros((33, 33))
    corner[0, 0] = 1.0
    assert hist(corner).max() == pytest.approx(1.0)


def test_binary_histogram_has_hysteresis() -> None:
    primary = np.array([10.0, 80.0, 200.0, 80.0])
    prev = np.array([True, False, False, True])
    blocked = binary_histogram(primary, prev, 60.0, 120.0)
    assert blocked.tolist() == [False, False, True, True]


def test_car_mask_blocks_directions_behind_a_near_left_obstacle() -> None:
    g = PolarGeometry(33, 0.1, 5.0)
    window = np.zeros((33, 33))
    window[16 + 5, 16 + 2] = 4.0  # 0.2 m ahead, 0.5 m left: inside the left turning circle
    free = np.zeros(N, dtype=bool)
    masked, left, right = masked_histogram(free, window, g, 0.0, 0.46, 0.5, 2.0)
    assert left == pytest.approx(math.atan2(0.5, 0.2))
    assert right == -math.pi
    assert masked[(90 // 5)] and masked[(120 // 5)]  # 90 deg and more to the left: masked
    assert not masked[0] and not masked[N - 18]  # ahead and hard right stay open
    # A skid-steer robot (turn radius 0) masks nothing.
    unmasked, left, right = masked_histogram(free, window, g, 0.0, 0.0, 0.5, 2.0)
    assert not unmasked.any() and (left, right) == (math.pi, -math.pi)


def test_candidates_of_wide_and_narrow_openings() -> None:
    wide = Valley(10, 40, 31)
    assert candidate_directions([wide], 20.0, 16, N) == [18.0, 33.0, 20.0]
    assert candidate_directions([wide], 50.0, 16, N) == [18.0, 33.0]
    assert candidate_directions([Valley(60, 69, 10)], 0.0, 16, N) == [65.0]


def observe(pose: Pose2D, goal: tuple[float, float]) -> Observation:
    return Observation(0.0, pose, np.full(16, 5.0), np.zeros(16, dtype=bool), goal)


def test_cost_prefers_the_opening_toward_the_goal() -> None:
    nav = VFHPlusNavigator(load_robot("p3at"))
    pose = Pose2D(0.0, 0.0, 0.0)
    nav.step(observe(pose, (4.0, 0.0)))
    for y in np.arange(-0.3, 1.51, 0.1):  # a wall ahead; the open side nearer the goal is right
        row, col = nav.grid.cell_of(1.2, float(y))
        nav.grid.cells[row, col] = 4.0
    cmd = nav.step(observe(pose, (4.0, 0.0)))
    ex = nav.explain()
    masked = ex["masked_histogram"]
    assert isinstance(masked, list) and masked[0] == 1  # ahead blocked
    costs, cands = ex["costs"], ex["candidates_deg"]
    assert isinstance(costs, list) and isinstance(cands, list) and len(cands) >= 2
    best = cands[int(np.argmin(costs))]
    assert 270.0 < best < 360.0  # to the right
    assert cmd.turn_rate_radps < 0.0


def test_turn_limits_are_reported_for_the_car_only() -> None:
    car = VFHPlusNavigator(load_robot("car"))
    skid = VFHPlusNavigator(load_robot("p3at"))
    assert car.turn_radius_m == pytest.approx(0.268 / math.tan(math.radians(30.0)))
    assert skid.turn_radius_m == 0.0
    assert car.enlarge_radius_m == pytest.approx(load_robot("car").radius_m + 0.1)
