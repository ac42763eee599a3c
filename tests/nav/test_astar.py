"""A*: optimal on small grids (against brute-force Dijkstra), rasterising and inflating maps."""

import itertools
import math

import numpy as np
import pytest

from core.maps.model import Bounds, Map, Obstacle, rectangle
from core.nav.astar import (
    OccupancyGrid,
    astar,
    occupancy_from_certainty,
    rasterise_map,
    reference_path,
    shortest_path,
)
from core.nav.grid import CertaintyGrid, GridParams
from core.robots import load_robot
from tests.grid_reference import shortest_cells

SQRT2 = math.sqrt(2.0)


def path_cost(path: list[tuple[int, int]], occ: np.ndarray) -> float:
    total = 0.0
    for (r0, c0), (r1, c1) in itertools.pairwise(path):
        dr, dc = r1 - r0, c1 - c0
        assert max(abs(dr), abs(dc)) == 1, "moves are to the 8 neighbours"
        assert not occ[r1, c1]
        if dr and dc:
            assert not occ[r0 + dr, c0] and not occ[r0, c0 + dc], "no corner cutting"
        total += SQRT2 if dr and dc else 1.0
    return total


@pytest.mark.parametrize("seed", range(12))
def test_astar_matches_brute_force_dijkstra_on_random_grids(seed: int) -> None:
    rng = np.random.default_rng(seed)
    occ = rng.random((9, 11)) < 0.3
    occ[0, 0] = occ[8, 10] = False
    grid = OccupancyGrid(occ)
    truth = shortest_cells(occ, (0, 0))
    for goal in [(8, 10), (4, 5), (0, 10), (8, 0)]:
        if occ[goal]:
            continue
        found = astar(grid, (0, 0), goal)
        if math.isinf(truth[goal]):
            assert found is None
            continue
        assert found is not None
        path, cost = found
        assert path[0] == (0, 0) and path[-1] == goal
        assert cost == pytest.approx(truth[goal])
        assert path_cost(path, occ) == pytest.approx(cost)


def test_walled_off_goal_has_no_path() -> None:
    occ = np.zeros((5, 5), dtype=bool)
    occ[:, 2] = True
    assert astar(OccupancyGrid(occ), (0, 0), (4, 4)) is None
    assert astar(OccupancyGrid(occ), (0, 2), (4, 4)) is None  # start inside an obstacle


def test_rasterise_marks_centres_within_the_inflation() -> None:
    m = Map(
        "disc",
        Bounds(0.0, 0.0, 4.0, 4.0),
        obstacles=(Obstacle("circle", ((2.0, 2.0),), radius_m=0.5),),
        boundary_walls=False,
    )
    grid = rasterise_map(m, cell_m=0.1, inflate_m=0.3)
    assert grid.shape == (40, 40)
    centres_y, centres_x = np.meshgrid(
        np.arange(40) * 0.1 + 0.05, np.arange(40) * 0.1 + 0.05, indexing="ij"
    )
    expected = np.hypot(centres_x - 2.0, centres_y - 2.0) <= 0.8
    assert np.array_equal(grid.occupied, expected)


def test_thin_wall_does_not_leak_diagonally() -> None:
    m = Map(
        "wall",
        Bounds(0.0, 0.0, 3.0, 3.0),
        obstacles=(Obstacle("polyline", ((0.0, 0.0), (3.0, 3.0)), thickness_m=0.02),),
        boundary_walls=False,
    )
    grid = rasterise_map(m, cell_m=0.1, inflate_m=0.0)
    assert shortest_path(grid, (2.5, 0.5), (0.5, 2.5)) is None


def test_open_room_path_is_the_straight_line_when_pulled_taut() -> None:
    m = Map("room", Bounds(-1.0, -1.0, 5.0, 4.0))
    robot = load_robot("p3at")
    taut = reference_path(m, robot, (0.0, 0.0), (4.0, 3.0))
    assert taut is not None and taut.length_m == pytest.approx(5.0)
    grid = rasterise_map(m, 0.1, robot.half_width_m)
    octile = shortest_path(grid, (0.0, 0.0), (4.0, 3.0))
    assert octile is not None and 5.0 < octile.length_m <= 5.0 * 1.09  # 8-connected excess


def test_wall_makes_the_path_go_round_its_end() -> None:
    m = Map("wall", Bounds(-1.0, -3.0, 7.0, 3.0), obstacles=(rectangle(2.9, -3.0, 3.1, 1.0),))
    robot = load_robot("p3at")
    path = reference_path(m, robot, (0.0, 0.0), (6.0, 0.0))
    assert path is not None
    # Round the wall's end at y = 1 + inflation: at least the two tangent legs.
    clear = 1.0 + robot.half_width_m
    lower_bound = 2 * math.hypot(3.0, clear)
    assert lower_bound <= path.length_m <= lower_bound + 0.3
    assert max(y for _, y in path.points_m) >= clear
    assert path.points_m[0] == (0.0, 0.0) and path.points_m[-1] == (6.0, 0.0)


def test_start_inside_the_inflation_snaps_to_free_space() -> None:
    m = Map("room", Bounds(0.0, 0.0, 4.0, 4.0))
    robot = load_robot("p3at")
    path = reference_path(m, robot, (0.1, 2.0), (3.0, 2.0))  # 0.1 m from the west wall
    assert path is not None and path.length_m == pytest.approx(2.9, abs=0.05)


def test_inflation_by_cells_matches_brute_force() -> None:
    rng = np.random.default_rng(3)
    occ = rng.random((15, 12)) < 0.05
    grid = OccupancyGrid(occ, (0.0, 0.0), 0.1)
    grown = grid.inflated(0.25)
    rows, cols = np.nonzero(occ)
    for r in range(15):
        for c in range(12):
            near = np.hypot(rows - r, cols - c).min() * 0.1 <= 0.25
            assert grown.occupied[r, c] == near
    assert grid.inflated(0.0) is grid


def test_plans_on_the_navigator_s_certainty_grid() -> None:
    cg = CertaintyGrid(GridParams(global_cells=101, active_cells=33, recentre_cells=30))
    cg.reset(0.0, 0.0)
    ys = np.arange(-1.5, 0.51, 0.05)
    for _ in range(2):  # certainty 2 along a wall 1 m ahead, open above y = 0.5
        cg.add_hits(np.full(ys.size, 1.0), ys)
    cg.add_hits(np.array([0.5]), np.array([-0.5]))  # one stray reading, certainty 1
    occ = occupancy_from_certainty(cg, certainty_min=2.0, inflate_m=0.3)
    assert not occ.occupied[occ.cell_of(0.5, -0.5)]
    path = shortest_path(occ, (0.0, 0.0), (2.0, 0.0), smooth=True)
    assert path is not None
    assert max(y for _, y in path.points_m) > 0.5 + 0.3 - 0.1  # round the wall's open end
    # Two legs past the wall's end: its last cell's centre (1.0, 0.5) grown by 0.3 m.
    lower_bound = 2.0 * math.hypot(1.0, 0.8)
    assert lower_bound <= path.length_m <= lower_bound + 0.3
