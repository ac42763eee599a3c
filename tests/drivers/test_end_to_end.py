"""BBFH drives the emulated P3-AT to a goal through the hardware backend, in real time.

The same navigator as in simulation, fed by ``P3ATRobot.read()`` (odometry placed at the
start pose, sonar a few discs per SIP) and paced by the robot's own SIP clock. The robot is
``nfnav emulate p3at`` in a process of its own, as a real robot is on its own computer: the
OS schedules it apart from the driver's and the navigator's threads, so a loaded machine
does not starve its SIP clock through this process's GIL. Its ground truth (the simulator's
pose, not odometry, and its collision count) comes from ``--report`` when it stops.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from core.drivers.backend import P3ATRobot
from core.nav.registry import make_navigator
from core.robot_loop import world_pose
from core.robots import load_robot

from .emulator_helpers import START, emulator_process, room_args

# Over TCP the goal lies beyond the box that stands 2.5 m ahead (an avoidance); over the
# pty a nearer one keeps the test short (the serial path itself is what it checks).
GOALS_XY_M = {False: (4.0, 1.0), True: (1.5, 0.5)}
# Only a backstop, should the test process die without stopping its child.
CHILD_LIFETIME_S = 300


@pytest.mark.parametrize("pty", [False, True], ids=["tcp", "pty"])
def test_bbfh_reaches_the_goal(pty: bool, tmp_path: Path) -> None:
    goal = GOALS_XY_M[pty]
    # Made before the link is up: loading its compiled kernels takes this process seconds
    # of CPU, which must not compete with the driver's reader while its SIP watchdog runs.
    navigator = make_navigator("bbfh", load_robot("p3at"))
    navigator.reset(None)
    where = ["--pty"] if pty else ["--tcp", "0"]
    args = ["p3at", *where, *room_args(tmp_path), "--report"]
    with emulator_process(
        [*args, "--duration", str(CHILD_LIFETIME_S)], tmp_path / "emulator.log"
    ) as child:
        robot = P3ATRobot.connect(child.urls["p3at"])
        try:
            deadline = time.monotonic() + 40.0
            while not navigator.goal_reached and time.monotonic() < deadline:
                robot.wait_next(0.3)
                reading = robot.read()
                pose = world_pose(START, reading.odometry)
                robot.send(navigator.step(reading.to_observation(goal, pose)))
            why_stopped = robot.status.stop_reason  # the driver's, if it stopped the robot
            robot.stop("goal reached")
        finally:
            robot.close()
        child.stop()
        report = child.report()
    assert navigator.goal_reached, why_stopped
    true = report["true_pose"]
    assert math.hypot(true["x_m"] - goal[0], true["y_m"] - goal[1]) < 0.6
    assert report["collisions"] == 0
