"""``nfnav emulate``: a robot with its hub served by the CLI, used by the real clients."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from cli.main import main
from core.drivers.backend import P3ATRobot
from core.types import Command

CLI = [sys.executable, "-c", "from cli.main import main; raise SystemExit(main())"]


def test_emulated_robot_and_hub_over_tcp() -> None:
    args = ["emulate", "p3at", "--tcp", "0", "--hub-tcp", "0", "--map", "autolab16"]
    with subprocess.Popen(
        [*CLI, *args, "--duration", "8"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as proc:
        assert proc.stdout is not None
        urls = dict(proc.stdout.readline().strip().split(": ", 1) for _ in range(2))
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
            proc.terminate()
            _, err = proc.communicate(timeout=5)
    assert "Traceback" not in err


def test_bad_input_exits_2_with_a_message(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "p3at", "--map", "no-such-map", "--duration", "0"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["emulate", "p3at", "--map", "cluttered", "--corruption", "-1"]) == 2
    assert "probability" in capsys.readouterr().err
