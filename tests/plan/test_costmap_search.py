"""Costmap inflation and the planner's search on small hand-made grids."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.maps.model import Bounds, Map, Obstacle
from core.plan._search_kernel import COMPILED, astar_cost
from core.plan.costmap import Costmap, Frame, frame_of_map, static_layer
from core.plan.params import load_plan_params
from core.plan.search import plan_path
from core.types import Observation
from tests.grid_reference import cheapest_costs

PARAMS = load_plan_params()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_astar_is_optimal_against_brute_force_dijkstra(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cost = 1.0 + 3.0 * rng.random((9, 11))
    cost[rng.random((9, 11)) < 0.25] = np.inf
    cost[0, 0] = cost[8, 10] = 1.0
    best = cheapest_costs(cost, (0, 0))[8, 10]
    cells, total = astar_cost(cost, 0, 0, 8, 10, 10**6)
    if not math.isfinite(best):
        assert cells.shape[0] == 0 and total == math.inf
        return
    assert total == pytest.approx(best, rel=1e-9)
    assert tuple(cells[0]) == (0, 0) and tuple(cells[-1]) == (8, 10)
    assert all(math.isfinite(cost[r, c]) for r, c in cells)
    if COMPILED is not None:
        compiled_cells, compiled_total = COMPILED(cost, 0, 0, 8, 10, 10**6)
        assert compiled_total == pytest.approx(total, rel=1e-12)
        assert np.array_equal(compiled_cells, cells)


def test_search_gives_up_past_its_expansion_limit() -> None:
    cost = np.ones((50, 50))
    cells, total = astar_cost(cost, 0, 0, 49, 49, 10)
    assert cells.shape[0] == 0 and total == math.inf


def corridor_map(width_m: float) -> Map:
    """Two walls along x, ``width_m`` apart, from x = 0 to 10; walled bounds."""
    half = width_m / 2
    walls = (
        Obstacle("polyline", ((0.0, 2.5 + half + 0.05), (10.0, 2.5 + half + 0.05)), 0.1),
        Obstacle("polyline", ((0.0, 2.5 - half - 0.05), (10.0, 2.5 - half - 0.05)), 0.1),
    )
    return Map("corridor", Bounds(0.0, 0.0, 10.0, 5.0), walls, boundary_walls=False)


def test_inflation_lethal_inside_the_inscribed_radius_and_decaying_beyond() -> None:
    m = corridor_map(2.0)
    frame = frame_of_map(m, 0.1)
    cm = Costmap(frame, 0.2525, PARAMS, static_layer(m, frame))
    cost = cm.build()
    col = frame.cell_of(5.0, 2.5)[1]
    profile = [cost[frame.cell_of(5.0, y)[0], col] for y in np.arange(1.55, 2.55, 0.1)]
    # Wall surface at y = 1.5: cells nearer than the lethal radius (0.2825 m) are lethal.
    for y, c in zip(np.arange(1.55, 2.55, 0.1), profile, strict=True):
        if y - 1.5 < cm.lethal_radius_m - 0.06:
            assert c == math.inf, (y, c)
    finite = [c for c in profile if math.isfinite(c)]
    assert finite == sorted(finite, reverse=True), "cost falls away from the wall"
    # The middle, ~0.95 m from both walls: 1 + 4 exp(-6 (0.95 - 0.2825)) = 1.07.
    assert finite[-1] == pytest.approx(1.0 + 4.0 * math.exp(-6.0 * (0.95 - 0.2825)), abs=0.02)
    assert finite[0] > 3.0, "just outside the lethal zone it is dear"


@pytest.mark.parametrize("door_m", [0.8, 0.9, 1.0])
def test_a_real_door_stays_passable_for_the_p3at(door_m: float) -> None:
    """A wall across the room with one door: the plan goes through its middle."""
    half = door_m / 2
    wall = (
        Obstacle("polyline", ((3.0, 0.0), (3.0, 2.5 - half)), 0.1),
        Obstacle("polyline", ((3.0, 2.5 + half), (3.0, 5.0)), 0.1),
    )
    m = Map("door", Bounds(0.0, 0.0, 6.0, 5.0), wall, boundary_walls=True)
    frame = frame_of_map(m, 0.1)
    cm = Costmap(frame, 0.2525, PARAMS, static_layer(m, frame))
    res = plan_path(cm.build(), frame, (1.0, 1.0), (5.0, 4.0))
    assert res.path is not None, res.reason
    pts = np.asarray(res.path.points_m)
    # Where the path crosses the wall it is within a cell of the door's middle.
    k = int(np.argmin(np.abs(pts[:, 0] - 3.0)))
    crossing = np.interp(3.0, pts[:, 0], pts[:, 1]) if pts[k, 0] != 3.0 else pts[k, 1]
    assert abs(crossing - 2.5) <= 0.1


def test_a_door_narrower_than_the_robot_is_no_path_with_a_reason() -> None:
    wall = (
        Obstacle("polyline", ((3.0, 0.0), (3.0, 2.3)), 0.1),
        Obstacle("polyline", ((3.0, 2.7), (3.0, 5.0)), 0.1),
    )
    m = Map("slot", Bounds(0.0, 0.0, 6.0, 5.0), wall, boundary_walls=True)
    frame = frame_of_map(m, 0.1)
    cm = Costmap(frame, 0.2525, PARAMS, static_layer(m, frame))
    res = plan_path(cm.build(), frame, (1.0, 1.0), (5.0, 4.0))
    assert res.path is None
    assert "walled off" in res.reason


def test_sensed_obstacles_are_lethal_without_a_map_and_dear_with_one() -> None:
    frame = Frame((0.0, 0.0), (50, 50), 0.1)
    sensed = np.zeros(frame.shape, dtype=bool)
    sensed[25, 20:30] = True
    blind = Costmap(frame, 0.25, PARAMS, None, sensed_lethal=True).build(sensed)
    mapped = Costmap(frame, 0.25, PARAMS, np.zeros_like(sensed), sensed_lethal=False)
    dear = mapped.build(sensed)
    assert blind[25, 25] == math.inf
    assert dear[25, 25] == PARAMS.sensed_penalty


def test_sensed_cells_next_to_a_known_wall_are_the_wall_seen_again() -> None:
    frame = Frame((0.0, 0.0), (40, 40), 0.1)
    static = np.zeros(frame.shape, dtype=bool)
    static[:, 20] = True
    sensed = np.zeros_like(static)
    sensed[10, 22] = True  # 0.2 m from the wall: the map explains it
    sensed[30, 30] = True  # 1.0 m away: something the map lacks
    cm = Costmap(frame, 0.25, PARAMS, static, sensed_lethal=False)
    with_sensed = cm.build(sensed)
    without = cm.build(None)
    assert with_sensed[10, 23] == without[10, 23]
    assert with_sensed[30, 30] == PARAMS.sensed_penalty


def test_smoothing_shortens_the_path_and_keeps_it_off_lethal_cells() -> None:
    frame = Frame((0.0, 0.0), (60, 60), 0.1)
    cost = np.ones(frame.shape)
    cost[20:40, 20:40] = np.inf
    rough = plan_path(cost, frame, (0.5, 0.5), (5.5, 5.5), smooth=False)
    smooth = plan_path(cost, frame, (0.5, 0.5), (5.5, 5.5), smooth=True)
    assert rough.path is not None and smooth.path is not None
    assert smooth.path.length_m <= rough.path.length_m + 1e-9
    assert len(smooth.path.points_m) < len(rough.path.points_m)
    for a, b in zip(smooth.path.points_m, smooth.path.points_m[1:], strict=False):
        for t in np.linspace(0, 1, 50):
            r, c = frame.cell_of(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
            assert math.isfinite(cost[r, c])


def test_a_start_inside_the_inflation_snaps_out_and_a_boxed_robot_is_told_why() -> None:
    frame = Frame((0.0, 0.0), (40, 40), 0.1)
    cost = np.ones(frame.shape)
    cost[0:40, 0:3] = np.inf
    res = plan_path(cost, frame, (0.15, 2.0), (3.5, 2.0), snap_m=0.6)
    assert res.path is not None and res.path.points_m[0] == (0.15, 2.0)
    boxed = np.full(frame.shape, np.inf)
    res = plan_path(boxed, frame, (2.0, 2.0), (3.5, 2.0), snap_m=0.3)
    assert res.path is None and "boxed in" in res.reason


def test_a_windowed_costmap_update_equals_a_full_build() -> None:
    """Nav2's bounds: recomputing only what a change can reach gives the full build."""
    rng = np.random.default_rng(3)
    frame = Frame((0.0, 0.0), (120, 100), 0.1)
    static = np.zeros(frame.shape, dtype=bool)
    static[60, :] = True
    static[60, 40:50] = False
    sensed = rng.random(frame.shape) < 0.01
    cm = Costmap(frame, 0.25, PARAMS, static, sensed_lethal=False)
    cm.build(sensed, True)
    changed = sensed.copy()
    changed[20:35, 30:45] = rng.random((15, 15)) < 0.2
    windowed = cm.build(changed, (20, 35, 30, 45)).copy()
    full = Costmap(frame, 0.25, PARAMS, static, sensed_lethal=False).build(changed, True)
    assert np.array_equal(windowed, full)
    # Nothing changed: the cost stays as it was.
    assert np.array_equal(cm.build(changed, None), full)


