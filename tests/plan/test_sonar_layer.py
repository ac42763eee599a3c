"""The planning layer's sonar beam model (core/plan/sonar_layer.py) on the real simulator.

Scenes: walls are axis-aligned rectangles drawn against the layer's 0.1 m cells so that "the
cells on the wall" and "the cells in the doorway" are unambiguous (the door's wall fills
two rows of cells exactly). The P3-AT is placed pose by pose with ``Simulator.reset`` and
every pose gives one full sonar sweep (``sense``); no mocks.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.maps.model import Bounds, Map, rectangle
from core.nav.astar import OccupancyGrid, astar
from core.nav.grid import CertaintyGrid, GridParams
from core.nav.sonar_grid import SonarGridUpdater, SonarRing
from core.plan.sonar_layer import (
    PARAMS_FILE,
    SonarLayerParams,
    SonarOccupancyLayer,
    load_sonar_layer_params,
)
from core.robots import load_robot
from core.sim import Simulator
from core.sim.config import SimConfig
from core.sim.noise import SonarNoise
from core.types import Observation, Pose2D

P3AT = load_robot("p3at")
HALF_DOOR_M = 0.45  # a 0.9 m door
WALL_M = 0.2  # the door's wall: y in [0, 0.2], faces at y = 0 and y = 0.2


def observe(sim: Simulator, pose: Pose2D) -> Observation:
    sim.reset(pose)
    scan = sim.sense()
    return Observation(sim.time_s, sim.pose, scan.ranges_m, scan.fresh, None)


def centres(layer: SonarOccupancyLayer) -> tuple[np.ndarray, np.ndarray]:
    """World x and y of every cell centre, as two rows x cols arrays."""
    rows, cols = layer.shape
    x0, y0 = layer.origin_xy_m
    w = layer.cell_m
    return np.meshgrid(x0 + (np.arange(cols) + 0.5) * w, y0 + (np.arange(rows) + 0.5) * w)


# -- the door -------------------------------------------------------------------------------


def door_run(poses: list[Pose2D]) -> tuple[SonarOccupancyLayer, CertaintyGrid]:
    """The cone layer and the thesis's axis-only grid fed the same sweeps at ``poses``.

    A wall along y = 0 with a 0.9 m door between x = -0.45 and 0.45, a room 3 m deep
    behind it.
    """
    wall = (
        rectangle(-5.0, 0.0, -HALF_DOOR_M, WALL_M),
        rectangle(HALF_DOOR_M, 0.0, 5.0, WALL_M),
    )
    sim = Simulator(Map("door", Bounds(-5.0, -4.0, 5.0, 3.0), wall), P3AT, poses[0])
    layer = SonarOccupancyLayer(P3AT)
    layer.reset((-5.05, -4.0), (71, 101))
    grid = CertaintyGrid(GridParams())  # the thesis's grid: eq 3.11, no clearing
    updater = SonarGridUpdater(SonarRing(P3AT), grid)
    for pose in poses:
        obs = observe(sim, pose)
        layer.update(obs)
        updater.update(obs)
    return layer, grid


def gap_mask(layer: SonarOccupancyLayer) -> np.ndarray:
    """Cells whose centre lies in the doorway, more than one cell (0.1 m) from each frame."""
    x, y = centres(layer)
    return (y > 0.0) & (y < WALL_M) & (np.abs(x) < HALF_DOOR_M - layer.cell_m)


def wall_column_seen(layer: SonarOccupancyLayer, x_m: float) -> bool:
    """Whether the wall's face at ``x_m`` is occupied: a cell within a cell of y = 0."""
    row_in_front, col = layer.cell_of(x_m, -0.05)
    row_behind, _ = layer.cell_of(x_m, 0.05)
    return bool(layer.occupied()[row_in_front : row_behind + 1, col].any())


def toward_door(angle_deg: float, d0_m: float = 3.0, d1_m: float = 1.0) -> list[Pose2D]:
    """Poses every 0.1 m on the line ``angle_deg`` off the door's axis, facing the door."""
    a = math.radians(angle_deg)
    return [
        Pose2D(-d * math.sin(a), -d * math.cos(a), 0.5 * math.pi - a)
        for d in np.arange(d0_m, d1_m - 1e-9, -0.1)
    ]


def path_exists(
    layer: SonarOccupancyLayer, start: tuple[float, float], goal: tuple[float, float]
) -> bool:
    """A* on the layer's occupied cells grown by half the P3-AT's width (0.2525 m)."""
    occ = OccupancyGrid(layer.occupied(), layer.origin_xy_m, layer.cell_m)
    grown = occ.inflated(P3AT.half_width_m)
    return astar(grown, grown.cell_of(*start), grown.cell_of(*goal)) is not None


