"""Ring firing order: one disc per array every period, freshness per scan, stale holds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.robots import RobotSpec
from core.sim import SimConfig, Simulator
from core.sim.sonar import firing_groups
from core.types import Command, Pose2D
from tests.sim.conftest import open_map, wall_at_x


def _fresh(scan_fresh: np.ndarray) -> set[int]:
    return {int(i) for i in np.flatnonzero(scan_fresh)}


def test_firing_groups_front_and_rear_arrays(p3at: RobotSpec) -> None:
    assert firing_groups(p3at) == [list(range(8)), list(range(8, 16))]
    ring16 = dataclasses.replace(p3at, rear_sonars=())
    assert firing_groups(ring16) == [list(range(8)), list(range(8, 16))]
    ring8 = dataclasses.replace(p3at, sonars=p3at.sonars[:8], rear_sonars=())
    assert firing_groups(ring8) == [list(range(8))]


def test_each_array_fires_one_disc_every_40_ms_in_order(p3at: RobotSpec) -> None:
    config = SimConfig(firing_order=True)
    sim = Simulator(open_map(), p3at, Pose2D(0.0, 0.0, 0.0), config)
    assert sim.sense().fresh.all()  # the sweep taken at reset
    sim.step(Command.stop(), 0.1)  # fires at 0.04 and 0.08 s
    assert _fresh(sim.sense().fresh) == {0, 1, 8, 9}
    assert not sim.sense().fresh.any()  # nothing fired since the previous call
    sim.step(Command.stop(), 0.1)  # 0.12, 0.16, 0.20 s
    assert _fresh(sim.sense().fresh) == {2, 3, 4, 10, 11, 12}
    sim.step(Command.stop(), 0.2)  # 0.24 ... 0.40 s: five firings wrap around
    assert _fresh(sim.sense().fresh) == {5, 6, 7, 0, 1, 13, 14, 15, 8, 9}


def test_firing_follows_the_clock_not_the_substep(p3at: RobotSpec) -> None:
    config = SimConfig(physics_dt_s=0.05, firing_order=True)
    sim = Simulator(open_map(), p3at, Pose2D(0.0, 0.0, 0.0), config)
    sim.sense()
    sim.step(Command.stop(), 0.1)
    assert _fresh(sim.sense().fresh) == {0, 1, 8, 9}
    sim.step(Command.stop(), 0.3)  # 0.12 ... 0.40 s: 8 firings in total so far ... 10
    assert _fresh(sim.sense().fresh) == set(range(16))


def test_discs_that_did_not_fire_hold_their_old_reading(p3at: RobotSpec) -> None:
    config = SimConfig(firing_order=True)
    sim = Simulator(open_map(wall_at_x(3.0)), p3at, Pose2D(0.0, 0.0, 0.0), config)
    first = sim.sense()
    sim.step(Command(0.5, 0.0), 1.5)  # moves toward the wall
    sim.step(Command.stop(), 0.5)
    sim.sense()
    for _ in range(8):  # step until disc 3 has just fired
        sim.step(Command.stop(), 0.04)
        if _fresh(sim.sense().fresh) == {3, 11}:
            break
    sim.step(Command.stop(), 0.04)  # disc 4 fires next: scan has 4 fresh, 3 not
    scan = sim.sense()
    assert scan.fresh[4] and not scan.fresh[3]
    assert scan.ranges_m[4] < first.ranges_m[4] - 0.3  # measured at the new pose
    disabled = Simulator(open_map(), p3at, Pose2D(0.0, 0.0, 0.0), SimConfig())
    disabled.step(Command.stop(), 0.1)
    assert disabled.sense().fresh.all()


def test_snapshot_shows_the_latest_readings(p3at: RobotSpec) -> None:
    sim = Simulator(open_map(wall_at_x(2.0)), p3at, Pose2D(0.0, 0.0, 0.0))
    scan = sim.sense()
    snap = sim.snapshot()
    assert snap.sonar_ranges_m == pytest.approx(tuple(scan.ranges_m))
    assert len(snap.sonar_origins) == len(snap.sonar_headings_rad) == 16
    assert snap.sonar_origins[3] == pytest.approx((p3at.sonars[3].x_m, p3at.sonars[3].y_m))
    assert snap.sonar_headings_rad[3] == pytest.approx(p3at.sonars[3].heading_rad)


def test_a_disc_reads_from_where_the_robot_was_when_it_fired(p3at: RobotSpec) -> None:
    sim = Simulator(
        open_map(wall_at_x(3.0)), p3at, Pose2D(0.0, 0.0, 0.0), SimConfig(firing_order=True)
    )
    sim.sense()
    # Disc 3 is the 4th of the front array: it fires at 0.16 s, then every 0.32 s (1.12 s).
    sim.step(Command(0.5, 0.0), 1.12)
    fired_at_x = sim.pose.x_m
    sim.step(Command(0.5, 0.0), 0.02)  # moves on ~1 cm; nothing fires at 1.14 s
    assert sim.pose.x_m > fired_at_x + 0.009
    scan = sim.sense()
    assert scan.fresh[3]
    cos5 = np.cos(np.radians(5.0))
    assert scan.ranges_m[3] == pytest.approx((3.0 - fired_at_x - p3at.sonars[3].x_m) / cos5)