def test_weighted_search_bounds_the_cost_and_weight_one_is_optimal() -> None:
    rng = np.random.default_rng(5)
    cost = 1.0 + 2.0 * rng.random((40, 40))
    cost[rng.random((40, 40)) < 0.2] = np.inf
    cost[0, 0] = cost[39, 39] = 1.0
    best = cheapest_costs(cost, (0, 0))[39, 39]
    _, exact = astar_cost(cost, 0, 0, 39, 39, 10**6, 1.0)
    _, weighted = astar_cost(cost, 0, 0, 39, 39, 10**6, 1.5)
    assert exact == pytest.approx(best)
    assert best - 1e-9 <= weighted <= 1.5 * best


def test_the_histogram_layer_clears_a_disc_and_answers_for_a_neighbourhood() -> None:
    from core.plan.layers import HistogramLayer
    from core.robots import load_robot

    layer = HistogramLayer(load_robot("p3at"))
    frame = Frame((-5.0, -5.0), (100, 100), 0.1)
    layer.reset_frame(frame)
    layer.grid.reset(0.0, 0.0)
    r, c = layer.grid.cell_of(1.0, 0.0)
    layer.grid.cells[r, c] = 4.0
    assert layer.occupied_within(1.2, 0.0, 0.3)
    assert not layer.occupied_within(2.0, 0.0, 0.3)
    occ = layer.occupied()
    fr, fc = frame.cell_of(1.05, 0.05)
    assert occ[fr, fc] and occ.sum() == 1
    layer.clear_disc(0.9, 0.0, 0.3)
    assert not layer.occupied_within(1.2, 0.0, 0.3)