def test_door_approached_at_30_deg_stays_open_between_occupied_frames():
    """21 sweeps from 3 m to 1 m along a line 30 deg off the door's axis: the doorway is free,
    the wall at both frames is occupied, and a planner finds the way through."""
    layer, _ = door_run(toward_door(30.0))
    occupied = layer.occupied()
    gap = gap_mask(layer)
    assert gap.sum() == 14  # 7 columns (x = -0.3 .. 0.3) x 2 rows (y = 0.05, 0.15)
    assert not occupied[gap].any()
    assert (layer.log_odds[gap] < 0.0).sum() >= 10  # most of it seen free, not just unknown
    for x_m in (-0.5, -0.6, 0.5, 0.6):  # the wall cells at and next to each frame
        assert wall_column_seen(layer, x_m), x_m
    near_side = [wall_column_seen(layer, -0.45 - 0.1 * k + 0.05) for k in range(1, 11)]
    assert sum(near_side) >= 8  # the wall the robot faces is seen for 1 m beside the door
    assert path_exists(layer, (-0.5, -0.87), (0.0, 1.5))


@pytest.mark.parametrize("offset_m", [0.8, 1.8])
def test_passing_a_door_closes_it_in_the_axis_only_grid_not_in_the_cone_layer(offset_m):
    """The contrast with the thesis's grid (core/nav/grid.py through SonarGridUpdater).

    In the 30 deg approach above the axis-only grid happens to leave the doorway alone (its
    axis echoes land in front of or beyond the wall), so the contrast uses another common
    view: the robot drives past the door parallel to the wall, ``offset_m`` from it. The
    side sonar's cone catches a frame while its axis points into the doorway, and the grid
    puts that echo on the axis, in the gap; the cone layer spreads it over the arc, and the
    sweeps whose cones see through the gap (or hold the gap inside) clear it.
    """
    poses = [Pose2D(x, -offset_m, 0.0) for x in np.arange(-3.0, 3.0 + 1e-9, 0.1)]
    layer, grid = door_run(poses)
    gap = gap_mask(layer)
    x, y = centres(layer)
    grid_counts = [grid.cells[grid.cell_of(px, py)] for px, py in zip(x[gap], y[gap], strict=True)]
    assert max(grid_counts) >= 1.0  # the fallback planner's occupied_min: the door is shut
    assert not layer.occupied()[gap].any()
    for x_m in (-0.5, -0.6, 0.5, 0.6):
        assert wall_column_seen(layer, x_m), x_m


# -- the corridor ---------------------------------------------------------------------------


def test_corridor_walls_are_occupied_and_its_middle_free():
    """A 2 m corridor (faces at y = -1 and 1) driven along its centre line."""
    walls = (rectangle(-6.0, 1.0, 6.0, 1.1), rectangle(-6.0, -1.1, 6.0, -1.0))
    sim = Simulator(Map("corridor", Bounds(-6.0, -3.0, 6.0, 3.0), walls), P3AT, Pose2D(0, 0))
    layer = SonarOccupancyLayer(P3AT)
    layer.reset((-6.05, -3.05), (61, 121))  # centres on whole decimetres: faces mid-cell
    for x in np.arange(-3.0, 3.0 + 1e-9, 0.1):
        layer.update(observe(sim, Pose2D(x, 0.0, 0.0)))
    occupied = layer.occupied()
    cx, cy = centres(layer)
    for face_y in (-1.0, 1.0):
        for x in np.arange(-2.0, 2.0 + 1e-9, 0.1):
            near = (np.abs(cx - x) < 0.05) & (np.abs(cy - face_y) <= 0.15)  # within 1.5 cells
            assert occupied[near].any(), (x, face_y)
    inside = (np.abs(cx) <= 2.5) & (np.abs(cy) <= 0.75)  # more than 2 cells from the faces
    assert not occupied[inside].any()
    middle = (np.abs(cx) <= 2.5) & (np.abs(cy) <= 0.5)
    assert (layer.log_odds[middle] < 0.0).all()


# -- specular readings ----------------------------------------------------------------------


