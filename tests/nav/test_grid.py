import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.nav.grid import CertaintyGrid, GridParams
from core.nav.sectors import SectorForceCalculator, SectorParams


def test_robot_starts_in_centre_cell():
    g = CertaintyGrid()
    g.reset(3.27, -1.04)
    assert g.cell_of(3.27, -1.04) == (200, 200)
    cx, cy = g.cell_centre(200, 200)
    assert math.isclose(cx, 3.27) and math.isclose(cy, -1.04)


def test_hits_saturate_at_limit():
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    for _ in range(10):
        g.add_hits(np.array([1.0]), np.array([0.5]))
    row, col = g.cell_of(1.0, 0.5)
    assert g.cells[row, col] == 4.0
    assert g.cells.sum() == 4.0


def test_two_hits_in_one_sweep_count_twice():
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    g.add_hits(np.array([1.0, 1.01]), np.array([0.5, 0.51]))
    row, col = g.cell_of(1.0, 0.5)
    assert g.cells[row, col] == 2.0


def test_hits_outside_the_grid_are_ignored():
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    assert g.add_hits(np.array([100.0]), np.array([0.0])) == 0
    assert g.cells.sum() == 0.0


def test_recentring_keeps_world_positions_of_content():
    p = GridParams(global_cells=101, active_cells=11, recentre_cells=40)
    g = CertaintyGrid(p)
    g.reset(0.0, 0.0)
    g.add_hits(np.array([2.0]), np.array([0.3]))
    g.follow(4.5, 0.0)  # 45 cells east: beyond 40, recentres
    assert g.recentres == 1
    row, col = g.cell_of(2.0, 0.3)
    assert g.cells[row, col] == 1.0
    assert g.cell_of(4.5, 0.0) == (50, 50)
    assert g.cells.sum() == 1.0


def test_no_recentre_before_threshold():
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    g.follow(17.0, 0.0)  # 170 cells
    assert g.recentres == 0


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-15, 15), st.floats(-15, 15)), min_size=1, max_size=60),
    st.floats(-30, 30),
    st.floats(-30, 30),
)
def test_grid_values_stay_in_range(points, rx, ry):
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    xs = np.array([p[0] for p in points])
    ys = np.array([p[1] for p in points])
    for _ in range(3):
        g.add_hits(xs, ys)
    g.follow(rx, ry)
    assert g.cells.min() >= 0.0
    assert g.cells.max() <= g.params.limit
    window = g.active_window_view(rx, ry)
    assert window.shape == (33, 33)


def test_decay_lowers_active_window_only():
    g = CertaintyGrid(GridParams(decay_per_s=1.0))
    g.reset(0.0, 0.0)
    g.add_hits(np.array([0.5, 10.0]), np.array([0.0, 10.0]))
    g.decay(0.0, 0.0, 0.5)
    near = g.cell_of(0.5, 0.0)
    far = g.cell_of(10.0, 10.0)
    assert g.cells[near] == 0.5
    assert g.cells[far] == 1.0


def _wall_grid(y_m: float) -> CertaintyGrid:
    g = CertaintyGrid()
    g.reset(0.0, 0.0)
    xs = np.linspace(-1.5, 1.5, 31)
    for _ in range(4):
        g.add_hits(xs, np.full(xs.shape, y_m))
    return g


def test_sector_forces_follow_heading():
    g = _wall_grid(0.8)  # a wall north of the robot (world +y)
    calc = SectorForceCalculator(33, 0.1, SectorParams())
    w = g.active_window_view(0.0, 0.0)
    facing_east = calc.forces(w, 0.0)  # wall on the robot's left
    facing_north = calc.forces(w, math.pi / 2)  # wall ahead
    facing_west = calc.forces(w, math.pi)  # wall on the right
    assert facing_east.west > 5 * max(facing_east.east, 1e-9)
    assert facing_north.north > facing_north.west and facing_north.north > facing_north.east
    assert facing_west.east > 5 * max(facing_west.west, 1e-9)
    assert math.isclose(facing_east.west, facing_west.east, rel_tol=1e-9)


def test_sector_force_falls_with_distance_squared():
    calc = SectorForceCalculator(33, 0.1, SectorParams(force_constant=1.0))
    g = CertaintyGrid()
    g.reset(0.05, 0.05)  # robot at the centre of its cell
    g.add_hits(np.array([1.05]), np.array([0.05]))  # one cell 1 m ahead (east)
    f1 = calc.forces(g.active_window_view(0.05, 0.05), 0.0)
    g.reset(0.05, 0.05)
    g.add_hits(np.array([0.55]), np.array([0.05]))
    f2 = calc.forces(g.active_window_view(0.05, 0.05), 0.0)
    assert math.isclose(f1.north, 1.0, rel_tol=1e-9)
    assert math.isclose(f2.north, 4.0, rel_tol=1e-9)
    assert f1.north_east + f1.north_west == f1.north


def test_empty_window_gives_zero_forces():
    calc = SectorForceCalculator(33, 0.1, SectorParams())
    f = calc.forces(np.zeros((33, 33)), 1.0)
    assert f.north == f.west == f.east == 0.0


def test_the_compiled_sweep_is_needed_for_speed_and_present():
    """numba is a dependency: the fast path must be there (the numpy one is the fallback)."""
    from core.nav._grid_kernel import COMPILED

    assert COMPILED is not None


sweep_case = st.tuples(
    st.integers(1, 16),
    st.floats(-3.0, 3.0),
    st.floats(-3.0, 3.0),
    st.floats(-math.pi, math.pi),
    st.integers(0, 2**32 - 1),
)


@settings(max_examples=200, deadline=None)
@given(sweep_case)
def test_compiled_and_numpy_sweeps_give_identical_grids(case):
    beams, x, y, heading, seed = case
    rng = np.random.default_rng(seed)
    params = GridParams(global_cells=61, active_cells=11, recentre_cells=20, clear_decrement=0.5)
    fast, slow = CertaintyGrid(params), CertaintyGrid(params, compiled=False)
    start = rng.integers(0, 5, (61, 61)).astype(np.float64)  # content to clear and to saturate
    for grid in (fast, slow):
        grid.reset(0.0, 0.0)
        grid.cells[:] = start
    for _ in range(4):  # a few sweeps, so clearing meets earlier hits
        ox = x + rng.uniform(-0.3, 0.3, beams)
        oy = y + rng.uniform(-0.3, 0.3, beams)
        angle = heading + rng.uniform(-math.pi, math.pi, beams)
        # Ranges past the update range, under the minimum, and beyond the grid's edge.
        r = rng.choice([0.05, 0.4, 1.3, 2.9, 3.3, 4.9, 9.0], beams) + rng.uniform(0, 0.05, beams)
        hits = [g.sweep(ox, oy, np.cos(angle), np.sin(angle), r, 0.1) for g in (fast, slow)]
        assert hits[0] == hits[1]
    np.testing.assert_array_equal(fast.cells, slow.cells)