def _laser_only_observation(echo_m: float) -> Observation:
    from core.types import Pose2D

    # A one-beam scan straight ahead: no neighbouring beam clears the echo's cell, so each
    # feed of the scan into a layer shows as one more increment there.
    angles = np.zeros(1)
    ranges = np.array([echo_m])
    return Observation(
        0.0,
        Pose2D(0.0, 0.0, 0.0),
        np.full(16, 5.0),
        np.zeros(16, dtype=bool),
        None,
        laser_ranges_m=ranges,
        laser_angles_rad=angles,
        laser_origin_m=(0.16, 0.0),
        laser_max_range_m=8.0,
    )


def test_each_layer_takes_the_laser_once_through_its_own_update() -> None:
    from core.plan.factory import make_layer
    from core.plan.layers import HistogramLayer
    from core.plan.sonar_layer import SonarOccupancyLayer
    from core.robots import load_robot

    p3at = load_robot("p3at")
    frame = Frame((-5.0, -5.0), (100, 100), 0.1)
    obs = _laser_only_observation(2.0)
    echo_xy = (0.16 + 2.0, 0.0)
    histogram = make_layer(p3at, "histogram")
    assert isinstance(histogram, HistogramLayer)
    histogram.reset_frame(frame)
    histogram.update(obs)
    r, c = histogram.grid.cell_of(*echo_xy)
    assert histogram.grid.cells[r, c] == 1.0  # one increment per update, not two
    cone = make_layer(p3at, "cone")
    assert isinstance(cone, SonarOccupancyLayer)
    cone.reset_frame(frame)
    cone.update(obs)
    fr, fc = frame.cell_of(*echo_xy)
    assert cone.log_odds[fr - 1 : fr + 2, fc - 1 : fc + 2].max() > 0.0
    near = frame.cell_of(1.0, 0.0)
    assert cone.log_odds[near] < 0.0  # seen free on the way to the echo


def test_the_planned_navigator_feeds_the_laser_into_its_layer_once_per_step() -> None:
    from dataclasses import replace

    from core.nav.registry import make_navigator
    from core.plan.factory import make_planned
    from core.plan.layers import HistogramLayer
    from core.robots import load_robot

    p3at = load_robot("p3at")
    nav = make_planned(make_navigator("bbfh", p3at), p3at, "grid", beam_model="histogram")
    nav.reset(None)
    nav.step(replace(_laser_only_observation(2.0), goal_xy_m=(4.0, 0.0)))
    layer = nav.layer
    assert isinstance(layer, HistogramLayer)
    r, c = layer.grid.cell_of(0.16 + 2.0, 0.0)
    assert layer.grid.cells[r, c] == 1.0