def specular_run(params: SonarLayerParams) -> tuple[int, int, int]:
    """A smooth wall (face y = 1) seen from the front, then passed along at 1 m in both
    directions with the simulator's specular misses on (no echo beyond 60 deg incidence).

    Returns (wall cells occupied after the frontal view, how many of them were lost,
    readings at the sonar's maximum range during the pass).
    """
    noise = SonarNoise(specular_max_incidence_rad=math.radians(60.0))
    wall = (rectangle(-6.0, 1.0, 6.0, 1.15),)
    world = Map("smooth wall", Bounds(-6.0, -3.0, 6.0, 3.0), wall)
    sim = Simulator(world, P3AT, Pose2D(0, 0), SimConfig(noise=noise))
    layer = SonarOccupancyLayer(P3AT, params)
    layer.reset((-6.0, -3.0), (60, 120))
    for x in np.arange(-1.0, 1.0 + 1e-9, 0.1):
        layer.update(observe(sim, Pose2D(x, -0.2, 0.5 * math.pi)))  # facing the wall
    cx, cy = centres(layer)
    wall_cells = (np.abs(cy - 1.0) < 0.1) & (np.abs(cx) <= 1.0)
    seen = wall_cells & layer.occupied()
    long_readings = 0
    for heading in (0.0, math.pi):
        for x in np.arange(-2.0, 2.0 + 1e-9, 0.1):
            obs = observe(sim, Pose2D(x, 0.0, heading))
            long_readings += int((obs.sonar_ranges_m >= P3AT.sonar_max_range_m).sum())
            layer.update(obs)
    return int(seen.sum()), int((seen & ~layer.occupied()).sum()), long_readings


def test_long_readings_at_steep_incidence_do_not_wipe_out_a_seen_wall():
    seen, lost, long_readings = specular_run(SonarLayerParams())
    assert seen >= 15  # the wall was seen from the front
    assert long_readings >= 100  # the pass was full of specular misses
    assert lost == 0
    # The same readings taken at face value (every reading trusted: full cone, full weight,
    # clearing to 5 m, no incidence test) wipe most of the wall out: the handling matters.
    naive = SonarLayerParams(
        suspect_hit_weight=1.0,
        suspect_free_weight=1.0,
        suspect_cone_fraction=1.0,
        far_clear_range_m=5.0,
        specular_incidence_rad=0.5 * math.pi,
    )
    _, naive_lost, _ = specular_run(naive)
    assert naive_lost > seen // 2


# -- the API --------------------------------------------------------------------------------


def test_parameters_load_from_json_and_errors_name_the_field(tmp_path: Path):
    assert load_sonar_layer_params() == SonarLayerParams()
    data = json.loads(PARAMS_FILE.read_text(encoding="utf-8"))
    assert "comment" in data
    bad = dict(data, l_free=0.2)
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="l_free"):
        load_sonar_layer_params(tmp_path / "bad.json")
    (tmp_path / "typo.json").write_text(json.dumps(dict(data, l_fre=-0.2)))
    with pytest.raises(ValueError, match="l_fre"):
        load_sonar_layer_params(tmp_path / "typo.json")
    (tmp_path / "text.json").write_text(json.dumps(dict(data, trust_range_m="far")))
    with pytest.raises(ValueError, match="trust_range_m"):
        load_sonar_layer_params(tmp_path / "text.json")


def test_wrong_range_count_is_a_value_error():
    layer = SonarOccupancyLayer(P3AT)
    layer.reset((-1.0, -1.0), (20, 20))
    obs = Observation(0.0, Pose2D(0, 0), np.full(8, 1.0), np.ones(8, bool), None)
    with pytest.raises(ValueError, match=r"8 sonar ranges.*16 sonars"):
        layer.update(obs)


def test_a_laser_beam_marks_its_line_and_its_echo_cell():
    """A 0.25 deg beam along a diagonal, 4 m: the cells it crosses are free up to the echo."""
    layer = SonarOccupancyLayer(P3AT)
    layer.reset((-1.0, -1.0), (60, 60))
    heading = math.radians(37.0)
    one = np.ones(1)
    beam = (0.02 * one, 0.03 * one, heading * one, 4.0 * one)
    layer.add_beams(*beam, math.radians(0.25), 8.0, trusted_to_m=8.0)
    end = layer.cell_of(0.02 + 4.0 * math.cos(heading), 0.03 + 4.0 * math.sin(heading))
    assert layer.log_odds[end] > 0.0
    for t in np.arange(0.05, 3.85, 0.05):
        cell = layer.cell_of(0.02 + t * math.cos(heading), 0.03 + t * math.sin(heading))
        assert layer.log_odds[cell] < 0.0, t


def test_clear_disc_and_changed_bounds():
    layer = SonarOccupancyLayer(P3AT)
    layer.reset((-3.0, -3.0), (60, 60))
    assert layer.changed_bounds() == (0, 60, 0, 60)  # a new frame: everything changed
    assert layer.changed_bounds() is None
    layer.log_odds[:] = 2.0
    layer.clear_disc(0.0, 0.0, 0.5)
    r0, r1, c0, c1 = layer.changed_bounds() or (0, 0, 0, 0)
    x, y = centres(layer)
    disc = np.hypot(x, y) <= 0.5
    assert (layer.log_odds[disc] == 0.0).all() and (layer.log_odds[~disc] == 2.0).all()
    assert disc[r0:r1, c0:c1].sum() == disc.sum()
    layer.clear_disc(50.0, 50.0, 1.0)  # outside the frame: nothing, no error
    assert layer.changed_bounds() is None
    assert layer.occupied_within(1.0, 0.0, 0.45) and not layer.occupied_within(0.0, 0.0, 0.45)


