"""BBFH drives the emulated P3-AT to a goal through the hardware backend, in real time.

The same navigator as in simulation, fed by ``P3ATRobot.read()`` (odometry placed at the
start pose, sonar a few discs per SIP) and paced by the robot's own SIP clock.
"""

from __future__ import annotations

import math
import time

import pytest

from core.drivers.backend import P3ATRobot
from core.drivers.emulator import DeviceServer
from core.nav.registry import make_navigator
from core.robot_loop import world_pose
from core.robots import load_robot

from .emulator_helpers import START, device

# Over TCP the goal lies beyond the box that stands 2.5 m ahead (an avoidance); over the
# pty a nearer one keeps the test short (the serial path itself is what it checks).
GOALS_XY_M = {False: (4.0, 1.0), True: (1.5, 0.5)}


@pytest.mark.parametrize("pty", [False, True], ids=["tcp", "pty"])
def test_bbfh_reaches_the_goal(pty: bool) -> None:
    goal = GOALS_XY_M[pty]
    with DeviceServer(device(), port=0, pty=pty) as srv:
        robot = P3ATRobot.connect(srv.url)
        navigator = make_navigator("bbfh", load_robot("p3at"))
        navigator.reset(None)
        try:
            deadline = time.monotonic() + 40.0
            while not navigator.goal_reached and time.monotonic() < deadline:
                robot.wait_next(0.3)
                reading = robot.read()
                pose = world_pose(START, reading.odometry)
                robot.send(navigator.step(reading.to_observation(goal, pose)))
            robot.stop("goal reached")
            with srv.lock:
                true = srv.device.true_pose
                collided = srv.device.simulator.collisions
        finally:
            robot.close()
    assert navigator.goal_reached
    assert math.hypot(true.x_m - goal[0], true.y_m - goal[1]) < 0.6
    assert collided == 0
