"""The robot loop's frames: odometry placed in the world, re-anchored on request."""

from __future__ import annotations

import math
import time

from hypothesis import given
from hypothesis import strategies as st

from core.drivers.backend import P3ATRobot
from core.drivers.emulator import DeviceServer
from core.nav.registry import make_navigator
from core.robot_loop import RobotLoop, relative_pose, world_pose
from core.robots import load_robot
from core.types import Command, Pose2D

from .emulator_helpers import device

coord = st.floats(-50.0, 50.0)
angle = st.floats(-math.pi, math.pi)
poses = st.builds(Pose2D, coord, coord, angle)


@given(poses, poses)
def test_relative_pose_inverts_world_pose(base: Pose2D, odometry: Pose2D) -> None:
    back = relative_pose(base, world_pose(base, odometry))
    assert math.isclose(back.x_m, odometry.x_m, abs_tol=1e-9)
    assert math.isclose(back.y_m, odometry.y_m, abs_tol=1e-9)
    assert math.isclose(back.heading_rad, odometry.heading_rad, abs_tol=1e-9)


def test_set_pose_reanchors_and_motion_follows_in_the_new_frame() -> None:
    with DeviceServer(device(), port=0) as srv:
        robot = P3ATRobot.connect(srv.url)
        try:
            nav = make_navigator("bbfh", load_robot("p3at"))
            loop = RobotLoop(robot, nav, None, Pose2D(0.0, 0.0, 0.0))
            loop.cycle(Command.stop())
            placed = Pose2D(3.0, -1.0, math.pi / 2)  # "the robot stands here, facing north"
            loop.set_pose(placed)
            assert loop.placed_pose == placed
            loop.cycle(Command.stop())
            assert math.hypot(loop.pose.x_m - 3.0, loop.pose.y_m + 1.0) < 1e-6
            end = time.monotonic() + 1.0
            while time.monotonic() < end:  # drive forward: north in the placed frame
                robot.wait_next(0.3)
                loop.cycle(Command(0.3, 0.0))
            robot.stop("test over")
            moved = loop.pose
            assert moved.y_m - placed.y_m > 0.1 and abs(moved.x_m - placed.x_m) < 0.03
        finally:
            robot.close()