# -- properties -----------------------------------------------------------------------------

finite_or_not = st.one_of(
    st.floats(-1.0, 6.0),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e9, -1e9]),
)
poses = st.builds(
    Pose2D,
    st.one_of(st.floats(-4.0, 4.0), st.sampled_from([math.nan, 1e12, -50.0])),
    st.one_of(st.floats(-4.0, 4.0), st.sampled_from([math.inf, -1e12])),
    st.one_of(st.floats(-10.0, 10.0), st.sampled_from([math.nan, 1e6])),
)
sweeps = st.lists(
    st.tuples(
        poses,
        st.lists(finite_or_not, min_size=16, max_size=16),
        st.lists(st.booleans(), min_size=16, max_size=16),
    ),
    min_size=1,
    max_size=4,
)


@settings(max_examples=60, deadline=None)
@given(sweeps)
def test_log_odds_stay_clamped_and_random_sweeps_never_raise(sweeps_):
    p = SonarLayerParams()
    layer = SonarOccupancyLayer(P3AT, p)
    layer.reset((-2.0, -2.0), (40, 40))
    for pose, ranges, fresh in sweeps_:
        before = layer.log_odds.copy()
        layer.update(Observation(0.0, pose, np.array(ranges), np.array(fresh), None))
        assert np.isfinite(layer.log_odds).all()
        assert (layer.log_odds >= p.l_min).all() and (layer.log_odds <= p.l_max).all()
        changed = layer.log_odds != before
        box = layer.changed_bounds()
        if changed.any():  # every change lies inside the reported box
            assert box is not None
            r0, r1, c0, c1 = box
            assert changed[r0:r1, c0:c1].sum() == changed.sum()


mostly_echoes = st.one_of(  # three in four draws a plain range, the rest anything
    st.floats(0.05, 6.0), st.floats(0.05, 6.0), st.floats(0.05, 6.0), finite_or_not
)
beams = st.lists(
    st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-7.0, 7.0), mostly_echoes),
    min_size=1,
    max_size=4,
)


@settings(max_examples=30, deadline=None)
@given(beams, st.floats(0.002, 0.6), st.sampled_from([5.0, 8.0]), st.integers(0, 2))
def test_compiled_kernel_and_python_fallback_agree(beams_, half_angle_rad, max_range_m, runs):
    compiled = SonarOccupancyLayer(P3AT)
    python = SonarOccupancyLayer(P3AT, compiled=False)
    for layer in (compiled, python):
        layer.reset((-2.05, -1.95), (40, 40))
        layer.log_odds[10:14, 5:30] = 1.5  # a wall already seen: the specular test runs
    x, y, heading, r = (np.array(v, dtype=np.float64) for v in zip(*beams_, strict=True))
    for _ in range(runs + 1):  # repeated sweeps: the arc shares depend on the odds so far
        for layer in (compiled, python):
            layer.add_beams(x, y, heading, r, half_angle_rad, max_range_m)
    np.testing.assert_allclose(compiled.log_odds, python.log_odds, rtol=0.0, atol=1e-12)
    assert compiled.changed_bounds() == python.changed_bounds()


def test_compiled_kernel_and_python_fallback_agree_on_simulated_sweeps():
    """The door approach's last sweeps (arcs, free cones, suspect readings, specular tests)."""
    compiled = SonarOccupancyLayer(P3AT)
    python = SonarOccupancyLayer(P3AT, compiled=False)
    wall = (rectangle(-5.0, 0.0, -HALF_DOOR_M, WALL_M), rectangle(HALF_DOOR_M, 0.0, 5.0, WALL_M))
    sim = Simulator(Map("door", Bounds(-5.0, -4.0, 5.0, 3.0), wall), P3AT, Pose2D(0, -3))
    for layer in (compiled, python):
        layer.reset((-5.05, -4.0), (71, 101))
    for pose in toward_door(30.0, d0_m=1.6):
        obs = observe(sim, pose)
        compiled.update(obs)
        python.update(obs)
    assert (compiled.log_odds != 0.0).sum() > 500
    np.testing.assert_allclose(compiled.log_odds, python.log_odds, rtol=0.0, atol=1e-12)
