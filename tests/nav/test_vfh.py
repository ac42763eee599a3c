"""VFH: polar histogram, smoothing, valleys and direction choice on hand-made grids."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.nav.grid import GridParams
from core.nav.vfh import (
    PolarGeometry,
    Valley,
    VFHNavigator,
    choose_direction,
    find_valleys,
    load_vfh_params,
    smooth_histogram,
    vfh_primary_histogram,
)
from core.robots import load_robot
from core.types import Observation, Pose2D

N = 72  # 5 degree sectors


def geometry(cells: int = 33) -> PolarGeometry:
    return PolarGeometry(cells, 0.1, 5.0)


def test_thesis_parameters_are_the_defaults_on_file() -> None:
    p = load_vfh_params()
    assert (p.sector_deg, p.smoothing_l, p.threshold, p.s_max_sectors, p.h_m) == (
        5.0,
        5,
        49.0,
        16,
        49.0,
    )
    assert p.grid.active_cells == 33 and p.grid.cell_m == 0.1


def test_one_cell_fills_its_sector_with_c_squared_a_minus_b_d() -> None:
    g = geometry()
    window = np.zeros((33, 33))
    window[16 + 5, 16 + 5] = 3.0  # 0.5 m east and north: bearing 45 deg, d = 0.707 m
    h = vfh_primary_histogram(window, g, magnitude_a=10.0)
    d = math.hypot(0.5, 0.5)
    b = 10.0 / g.max_distance_m
    assert g.max_distance_m == pytest.approx(math.hypot(1.6, 1.6))
    assert h[9] == pytest.approx(9.0 * (10.0 - b * d))  # sector 9 = [45, 50) deg
    assert np.count_nonzero(h) == 1


def test_far_corner_adds_nothing() -> None:
    window = np.zeros((33, 33))
    window[0, 0] = 4.0
    assert vfh_primary_histogram(window, geometry(), 10.0).sum() == pytest.approx(0.0)


def test_smoothing_spreads_an_impulse_as_a_triangle_and_wraps() -> None:
    h = np.zeros(N)
    h[1] = 11.0
    s = smooth_histogram(h, 5)
    assert s[1] == pytest.approx(5.0)  # l h_k / (2 l + 1)
    assert s[0] == pytest.approx(4.0) and s[2] == pytest.approx(4.0)
    assert s[N - 3] == pytest.approx(1.0)  # wraps past sector 0
    assert s[(1 + 5) % N] == 0.0 and s[N - 4] == 0.0
    assert s.sum() == pytest.approx(11.0 * 25 / 11)


def test_valleys_are_circular_runs_of_free_sectors() -> None:
    free = np.ones(N, dtype=bool)
    free[10:20] = False
    free[40:42] = False
    valleys = find_valleys(free)
    assert Valley(20, 39, 20) in valleys
    assert Valley(42, 9, 40) in valleys  # wraps past 0
    assert len(valleys) == 2
    assert find_valleys(np.zeros(N, dtype=bool)) == []
    assert find_valleys(np.ones(N, dtype=bool)) == [Valley(0, N - 1, N)]


def test_goal_inside_a_wide_valley_is_headed_for() -> None:
    valleys = [Valley(20, 60, 41)]
    direction, v = choose_direction(valleys, 40.3, 16, N) or (None, None)
    assert v == valleys[0] and direction == pytest.approx(40.3)


def test_goal_behind_an_obstacle_keeps_half_s_max_from_the_near_border() -> None:
    # Blocked 0..19 (goal at 10); the free valley 20..71 starts on the goal's left.
    valleys = [Valley(20, 71, 52)]
    direction, _ = choose_direction(valleys, 12.0, 16, N) or (None, None)
    assert direction == pytest.approx(20 + 8)
    direction, _ = choose_direction(valleys, 5.0, 16, N) or (None, None)
    assert direction == pytest.approx((72 - 8) % N)  # nearer the other border, wrapped


def test_narrow_valley_is_crossed_through_its_middle() -> None:
    valleys = [Valley(30, 39, 10), Valley(50, 69, 20)]
    direction, v = choose_direction(valleys, 33.0, 16, N) or (None, None)
    assert v == valleys[0] and direction == pytest.approx(35.0)


def test_nearest_valley_to_the_goal_wins() -> None:
    valleys = [Valley(2, 30, 29), Valley(50, 69, 20)]
    _, v = choose_direction(valleys, 45.0, 16, N) or (None, None)
    assert v == valleys[1]


def fresh_observation(pose: Pose2D, goal: tuple[float, float]) -> Observation:
    """No sonar fired: the navigator decides on the grid it already holds."""
    return Observation(0.0, pose, np.full(16, 5.0), np.zeros(16, dtype=bool), goal)


def test_navigator_steers_round_a_hand_made_wall() -> None:
    nav = VFHNavigator(load_robot("p3at"))
    pose = Pose2D(0.0, 0.0, 0.0)
    nav.step(fresh_observation(pose, (5.0, 0.0)))  # anchors the grid on the robot
    for y in np.arange(-0.6, 1.61, 0.1):  # a wall 1 m ahead, longer on the left
        row, col = nav.grid.cell_of(1.0, float(y))
        nav.grid.cells[row, col] = 4.0
    cmd = nav.step(fresh_observation(pose, (5.0, 0.0)))
    ex = nav.explain()
    hist = ex["smoothed_histogram"]
    assert isinstance(hist, list) and hist[0] >= 49.0  # straight ahead is blocked
    valley = ex["chosen_valley"]
    assert isinstance(valley, dict)
    direction = ex["direction_deg"]
    assert isinstance(direction, float) and -90.0 < direction - 360.0 < -20.0  # right
    assert cmd.turn_rate_radps < 0.0  # turning right, the wall's short side


def test_navigator_heads_straight_for_a_clear_goal() -> None:
    nav = VFHNavigator(load_robot("car"))
    cmd = nav.step(fresh_observation(Pose2D(0.0, 0.0, 0.0), (3.0, 3.0)))
    assert nav.explain()["direction_deg"] == pytest.approx(45.0)
    assert cmd.steering_rad == pytest.approx(math.radians(30.0))  # clamped to the limit
    assert cmd.speed_mps == pytest.approx(0.3)


def test_smaller_window_is_a_parameter() -> None:
    p = load_vfh_params()
    nav = VFHNavigator(load_robot("p3at"), params=type(p)(grid=GridParams(active_cells=25)))
    assert nav.geometry.max_distance_m == pytest.approx(math.hypot(1.2, 1.2))


@pytest.mark.parametrize("l", [1, 2, 5, 8])
def test_smoothing_equals_the_paper_s_weighted_sum(l: int) -> None:  # noqa: E741
    rng = np.random.default_rng(l)
    h = rng.random(N) * 100.0
    expected = np.array(
        [
            sum((l - abs(i)) * h[(k + i) % N] for i in range(-(l - 1), l)) / (2 * l + 1)
            for k in range(N)
        ]
    )
    assert np.allclose(smooth_histogram(h, l), expected)


@given(st.lists(st.booleans(), min_size=1, max_size=80))
@settings(max_examples=200, deadline=None)
def test_valleys_cover_exactly_the_free_sectors_once(free_list: list[bool]) -> None:
    free = np.array(free_list, dtype=bool)
    n = free.size
    valleys = find_valleys(free)
    covered = np.zeros(n, dtype=int)
    for v in valleys:
        for k in range(v.sectors):
            covered[(v.start + k) % n] += 1
        if v.sectors < n:  # maximal: blocked on both sides
            assert not free[(v.start - 1) % n] and not free[(v.end + 1) % n]
        assert (v.start + v.sectors - 1) % n == v.end
    assert np.array_equal(covered, free.astype(int))
