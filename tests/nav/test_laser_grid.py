"""The laser's scans in the certainty grid (SonarGridUpdater), from the real simulator."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from core.loop import ControlLoop
from core.maps.model import Bounds, Map, rectangle
from core.nav.grid import CertaintyGrid, GridParams
from core.nav.sonar_grid import SonarGridUpdater, SonarRing
from core.nav.vff import VFFNavigator
from core.robots import RobotSpec, load_robot
from core.sim import SimConfig, Simulator
from core.sim.config import SensorSet
from core.types import Observation, Pose2D

WALL_X = 2.0  # the west face of a wall across the robot's path


@pytest.fixture(scope="module")
def p3at() -> RobotSpec:
    return load_robot("p3at")


def world(*, wall: bool = True, half_size_m: float = 20.0) -> Map:
    h = half_size_m
    obstacles = (rectangle(WALL_X, -1.0, WALL_X + 0.2, 1.0, id="wall"),) if wall else ()
    return Map("laser-grid", Bounds(-h, -h, h, h), obstacles, boundary_walls=True)


def observe(world_map: Map, robot: RobotSpec, sensors: SensorSet, seed: int = 0) -> Observation:
    sim = Simulator(world_map, robot, Pose2D(0.0, 0.0, 0.0), SimConfig(sensors=sensors, seed=seed))
    return ControlLoop(sim, VFFNavigator(robot), None).observe()


def updater(robot: RobotSpec, params: GridParams, compiled: bool = True) -> SonarGridUpdater:
    return SonarGridUpdater(SonarRing(robot), CertaintyGrid(params, compiled=compiled))


def test_laser_echoes_land_in_the_walls_cells(p3at: RobotSpec) -> None:
    # Laser alone: the sonar readings are stale and at max range, so every increment is
    # the laser's. The wall's face x = 2.0 lies mid-cell (the grid's origin is the robot's
    # cell centre - 200.5 cells), so 5 mm of noise keeps each echo in the face's column.
    obs = observe(world(), p3at, "laser")
    assert obs.laser_ranges_m is not None and obs.laser_angles_rad is not None
    assert not obs.sonar_fresh.any()
    up = updater(p3at, GridParams())
    hits = up.update(obs)
    echoes = obs.laser_ranges_m < obs.laser_max_range_m
    assert hits == int(echoes.sum()) > 0  # the wall is within the 3.3 m update range
    grid = up.grid
    rows, cols = np.nonzero(grid.cells)
    wall_row_lo, wall_col = grid.cell_of(WALL_X + 1e-6, -1.0)
    wall_row_hi, _ = grid.cell_of(WALL_X + 1e-6, 1.0)
    assert set(cols.tolist()) == {wall_col}
    assert rows.min() >= wall_row_lo and rows.max() <= wall_row_hi
    # At 1.84 m at most three 1-degree beams share a 0.1 m cell, under the limit of 4: no
    # increment is lost to saturation.
    assert grid.cells.sum() == hits
    # Only echoes increment: beams past the wall's ends see nothing within 8 m.
    assert (~echoes).sum() > 0


def test_beams_at_max_range_clear_but_never_increment(p3at: RobotSpec) -> None:
    params = GridParams(clear_decrement=1.0, clear_margin_m=0.2)
    obs = observe(world(wall=False), p3at, "laser")
    assert obs.laser_ranges_m is not None
    assert (obs.laser_ranges_m == obs.laser_max_range_m).all()
    up = updater(p3at, params)
    up.update(obs)  # anchors the grid on the pose
    grid = up.grid
    grid.cells[:] = 2.0
    assert up.update(obs) == 0
    # Straight ahead: cleared up to max_update_range - margin (3.1 m), not beyond.
    for x, cleared in ((1.0, True), (3.0, True), (3.25, False), (5.0, False)):
        row, col = grid.cell_of(0.16 + x, 0.0)
        assert bool(grid.cells[row, col] == 1.0) is cleared, x
    assert grid.cells.max() == 2.0  # nothing was incremented


def test_sonar_and_laser_feed_one_grid_and_the_paths_agree(p3at: RobotSpec) -> None:
    params = GridParams(clear_decrement=0.5)
    both = observe(world(), p3at, "sonar+laser", seed=3)
    sonar_only = replace(both, laser_ranges_m=None, laser_angles_rad=None)
    compiled, numpy_path, sonar = (updater(p3at, params, compiled=c) for c in (True, False, True))
    for _ in range(3):
        h_compiled = compiled.update(both)
        h_numpy = numpy_path.update(both)
        h_sonar = sonar.update(sonar_only)
    assert h_compiled == h_numpy > h_sonar > 0
    assert np.array_equal(compiled.grid.cells, numpy_path.grid.cells)
    # The laser adds to the sonar's grid: more cells known than from the sonar alone.
    assert np.count_nonzero(compiled.grid.cells) > np.count_nonzero(sonar.grid.cells)


def test_without_a_laser_the_sonar_update_is_unchanged(p3at: RobotSpec) -> None:
    # The sonar-only observation of a laser-carrying simulator and that of a sonar-only
    # simulator are the same readings, and they make the same grid.
    plain = observe(world(), p3at, "sonar", seed=1)
    assert plain.laser_ranges_m is None
    with_laser = replace(observe(world(), p3at, "sonar+laser", seed=1), laser_ranges_m=None)
    assert np.array_equal(plain.sonar_ranges_m, with_laser.sonar_ranges_m)
    a, b = updater(p3at, GridParams()), updater(p3at, GridParams())
    assert a.update(plain) == b.update(with_laser)
    assert np.array_equal(a.grid.cells, b.grid.cells)


def test_mismatched_laser_arrays_are_refused(p3at: RobotSpec) -> None:
    obs = observe(world(), p3at, "laser")
    assert obs.laser_angles_rad is not None
    bad = replace(obs, laser_angles_rad=obs.laser_angles_rad[:-1])
    with pytest.raises(ValueError, match="laser ranges"):
        updater(p3at, GridParams()).update(bad)
