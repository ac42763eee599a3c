"""``nfnav emulate``: a robot with its hub served by the CLI, used by the real clients."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from cli.main import main
from core.drivers.backend import P3ATRobot
from core.types import Command, Pose2D

from .emulator_helpers import emulator_process, room_args


def test_emulated_robot_and_hub_over_tcp(tmp_path: Path) -> None:
    args = ["p3at", "--tcp", "0", "--hub-tcp", "0", "--map", "autolab16", "--duration", "8"]
    with emulator_process(args, tmp_path / "emulator.log", labels=("p3at", "hub")) as child:
        urls = child.urls
        assert urls["p3at"].startswith("socket://127.0.0.1:")
        robot = P3ATRobot.connect(urls["p3at"], hub_url=urls["hub"])
        try:
            robot.read()
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                robot.send(Command(0.1, 0.4))
                time.sleep(0.05)
            reading = robot.read()
            hub_reading = reading.hub
            assert hub_reading is not None
            assert reading.to_observation(None).extras["hub"] is hub_reading
            assert reading.turn_rate_radps == pytest.approx(0.4, abs=0.02)
            # The hub rides on the same body: FRD gyro z is minus the CCW yaw rate.
            assert hub_reading.imu[-1].sample.gyro_radps[2] == pytest.approx(-0.4, abs=0.15)
            assert set(hub_reading.rssi) == {"ap_sw", "ap_nw", "ap_se", "ap_ne"}
        finally:
            robot.close()
        assert child.stop() == 0  # SIGTERM is a clean stop
    assert child.exit_lines == []  # no --report, nothing more printed
    assert "Traceback" not in child.stderr


def test_report_on_sigterm_is_the_simulators_truth(tmp_path: Path) -> None:
    """Driven into the box (its face at x = 2.5 m) from x = 1.5 m: the report has the world
    pose, where the odometry has its own frame started at OPEN, and the one contact."""
    start = Pose2D(1.5, 0.0, 0.0)
    args = ["p3at", "--pty", *room_args(tmp_path, start), "--report", "--duration", "60"]
    with emulator_process(args, tmp_path / "emulator.log") as child:
        robot = P3ATRobot.connect(child.urls["p3at"])
        try:
            end = time.monotonic() + 4.0  # about 1 m at 0.3 m/s: 0.69 m to the box
            while time.monotonic() < end:
                robot.send(Command(0.3, 0.0))
                time.sleep(0.05)
            robot.stop("test")
            time.sleep(0.3)
            odometry = robot.read().odometry
        finally:
            robot.close()
        assert child.stop() == 0
        report = child.report()
    true = report["true_pose"]
    assert report["collisions"] == 1
    assert true["x_m"] == pytest.approx(2.5 - 0.626 / 2, abs=0.02)  # the front at the box
    assert true["x_m"] == pytest.approx(start.x_m + odometry.x_m, abs=0.02)
    assert math.hypot(true["y_m"], true["heading_rad"]) < 0.02


def test_bad_input_exits_2_with_a_message(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "p3at", "--map", "no-such-map", "--duration", "0"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["emulate", "p3at", "--map", "cluttered", "--corruption", "-1"]) == 2
    assert "probability" in capsys.readouterr().err
