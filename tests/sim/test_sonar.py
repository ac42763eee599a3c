"""Sonar beams against analytic distances: walls, cones, circles, clipping, both query paths."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pymunk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.maps.model import Obstacle, rectangle
from core.robots import RobotSpec, SonarMount
from core.sim import SimConfig, Simulator
from core.sim.sonar import SonarRig
from core.sim.world import build_static_shapes
from core.types import Pose2D
from tests.sim.conftest import open_map, wall_at_x


def _one_sonar(spec: RobotSpec, x_m: float = 0.2, heading_rad: float = 0.0) -> RobotSpec:
    """``spec`` with a single sonar on the body axis."""
    return dataclasses.replace(spec, sonars=(SonarMount(x_m, 0.0, heading_rad),), rear_sonars=())


def _room_ranges(spec: RobotSpec, pose: Pose2D, half_m: float, rays: int) -> np.ndarray:
    """Expected readings inside the empty square room [-half, half]^2, by ray-line algebra."""
    c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
    cone = spec.sonar_cone_rad
    spread = [0.0] if rays == 1 else [cone * (k / (rays - 1) - 0.5) for k in range(rays)]
    out = []
    for mount in spec.sonars:
        ox = pose.x_m + c * mount.x_m - s * mount.y_m
        oy = pose.y_m + s * mount.x_m + c * mount.y_m
        best = math.inf
        for d in spread:
            a = pose.heading_rad + mount.heading_rad + d
            ux, uy = math.cos(a), math.sin(a)
            for origin, direction in ((ox, ux), (oy, uy)):
                if abs(direction) > 1e-12:
                    wall = half_m if direction > 0 else -half_m
                    best = min(best, (wall - origin) / direction)
        out.append(min(max(best, spec.sonar_min_range_m), spec.sonar_max_range_m))
    return np.array(out)


def test_facing_a_wall_the_beam_reads_the_nearest_ray_in_its_cone(p3at: RobotSpec) -> None:
    world = open_map(wall_at_x(2.0))
    # P3-AT sonar 3 sits at (245, 27) mm facing +10 deg.
    mount = p3at.sonars[3]
    for rays, nearest_deg in ((1, 10.0), (3, 5.0), (5, 2.5)):
        sim = Simulator(world, p3at, Pose2D(0.0, 0.0, 0.0), SimConfig(rays_per_beam=rays))
        scan = sim.sense()
        expected = (2.0 - mount.x_m) / math.cos(math.radians(nearest_deg))
        assert scan.ranges_m[3] == pytest.approx(expected, abs=1e-9)
        assert scan.ranges_m[4] == pytest.approx(expected, abs=1e-9)  # mirror sonar at -10
        # Side sonars look along the wall's face and never reach it within 5 m.
        assert scan.ranges_m[0] == p3at.sonar_max_range_m
        assert scan.fresh.all()


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-1.5, 1.5),
    y=st.floats(-1.5, 1.5),
    heading=st.floats(-math.pi, math.pi),
)
def test_every_sonar_matches_ray_algebra_in_a_square_room(
    p3at: RobotSpec, x: float, y: float, heading: float
) -> None:
    pose = Pose2D(x, y, heading)
    sim = Simulator(open_map(half_size_m=2.5), p3at, pose)
    expected = _room_ranges(p3at, pose, 2.5, rays=3)
    np.testing.assert_allclose(sim.sense().ranges_m, expected, atol=1e-9)


def test_car_sonars_are_mounted_about_the_rear_axle(car: RobotSpec) -> None:
    pose = Pose2D(-0.5, 0.3, 0.7)
    sim = Simulator(open_map(half_size_m=2.5), car, pose)
    np.testing.assert_allclose(sim.sense().ranges_m, _room_ranges(car, pose, 2.5, 3), atol=1e-9)


def test_cone_edge_ray_finds_a_post_the_axis_misses(p3at: RobotSpec) -> None:
    spec = _one_sonar(p3at)
    # A post 2 m out, 14 deg off the axis: only the +15 deg edge ray can touch it.
    bearing = math.radians(14.0)
    centre = (0.2 + 2.0 * math.cos(bearing), 2.0 * math.sin(bearing))
    post = Obstacle("circle", (centre,), radius_m=0.1)
    world = open_map(post, half_size_m=20.0)
    axis_only = Simulator(world, spec, Pose2D(0.0, 0.0, 0.0), SimConfig(rays_per_beam=1))
    assert axis_only.sense().ranges_m[0] == spec.sonar_max_range_m
    cone = Simulator(world, spec, Pose2D(0.0, 0.0, 0.0), SimConfig(rays_per_beam=3))
    # Ray from (0.2, 0) at +15 deg against the circle: |o + t u - c| = r.
    u = np.array([math.cos(math.radians(15.0)), math.sin(math.radians(15.0))])
    w = np.array([0.2, 0.0]) - np.array(centre)
    b = float(w @ u)
    t = -b - math.sqrt(b * b - (float(w @ w) - 0.1**2))
    assert cone.sense().ranges_m[0] == pytest.approx(t, abs=1e-9)


def test_readings_are_clipped_to_the_sonar_range(p3at: RobotSpec) -> None:
    spec = _one_sonar(p3at, x_m=0.25)
    close = Simulator(open_map(wall_at_x(0.33)), spec, Pose2D(0.0, 0.0, 0.0))
    assert close.sense().ranges_m[0] == spec.sonar_min_range_m
    empty = Simulator(open_map(walls=False), spec, Pose2D(0.0, 0.0, 0.0))
    assert empty.sense().ranges_m[0] == spec.sonar_max_range_m


def test_thick_polyline_echo_comes_from_its_face(p3at: RobotSpec) -> None:
    spec = _one_sonar(p3at)
    wall = Obstacle("polyline", ((3.0, -2.0), (3.0, 2.0)), thickness_m=0.4)
    sim = Simulator(open_map(wall), spec, Pose2D(0.0, 0.0, 0.0))
    assert sim.sense().ranges_m[0] == pytest.approx(3.0 - 0.2 - 0.2, abs=1e-9)


def test_rays_ignore_the_robot_itself(p3at: RobotSpec) -> None:
    # A rear sonar's cone crosses the body's own corner region; nothing else is near.
    sim = Simulator(open_map(walls=False), p3at, Pose2D(0.0, 0.0, 0.0))
    assert (sim.sense().ranges_m == p3at.sonar_max_range_m).all()


def test_fast_and_public_query_paths_agree(p3at: RobotSpec) -> None:
    rng = np.random.default_rng(7)
    obstacles = [
        rectangle(x, y, x + w, y + h)
        for x, y, w, h in zip(
            rng.uniform(-6, 5, 30),
            rng.uniform(-6, 5, 30),
            rng.uniform(0.2, 1.0, 30),
            rng.uniform(0.2, 1.0, 30),
            strict=True,
        )
    ]
    obstacles.append(Obstacle("circle", ((1.0, 1.0),), radius_m=0.3))
    obstacles.append(Obstacle("polyline", ((-3.0, 2.0), (0.0, 4.0), (3.0, 2.5)), thickness_m=0.1))
    space = pymunk.Space()
    space.add(*build_static_shapes(space.static_body, open_map(*obstacles, half_size_m=7.0)))
    fast = SonarRig(space, p3at, 3, use_cffi=True)
    public = SonarRig(space, p3at, 3, use_cffi=False)
    assert fast.uses_cffi and not public.uses_cffi
    for x, y, heading in zip(
        rng.uniform(-6, 6, 40), rng.uniform(-6, 6, 40), rng.uniform(-3, 3, 40), strict=True
    ):
        r1, e1, i1 = fast.measure(x, y, heading, want_incidence=True)
        r2, e2, i2 = public.measure(x, y, heading, want_incidence=True)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(e1, e2)
        assert i1 is not None and i2 is not None
        np.testing.assert_allclose(i1, i2, atol=1e-12)
        sub = [1, 5, 14]
        r3, _, _ = fast.measure(x, y, heading, beams=sub)
        np.testing.assert_array_equal(r3, r1[sub])
