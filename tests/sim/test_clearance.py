"""Footprint clearance against analytic distances, overlap, search-window growth."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from core.maps.model import Obstacle, rectangle
from core.robots import RobotSpec
from core.sim import ClearanceProbe, Simulator, footprint_clearance
from core.sim.world import build_static_shapes
from core.types import Command, Pose2D
from tests.sim.conftest import open_map, wall_at_x


def test_distance_to_a_wall_ahead_and_beside(p3at: RobotSpec) -> None:
    world = open_map(wall_at_x(2.0), half_size_m=20.0)
    ahead = footprint_clearance(world, p3at, Pose2D(0.0, 0.0, 0.0))
    assert ahead == pytest.approx(2.0 - p3at.length_m / 2)
    beside = footprint_clearance(world, p3at, Pose2D(0.0, 0.0, math.pi / 2))
    assert beside == pytest.approx(2.0 - p3at.width_m / 2)
    # Rotated 45 deg the nearest point is a corner: centre-to-corner along the diagonal.
    turned = footprint_clearance(world, p3at, Pose2D(0.0, 0.0, math.pi / 4))
    corner_x = (p3at.length_m / 2 + p3at.width_m / 2) * math.cos(math.pi / 4)
    assert turned == pytest.approx(2.0 - corner_x)


def test_car_footprint_sits_ahead_of_the_rear_axle(car: RobotSpec) -> None:
    world = open_map(wall_at_x(2.0), half_size_m=20.0)
    got = footprint_clearance(world, car, Pose2D(0.0, 0.0, 0.0))
    assert got == pytest.approx(2.0 - car.body_offset_m - car.length_m / 2)


def test_circles_and_thick_polylines(p3at: RobotSpec) -> None:
    post = Obstacle("circle", ((0.0, 3.0),), radius_m=0.5)
    assert footprint_clearance(
        open_map(post, walls=False), p3at, Pose2D(0.0, 0.0, 0.0)
    ) == pytest.approx(3.0 - 0.5 - p3at.width_m / 2)
    wall = Obstacle("polyline", ((-2.0, -1.5), (2.0, -1.5)), thickness_m=0.3)
    assert footprint_clearance(
        open_map(wall, walls=False), p3at, Pose2D(0.0, 0.0, 0.0)
    ) == pytest.approx(1.5 - 0.15 - p3at.width_m / 2)


def test_overlap_reads_zero_and_empty_worlds_read_infinity(p3at: RobotSpec) -> None:
    block = rectangle(0.2, -0.1, 0.5, 0.1)
    assert footprint_clearance(open_map(block), p3at, Pose2D(0.0, 0.0, 0.0)) == 0.0
    inside = rectangle(-0.05, -0.05, 0.05, 0.05)  # wholly under the robot
    assert footprint_clearance(open_map(inside), p3at, Pose2D(0.0, 0.0, 0.0)) == 0.0
    assert footprint_clearance(open_map(walls=False), p3at, Pose2D(0.0, 0.0, 0.0)) == math.inf


def test_far_obstacles_are_found_by_growing_the_window(p3at: RobotSpec) -> None:
    world = open_map(rectangle(30.0, -1.0, 31.0, 1.0), half_size_m=50.0, walls=False)
    probe = ClearanceProbe(world, p3at)
    assert probe.clearance(Pose2D(0.0, 0.0, 0.0)) == pytest.approx(30.0 - p3at.length_m / 2)
    # A near obstacle in a crowded map wins over far ones in the first window.
    crowded = world.with_obstacles(
        (*world.obstacles, *(rectangle(-40.0 + i, 20.0, -39.5 + i, 20.5) for i in range(60)))
    )
    assert ClearanceProbe(crowded, p3at).clearance(Pose2D(19.0, 0.0, 0.0)) == pytest.approx(
        11.0 - p3at.length_m / 2
    )


def test_simulator_clearance_follows_the_robot_and_map_edits(p3at: RobotSpec) -> None:
    world = open_map(wall_at_x(2.0), half_size_m=20.0)
    sim = Simulator(world, p3at, Pose2D(0.0, 0.0, 0.0))
    sim.step(Command(0.5, 0.0), 2.0)
    assert sim.clearance_m() == pytest.approx(footprint_clearance(world, p3at, sim.pose))
    assert sim.clearance_m() < 2.0 - p3at.length_m / 2 - 0.5
    sim.set_map(world.with_obstacles((wall_at_x(1.5),)))
    assert sim.clearance_m() == pytest.approx(1.5 - sim.pose.x_m - p3at.length_m / 2)


def test_clearance_agrees_with_sampling_the_footprint_outline(p3at: RobotSpec) -> None:
    rng = np.random.default_rng(12)
    obstacles = [
        rectangle(x, y, x + w, y + h)
        for (x, y), (w, h) in zip(
            rng.uniform(-5, 4, (25, 2)), rng.uniform(0.2, 1.0, (25, 2)), strict=True
        )
    ]
    obstacles.append(Obstacle("circle", ((1.0, -1.0),), radius_m=0.4))
    obstacles.append(Obstacle("polyline", ((-4.0, 4.0), (0.0, 2.5), (4.0, 4.5)), thickness_m=0.2))
    world = open_map(*obstacles, half_size_m=6.0)
    space = pymunk.Space()
    space.add(*build_static_shapes(space.static_body, world))
    probe = ClearanceProbe(world, p3at)
    spacing_m = 0.005
    for x, y, heading in zip(
        rng.uniform(-5, 5, 30), rng.uniform(-5, 5, 30), rng.uniform(-3, 3, 30), strict=True
    ):
        pose = Pose2D(float(x), float(y), float(heading))
        corners = probe.corners(pose)
        outline = [
            corners[k] + f * (corners[(k + 1) % 4] - corners[k])
            for k in range(4)
            for f in np.linspace(0.0, 1.0, int(0.7 / spacing_m))
        ]
        hits = [space.point_query_nearest(tuple(p), 50.0, pymunk.ShapeFilter()) for p in outline]
        sampled = min(max(0.0, hit.distance) for hit in hits if hit is not None)
        got = probe.clearance(pose)
        if got == 0.0:
            assert probe.overlaps(pose)
        else:
            assert got <= sampled + 1e-9
            assert got >= sampled - spacing_m
