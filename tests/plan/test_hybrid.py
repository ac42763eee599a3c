"""Hybrid A*: drivable (curvature-bounded), collision-free paths on small hand-made costmaps.

The scenario builders (``empty_scene``, ``door_scene``, ``u_trap_scene``) are also what the
timing one-liner in the report uses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from core.plan.hybrid import HybridParams, HybridPath, plan_hybrid
from core.robots import load_robot

CELL_M = 0.1
INSCRIBED_M = 0.25
CAR = load_robot("car")
RADIUS_M = CAR.wheelbase_m / math.tan(CAR.max_steering_rad)  # ~0.464 m

Scene = tuple[
    np.ndarray, tuple[float, float], float, tuple[float, float, float], tuple[float, float]
]


def costmap(occupied: np.ndarray, cell_m: float = CELL_M) -> np.ndarray:
    """Lethal within the inscribed radius of an occupied cell, then 1 + 4 exp(-5 d)."""
    d_m = ndimage.distance_transform_edt(~occupied) * cell_m - INSCRIBED_M
    return np.where(d_m <= 0.0, math.inf, 1.0 + 4.0 * np.exp(-5.0 * np.maximum(d_m, 0.0)))


def blank(width_m: float, height_m: float, cell_m: float = CELL_M) -> np.ndarray:
    """An occupancy grid walled at its border."""
    occ = np.zeros((round(height_m / cell_m), round(width_m / cell_m)), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


def fill(occ: np.ndarray, x0: float, x1: float, y0: float, y1: float, cell_m: float = CELL_M):
    occ[round(y0 / cell_m) : round(y1 / cell_m), round(x0 / cell_m) : round(x1 / cell_m)] = True


def empty_scene(size_m: float = 20.0) -> Scene:
    return costmap(blank(size_m, size_m)), (0.0, 0.0), CELL_M, (1.0, 1.0, 0.0), (19.0, 19.0)


def door_scene(size_m: float = 20.0, door_m: float = 1.2) -> Scene:
    """A wall across x = size/2, one door in its middle; start and goal below the door.

    The car starts heading north, parallel to the wall: it must turn right through the door
    and back down on the other side.
    """
    occ = blank(size_m, size_m)
    mid = 0.5 * size_m
    fill(occ, mid - 0.1, mid + 0.1, 0.0, mid - 0.5 * door_m)
    fill(occ, mid - 0.1, mid + 0.1, mid + 0.5 * door_m, size_m)
    start = (0.25 * size_m, 0.15 * size_m, 0.5 * math.pi)
    return costmap(occ), (0.0, 0.0), CELL_M, start, (0.75 * size_m, 0.15 * size_m)


def u_trap_scene(size_m: float = 20.0) -> Scene:
    """A U open toward the start; the car faces into it, the goal is behind its base."""
    occ = blank(size_m, size_m)
    fill(occ, 6.0, 12.2, 6.0, 6.2)
    fill(occ, 6.0, 12.2, 13.8, 14.0)
    fill(occ, 12.0, 12.2, 6.0, 14.0)
    return costmap(occ), (0.0, 0.0), CELL_M, (8.0, 10.0, 0.0), (17.0, 10.0)


def plan(scene: Scene, params: HybridParams | None = None) -> HybridPath | None:
    cost, origin, cell_m, start, goal = scene
    return plan_hybrid(cost, origin, cell_m, start, goal, RADIUS_M, params)


def cell_cost(cost: np.ndarray, x: float, y: float, cell_m: float = CELL_M) -> float:
    row, col = math.floor(y / cell_m), math.floor(x / cell_m)
    if not (0 <= row < cost.shape[0] and 0 <= col < cost.shape[1]):
        return math.inf
    return float(cost[row, col])


def assert_drivable(path: HybridPath, scene: Scene) -> None:
    """Starts at the start, ends within tolerance, every pose free, curvature <= 1 / R."""
    cost, _, _, start, goal = scene
    assert path.poses[0] == pytest.approx(start)
    assert math.dist(path.poses[-1][:2], goal) <= HybridParams().goal_tolerance_m + 1e-9
    assert len(path.directions) == len(path.poses)
    assert set(path.directions) <= {1, -1}
    for x, y, _ in path.poses:
        assert math.isfinite(cell_cost(cost, x, y)), (x, y)
    chord_m = 0.0
    for (x0, y0, t0), (x1, y1, t1) in zip(path.poses, path.poses[1:], strict=False):
        step_m = math.hypot(x1 - x0, y1 - y0)
        assert 0.0 < step_m <= HybridParams().sample_m + 1e-9
        turn = abs(math.remainder(t1 - t0, 2.0 * math.pi))
        # Chord <= arc, so allow the chord/arc ratio of a 0.1 m arc at R (well under 1 %).
        assert turn / step_m <= 1.01 / RADIUS_M, (x0, y0, turn, step_m)
        chord_m += step_m
    assert chord_m <= path.length_m + 1e-9
    assert chord_m >= 0.99 * path.length_m


@pytest.fixture(scope="module")
def open_room() -> Scene:
    return costmap(blank(10.0, 6.0)), (0.0, 0.0), CELL_M, (1.5, 3.0, 0.0), (8.5, 3.0)


@pytest.mark.parametrize("shot_every", [5, 0])
def test_straight_shot_is_straight_and_about_euclidean(open_room: Scene, shot_every: int) -> None:
    path = plan(open_room, HybridParams(shot_every=shot_every))
    assert path is not None
    assert_drivable(path, open_room)
    euclid_m = math.dist(open_room[3][:2], open_room[4])
    assert euclid_m - 0.3 - 1e-9 <= path.length_m <= euclid_m + 0.05
    assert all(abs(y - 3.0) < 1e-9 and abs(t) < 1e-9 for _, y, t in path.poses)
    assert set(path.directions) == {1}


@pytest.mark.parametrize("shot_every", [5, 0])
def test_goal_behind_needs_a_turn_within_the_turning_radius(shot_every: int) -> None:
    scene: Scene = costmap(blank(6.0, 6.0)), (0.0, 0.0), CELL_M, (3.5, 3.0, 0.0), (2.0, 3.0)
    params = HybridParams(allow_reverse=False, shot_every=shot_every)
    path = plan(scene, params)
    assert path is not None
    assert_drivable(path, scene)
    assert set(path.directions) == {1}
    headings = np.unwrap([t for _, _, t in path.poses])
    assert abs(headings[-1] - headings[0]) > 0.5 * math.pi  # it really turned round
    assert path.length_m >= math.pi * RADIUS_M  # at least a half circle


def test_a_dead_end_too_narrow_to_u_turn_needs_reverse() -> None:
    """A 1 m wide dead end leaves a 0.5 m band for the reference point, under 2 R = 0.93 m.

    Forward only, the car cannot leave; with reverse it backs out or makes a many-point turn
    (the point-robot model lets it: only the inscribed radius is inflated).
    """
    occ = blank(8.0, 6.0)
    fill(occ, 3.0, 8.0, 2.0, 2.5)
    fill(occ, 3.0, 8.0, 3.5, 4.0)
    scene: Scene = costmap(occ), (0.0, 0.0), CELL_M, (6.0, 3.0, 0.0), (1.0, 1.0)
    path = plan(scene)
    assert path is not None
    assert_drivable(path, scene)
    assert -1 in path.directions
    assert plan(scene, HybridParams(allow_reverse=False)) is None


def test_reached_through_a_1_2_m_door_and_avoids_the_wall() -> None:
    scene = door_scene(8.0)
    path = plan(scene)
    assert path is not None
    assert_drivable(path, scene)
    door = [y for x, y, _ in path.poses if 3.9 <= x <= 4.1]
    assert door and all(3.4 < y < 4.6 for y in door)


def test_a_door_too_narrow_for_the_robot_gives_none() -> None:
    assert plan(door_scene(8.0, door_m=0.45)) is None


@pytest.mark.parametrize("obstacle_heuristic", [True, False])
def test_walled_off_goal_gives_none_within_the_expansion_limit(obstacle_heuristic: bool) -> None:
    occ = blank(6.0, 6.0)
    fill(occ, 3.5, 5.0, 3.5, 3.7)
    fill(occ, 3.5, 5.0, 5.0, 5.2)
    fill(occ, 3.5, 3.7, 3.5, 5.2)
    fill(occ, 4.8, 5.0, 3.5, 5.2)
    scene: Scene = costmap(occ), (0.0, 0.0), CELL_M, (1.0, 1.0, 0.0), (4.25, 4.35)
    params = HybridParams(obstacle_heuristic=obstacle_heuristic, max_expansions=3000)
    assert plan(scene, params) is None


def test_expansion_limit_gives_none_rather_than_hanging() -> None:
    scene = door_scene(8.0)
    assert plan(scene, HybridParams(max_expansions=3, shot_every=0)) is None


def test_u_trap_is_escaped() -> None:
    scene = u_trap_scene()
    path = plan(scene)
    assert path is not None
    assert_drivable(path, scene)


def test_check_offset_keeps_the_body_centre_off_lethal_cells() -> None:
    scene = door_scene(8.0)
    path = plan(scene, HybridParams(check_offset_m=CAR.body_offset_m))
    assert path is not None
    assert_drivable(path, scene)
    for x, y, t in path.poses:
        bx, by = x + CAR.body_offset_m * math.cos(t), y + CAR.body_offset_m * math.sin(t)
        assert math.isfinite(cell_cost(scene[0], bx, by))


def test_unreachable_inputs_give_none() -> None:
    cost, origin, cell_m, start, _ = door_scene(8.0)
    assert plan_hybrid(cost, origin, cell_m, start, (50.0, 50.0), RADIUS_M) is None
    assert plan_hybrid(cost, origin, cell_m, (4.0, 1.0, 0.0), (6.0, 6.0), RADIUS_M) is None
    assert plan_hybrid(cost, origin, cell_m, (-3.0, 1.0, 0.0), (6.0, 6.0), RADIUS_M) is None


def test_start_within_tolerance_is_a_one_pose_path() -> None:
    cost = costmap(blank(4.0, 4.0))
    path = plan_hybrid(cost, (0.0, 0.0), CELL_M, (2.0, 2.0, 1.0), (2.1, 2.0), RADIUS_M)
    assert path is not None
    assert path.poses == ((2.0, 2.0, 1.0),) and path.length_m == 0.0


def test_results_are_deterministic() -> None:
    for scene in (door_scene(8.0), u_trap_scene()):
        first, second = plan(scene), plan(scene)
        assert first is not None and first == second


def test_origin_offset_shifts_the_path() -> None:
    cost, _, cell_m, (sx, sy, st), (gx, gy) = door_scene(8.0)
    base = plan_hybrid(cost, (0.0, 0.0), cell_m, (sx, sy, st), (gx, gy), RADIUS_M)
    moved = plan_hybrid(cost, (-3.0, 5.0), cell_m, (sx - 3, sy + 5, st), (gx - 3, gy + 5), RADIUS_M)
    assert base is not None and moved is not None
    assert moved.length_m == pytest.approx(base.length_m, rel=0.05)


def test_bad_inputs_raise() -> None:
    with pytest.raises(ValueError):
        HybridParams(heading_bins=0)
    with pytest.raises(ValueError):
        plan_hybrid(np.zeros((5, 5)), (0.0, 0.0), 0.1, (0.2, 0.2, 0.0), (0.3, 0.3), RADIUS_M)


def test_the_heuristics_distance_field_equals_scipys_dijkstra() -> None:
    """The compiled multi-source search gives exactly the distances of scipy's Dijkstra on
    the same 8-connected graph (no corner cutting, move cost = length x mean cell cost)."""
    from scipy import sparse
    from scipy.sparse import csgraph

    from core.plan._search_kernel import DIJKSTRA_COMPILED, dijkstra_cost

    rng = np.random.default_rng(3)
    for _ in range(10):
        rows, cols = (int(v) for v in rng.integers(5, 60, 2))
        cost = 1.0 + 4.0 * rng.random((rows, cols))
        cost[rng.random((rows, cols)) < 0.25] = np.inf
        finite = np.isfinite(cost)
        ids = np.arange(rows * cols).reshape(rows, cols)
        heads, tails, weights = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            for r in range(rows - dr):
                for c in range(max(0, -dc), cols - max(0, dc)):
                    r2, c2 = r + dr, c + dc
                    if not (finite[r, c] and finite[r2, c2]):
                        continue
                    if dr and dc and not (finite[r2, c] and finite[r, c2]):
                        continue
                    heads.append(ids[r, c])
                    tails.append(ids[r2, c2])
                    weights.append(0.5 * 0.05 * math.hypot(dr, dc) * (cost[r, c] + cost[r2, c2]))
        graph = sparse.csr_matrix((weights, (heads, tails)), shape=(rows * cols, rows * cols))
        sources = np.flatnonzero(finite)[: int(rng.integers(1, 4))].astype(np.int64)
        want = csgraph.dijkstra(graph, directed=False, indices=sources, min_only=True)
        for search in (DIJKSTRA_COMPILED, dijkstra_cost):
            assert search is not None
            got = search(cost, sources, 0.05).ravel()
            assert np.array_equal(np.isfinite(got), np.isfinite(want))
            assert np.allclose(got[np.isfinite(got)], want[np.isfinite(want)], rtol=1e-12)
