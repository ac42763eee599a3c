"""The simulated laser range finder (SICK LMS200 on the P3-AT) against rays cast by hand.

Every test runs the real pymunk simulator. The hand-cast reference is plain geometry: the
distance from the laser's mount to the first of the room's planes along each beam.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core.loop import ControlLoop
from core.maps.model import Bounds, Map
from core.nav.vff import VFFNavigator
from core.robots import LaserSpec, RobotSpec
from core.sim import SimConfig, Simulator, SonarNoise
from core.sim.config import LaserScan
from core.sim.laser import LaserRig
from core.types import Command, FloatArray, Pose2D
from tests.sim.conftest import open_map, wall_at_x

# The room: inner faces of the boundary walls, and one wall whose west face is x = WALL_X.
ROOM = Bounds(-3.0, -2.5, 4.0, 2.5)
WALL_X = 2.0
POSE = Pose2D(-0.4, 0.3, 0.35)


def exact(robot: RobotSpec) -> RobotSpec:
    """The robot with a noiseless, unquantised laser."""
    assert robot.laser is not None
    return replace(robot, laser=replace(robot.laser, noise_sigma_m=0.0, resolution_m=0.0))


def room() -> Map:
    return Map("room", ROOM, (wall_at_x(WALL_X, half_length_m=5.0),), boundary_walls=True)


def laser_sim(world: Map, robot: RobotSpec, pose: Pose2D = POSE, seed: int = 0) -> Simulator:
    return Simulator(world, robot, pose, SimConfig(sensors="sonar+laser", seed=seed))


def scan_of(sim: Simulator) -> LaserScan:
    scan = sim.sense_laser()
    assert scan is not None
    return scan


def hand_cast(
    spec: LaserSpec, pose: Pose2D, planes_x: list[float], planes_y: list[float]
) -> FloatArray:
    """Distance from the mount along each beam to the nearest plane ahead of it."""
    c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
    ox = pose.x_m + c * spec.x_m - s * spec.y_m
    oy = pose.y_m + s * spec.x_m + c * spec.y_m
    out = []
    for angle in spec.beam_angles_rad():
        dx, dy = math.cos(pose.heading_rad + angle), math.sin(pose.heading_rad + angle)
        ts = [(px - ox) / dx for px in planes_x if abs(dx) > 1e-12]
        ts += [(py - oy) / dy for py in planes_y if abs(dy) > 1e-12]
        out.append(min([t for t in ts if t > 0.0] + [spec.max_range_m]))
    return np.array(out)


def room_truth(spec: LaserSpec, pose: Pose2D = POSE) -> FloatArray:
    return hand_cast(spec, pose, [ROOM.xmin_m, WALL_X], [ROOM.ymin_m, ROOM.ymax_m])


# -- the model as data ------------------------------------------------------------------


def test_p3at_carries_an_lms200_and_the_car_none(p3at: RobotSpec, car: RobotSpec) -> None:
    laser = p3at.laser
    assert laser is not None and "LMS200" in laser.model
    assert laser.beam_count == 181
    angles = laser.beam_angles_rad()
    assert math.isclose(angles[0], -math.pi / 2) and math.isclose(angles[-1], math.pi / 2)
    assert math.isclose(angles[90], 0.0, abs_tol=1e-12)
    assert np.allclose(np.diff(angles), math.radians(1.0))
    assert (laser.x_m, laser.y_m, laser.heading_rad) == (0.16, 0.0, 0.0)
    assert laser.max_range_m == 8.0
    assert math.isclose(laser.noise_sigma_m, 0.005) and math.isclose(laser.resolution_m, 0.01)
    assert laser.scan_rate_hz == 75.0
    assert car.laser is None


def test_laser_spec_rejects_a_fov_that_is_not_whole_steps() -> None:
    with pytest.raises(ValueError, match="whole number of steps"):
        LaserSpec(0.0, 0.0, 0.0, math.radians(180), math.radians(0.7), 8.0, 0.0, 0.0, 75.0)
    with pytest.raises(ValueError, match="max_range_m"):
        LaserSpec(0.0, 0.0, 0.0, math.pi, math.radians(1), 0.0, 0.0, 0.0, 75.0)


# -- configuration ----------------------------------------------------------------------


def test_sensors_default_to_sonar_and_bad_names_list_the_allowed_ones() -> None:
    assert SimConfig().sensors == "sonar"
    with pytest.raises(ValueError) as err:
        SimConfig(sensors="lidar")  # type: ignore[arg-type]
    text = str(err.value)
    assert "'lidar'" in text
    for allowed in ("'sonar'", "'laser'", "'sonar+laser'"):
        assert allowed in text


@pytest.mark.parametrize("sensors", ["laser", "sonar+laser"])
def test_a_laser_on_a_robot_without_one_is_refused(car: RobotSpec, sensors: str) -> None:
    cfg = SimConfig(sensors=sensors)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"robot 'car' has none"):
        Simulator(open_map(), car, Pose2D(0.0, 0.0), cfg)


def test_sonar_only_has_no_laser(p3at: RobotSpec) -> None:
    sim = Simulator(open_map(), p3at, Pose2D(0.0, 0.0))
    assert sim.sense_laser() is None
    assert sim.snapshot().laser is None


def test_laser_alone_turns_the_sonar_off_but_keeps_its_shape(p3at: RobotSpec) -> None:
    # A wall 1 m ahead that the sonar would see: with the sonar off, nothing is fresh and
    # every disc reads its maximum range; the laser sees the wall.
    world = open_map(wall_at_x(1.0))
    for firing in (False, True):
        sim = Simulator(
            world, p3at, Pose2D(0.0, 0.0), SimConfig(sensors="laser", firing_order=firing)
        )
        for _ in range(3):
            scan = sim.sense()
            assert scan.ranges_m.shape == (len(p3at.sonars),)
            assert not scan.fresh.any()
            assert (scan.ranges_m == p3at.sonar_max_range_m).all()
            sim.step(Command(0.1, 0.0), 0.1)
        assert set(sim.snapshot().sonar_ranges_m) == {p3at.sonar_max_range_m}
        assert scan_of(sim).ranges_m[90] < 1.0


# -- geometry against rays cast by hand ---------------------------------------------------


def test_noiseless_ranges_are_the_geometric_distances(p3at: RobotSpec) -> None:
    robot = exact(p3at)
    assert robot.laser is not None
    scan = scan_of(laser_sim(room(), robot))
    truth = room_truth(robot.laser)
    assert scan.ranges_m.shape == (181,)
    assert (truth < robot.laser.max_range_m).all()  # every beam ends on a wall
    assert np.abs(scan.ranges_m - truth).max() < 1e-3
    assert np.array_equal(scan.angles_rad, np.array(robot.laser.beam_angles_rad()))
    assert (scan.mount_x_m, scan.mount_y_m, scan.max_range_m) == (0.16, 0.0, 8.0)


def test_noisy_ranges_stay_within_three_sigma_plus_resolution(p3at: RobotSpec) -> None:
    spec = p3at.laser
    assert spec is not None
    truth = room_truth(spec)
    sim = laser_sim(room(), p3at, seed=7)
    for _ in range(5):
        err = np.abs(scan_of(sim).ranges_m - truth)
        assert err.max() <= 3.0 * spec.noise_sigma_m + spec.resolution_m


def test_the_wall_ahead_is_at_its_distance(p3at: RobotSpec) -> None:
    # Facing the wall square on from 1.5 m: beam k reads (WALL_X - mount) / cos(angle k)
    # wherever that ray meets the wall before the side walls.
    robot = exact(p3at)
    spec = robot.laser
    assert spec is not None
    pose = Pose2D(0.5, 0.0, 0.0)
    scan = scan_of(laser_sim(room(), robot, pose))
    angles = np.array(spec.beam_angles_rad())
    ahead = WALL_X - (pose.x_m + spec.x_m)
    on_wall = np.abs(ahead * np.tan(angles)) < ROOM.ymax_m - 1e-6
    on_wall &= np.abs(angles) < math.pi / 2 - 1e-9
    assert on_wall.sum() > 90
    assert np.allclose(scan.ranges_m[on_wall], ahead / np.cos(angles[on_wall]), atol=1e-3)
    assert math.isclose(scan.ranges_m[90], ahead, abs_tol=1e-3)


def test_beams_without_an_obstacle_within_range_read_max_range(p3at: RobotSpec) -> None:
    # A 40 m open square: from the centre every wall is 20 m away, beyond the 8 m range.
    world = open_map(half_size_m=20.0)
    scan = scan_of(laser_sim(world, p3at, Pose2D(0.0, 0.0, 0.2)))
    assert (scan.ranges_m == 8.0).all()  # exactly: no noise on a missing echo
    # A wall 9 m ahead is beyond range too; one 7 m ahead is seen.
    far = scan_of(laser_sim(open_map(wall_at_x(9.0 + 0.16), half_size_m=20.0), p3at, Pose2D(0, 0)))
    assert far.ranges_m[90] == 8.0
    near = scan_of(laser_sim(open_map(wall_at_x(7.0 + 0.16), half_size_m=20.0), p3at, Pose2D(0, 0)))
    assert abs(near.ranges_m[90] - 7.0) <= 3 * 0.005 + 0.01


def test_the_robot_does_not_see_itself_and_rays_follow_the_body(p3at: RobotSpec) -> None:
    # Turned and moved: the scan follows the body, and the mount inside the footprint
    # does not hit the robot's own shape.
    robot = exact(p3at)
    assert robot.laser is not None
    pose = Pose2D(1.0, -0.7, -2.4)
    scan = scan_of(laser_sim(room(), robot, pose))
    assert np.abs(scan.ranges_m - room_truth(robot.laser, pose)).max() < 1e-3


def test_the_public_query_gives_the_same_ranges(p3at: RobotSpec) -> None:
    robot = exact(p3at)
    assert robot.laser is not None
    sim = laser_sim(room(), robot)
    fast = LaserRig(sim._space, robot.laser, robot.body_offset_m)
    slow = LaserRig(sim._space, robot.laser, robot.body_offset_m, use_cffi=False)
    assert fast.uses_cffi and not slow.uses_cffi
    for x, y, h in ((0.0, 0.0, 0.0), (1.2, -0.4, 2.0), (-2.0, 1.5, -1.0)):
        (rf, ef), (rs, es) = fast.measure(x, y, h), slow.measure(x, y, h)
        assert np.array_equal(ef, es)
        assert np.allclose(rf, rs, rtol=0.0, atol=1e-9)


# -- noise ----------------------------------------------------------------------------------


def test_seeded_noise_is_reproducible(p3at: RobotSpec) -> None:
    a, b, c = (laser_sim(room(), p3at, seed=s) for s in (3, 3, 4))
    scans_a = [scan_of(a).ranges_m for _ in range(4)]
    scans_b = [scan_of(b).ranges_m for _ in range(4)]
    assert all(np.array_equal(x, y) for x, y in zip(scans_a, scans_b, strict=True))
    assert not np.array_equal(scans_a[0], scan_of(c).ranges_m)
    assert not np.array_equal(scans_a[0], scans_a[1])  # fresh noise every scan
    a.reset(POSE)
    assert np.array_equal(scan_of(a).ranges_m, scans_b[0])  # reset replays the stream


def test_noise_has_the_stated_sigma_and_no_bias(p3at: RobotSpec) -> None:
    spec = p3at.laser
    assert spec is not None
    robot = replace(p3at, laser=replace(spec, resolution_m=0.0))
    sim = laser_sim(room(), robot, seed=11)
    truth = room_truth(spec)
    errors = np.concatenate([scan_of(sim).ranges_m - truth for _ in range(400)])
    assert errors.size == 400 * 181
    assert abs(errors.mean()) < 1e-4  # 0.1 mm; the mean's standard error is 0.02 mm
    assert abs(errors.std() / spec.noise_sigma_m - 1.0) < 0.03


def test_ranges_come_in_resolution_steps(p3at: RobotSpec) -> None:
    spec = p3at.laser
    assert spec is not None
    sim = laser_sim(room(), p3at, seed=5)
    truth = room_truth(spec)
    ranges = np.concatenate([scan_of(sim).ranges_m for _ in range(200)])
    steps = ranges / spec.resolution_m
    assert np.allclose(steps, np.round(steps), atol=1e-6)
    # Rounding adds a uniform error of variance q^2 / 12 to the 5 mm of noise.
    errors = ranges - np.tile(truth, 200)
    expected = math.sqrt(spec.noise_sigma_m**2 + spec.resolution_m**2 / 12.0)
    assert abs(errors.std() / expected - 1.0) < 0.1


def test_the_laser_leaves_the_sonar_noise_stream_alone(p3at: RobotSpec) -> None:
    noise = SonarNoise(kind="additive", sigma=0.05)
    sims = [
        Simulator(room(), p3at, POSE, SimConfig(noise=noise, seed=2, sensors=sensors))
        for sensors in ("sonar", "sonar+laser")
    ]
    for _ in range(3):
        sims[1].sense_laser()
        a, b = (s.sense().ranges_m for s in sims)
        assert np.array_equal(a, b)


# -- observation and snapshot ---------------------------------------------------------------


def test_the_loop_puts_the_scan_in_the_observation(p3at: RobotSpec) -> None:
    sim = laser_sim(room(), p3at)
    obs = ControlLoop(sim, VFFNavigator(p3at), (3.0, 0.0)).observe()
    assert obs.laser_ranges_m is not None and obs.laser_angles_rad is not None
    assert obs.laser_ranges_m.shape == obs.laser_angles_rad.shape == (181,)
    assert obs.laser_origin_m == (0.16, 0.0)
    assert obs.laser_max_range_m == 8.0
    assert obs.sonar_fresh.all()  # "sonar+laser": the sonar still runs
    plain = Simulator(room(), p3at, POSE)
    obs = ControlLoop(plain, VFFNavigator(p3at), (3.0, 0.0)).observe()
    assert obs.laser_ranges_m is None and obs.laser_angles_rad is None
    assert obs.laser_origin_m == (0.0, 0.0) and obs.laser_max_range_m == 0.0


def test_the_snapshot_places_the_scan_in_the_world(p3at: RobotSpec) -> None:
    robot = exact(p3at)
    sim = laser_sim(room(), robot)
    assert sim.snapshot().laser is not None  # a scan from the reset already
    scan = scan_of(sim)
    snap = sim.snapshot().laser
    assert snap is not None
    c, s = math.cos(POSE.heading_rad), math.sin(POSE.heading_rad)
    assert np.allclose(snap.origin_xy_m, (POSE.x_m + 0.16 * c, POSE.y_m + 0.16 * s))
    assert math.isclose(snap.heading_rad, POSE.heading_rad)
    assert snap.ranges_m == tuple(scan.ranges_m.tolist())
    assert snap.time_s == scan.time_s and snap.max_range_m == 8.0
    # The echoes land on the room's planes.
    r = np.array(snap.ranges_m)
    a = np.array(snap.angles_rad)
    hx = snap.origin_xy_m[0] + r * np.cos(a)
    hy = snap.origin_xy_m[1] + r * np.sin(a)
    gap = np.minimum.reduce(
        [
            np.abs(hx - WALL_X),
            np.abs(hx - ROOM.xmin_m),
            np.abs(hy - ROOM.ymin_m),
            np.abs(hy - ROOM.ymax_m),
        ]
    )
    assert gap.max() < 1e-3
    assert np.all((a >= -math.pi) & (a < math.pi))
