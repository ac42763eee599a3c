"""Walls stop the robot: no passing through, contact episodes counted once, driving away."""

from __future__ import annotations

import math

import pytest

from core.maps.model import Obstacle, rectangle
from core.robots import RobotSpec
from core.sim import SimConfig, Simulator
from core.types import Command, Pose2D
from tests.sim.conftest import open_map, wall_at_x

SLOP_M = 0.003  # resting overlap with a wall while pushing (the contact slop is 2 mm)


def _impact_m(speed_mps: float, dt_s: float = 0.02) -> float:
    """Largest overlap at impact: contacts are found after a substep's motion."""
    return speed_mps * dt_s + SLOP_M


def _front_x(sim: Simulator) -> float:
    return max(x for x, _ in sim.snapshot().footprint)


@pytest.mark.parametrize("speed_mps", [0.3, 0.75])
def test_driving_at_a_wall_stops_at_it_and_counts_one_episode(
    p3at: RobotSpec, speed_mps: float
) -> None:
    sim = Simulator(open_map(wall_at_x(2.0)), p3at, Pose2D(0.0, 0.0, 0.0))
    front = []
    for _ in range(80):  # 8 s: reaches the wall after ~2.5 s, then keeps pushing
        sim.step(Command(speed_mps, 0.0), 0.1)
        front.append(_front_x(sim))
    assert max(front) <= 2.0 + _impact_m(speed_mps)
    assert front[-1] == pytest.approx(2.0, abs=SLOP_M)
    assert sim.in_contact
    assert sim.collisions == 1
    assert abs(sim.speed_mps) < 1e-3
    assert sim.wheel_speed_mps == pytest.approx(speed_mps)


def test_after_a_collision_the_robot_backs_away_and_a_new_hit_counts_again(p3at: RobotSpec) -> None:
    sim = Simulator(open_map(wall_at_x(1.0)), p3at, Pose2D(0.0, 0.0, 0.0))
    sim.step(Command(0.5, 0.0), 3.0)
    assert sim.in_contact and sim.collisions == 1
    # The speed set-point first ramps down from +0.5 (pushing), then backs off.
    sim.step(Command(-0.3, 0.0), 3.0)
    assert not sim.in_contact
    assert _front_x(sim) < 1.0 - 0.3
    assert sim.collisions == 1
    sim.step(Command(0.3, 0.0), 4.0)
    assert sim.in_contact
    assert sim.collisions == 2


@pytest.mark.parametrize("dt_s", [0.02, 0.05])
@pytest.mark.parametrize(
    "wall",
    [
        Obstacle("polyline", ((1.525, -3.0), (1.525, 3.0)), thickness_m=0.05),
        rectangle(1.5, -3.0, 1.55, 3.0),
    ],
    ids=["polyline", "thin-rectangle"],
)
def test_no_tunnelling_through_thin_walls_at_top_speed(
    p3at: RobotSpec, car: RobotSpec, dt_s: float, wall: Obstacle
) -> None:
    for robot in (p3at, car):
        sim = Simulator(open_map(wall), robot, Pose2D(0.0, 0.0, 0.0), SimConfig(physics_dt_s=dt_s))
        for _ in range(50):
            sim.step(Command(robot.max_speed_mps, 0.0), 0.1)
            assert _front_x(sim) <= 1.5 + _impact_m(robot.max_speed_mps, dt_s), robot.name
        assert sim.collisions == 1


def test_sliding_along_a_wall_of_many_cells_is_one_episode(p3at: RobotSpec) -> None:
    cells = tuple(rectangle(2.0, y / 10, 2.1, (y + 1) / 10) for y in range(-50, 50))
    sim = Simulator(open_map(*cells), p3at, Pose2D(0.0, -3.0, math.radians(60)))
    ys = []
    for _ in range(80):
        sim.step(Command(0.5, 0.0), 0.1)
        ys.append(sim.pose.y_m)
        assert _front_x(sim) <= 2.0 + _impact_m(0.5)
    assert sim.in_contact
    assert sim.collisions == 1
    # It kept moving north along the wall instead of sticking.
    assert ys[-1] - ys[-20] > 0.2


def test_hitting_the_map_boundary_counts(p3at: RobotSpec) -> None:
    sim = Simulator(open_map(half_size_m=2.0), p3at, Pose2D(0.0, 0.0, math.pi))
    sim.step(Command(0.6, 0.0), 5.0)
    assert sim.collisions == 1
    assert min(x for x, _ in sim.snapshot().footprint) >= -2.0 - _impact_m(0.6)
