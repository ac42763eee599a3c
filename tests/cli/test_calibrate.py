"""``nfnav calibrate`` turns the emulated P3-AT in place and fits its hub's hard iron."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest

from cli.main import main
from core.drivers.emulator import DeviceServer, EmulatorConfig, P3ATDevice
from core.drivers.hub import HubDevice, HubEmulatorConfig
from core.maps.model import Bounds, Map
from core.robot_calibration import load_calibration
from core.sim.sensors import SensorParams
from core.types import Pose2D


def test_calibrate_recovers_the_hubs_hard_iron(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    world = Map("open", Bounds(-5.0, -5.0, 5.0, 5.0), ())
    robot = P3ATDevice(world, Pose2D(0.0, 0.0, 0.3), EmulatorConfig())
    hub = HubDevice(robot.simulator, world, HubEmulatorConfig(seed=2), steps_sim=False)
    lock = threading.Lock()
    with (
        DeviceServer(robot, port=0, lock=lock) as srv,
        DeviceServer(hub, port=0, lock=lock, name="hub") as hub_srv,
    ):
        code = main(
            ["calibrate", "--port", srv.url, "--hub", hub_srv.url, "--turn-rate", "60",
             "--turns", "1.2", "--output", str(tmp_path / "hard_iron.json"), "--json"]
        )  # fmt: skip
        deadline = time.monotonic() + 2.0  # the STOP ramps the turn down
        while time.monotonic() < deadline:
            with lock:
                turn = robot.simulator.turn_rate_radps
            if abs(turn) < 1e-3:
                break
            time.sleep(0.05)
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    planted = SensorParams().imu.hard_iron_ut
    assert out["hard_iron_ut"][0] == pytest.approx(planted[0], abs=0.15)
    assert out["hard_iron_ut"][1] == pytest.approx(planted[1], abs=0.15)
    assert out["hard_iron_ut"][2] == 0.0
    assert out["samples"] > 200 and out["rms_error_ut"] < 1.5
    assert abs(turn) < 1e-3  # the robot was stopped at the end
    saved = load_calibration(tmp_path / "hard_iron.json")  # the same result, on disk
    assert list(saved.offset_ut) == pytest.approx(out["hard_iron_ut"], abs=1e-4)
    assert saved.n_samples == out["samples"]


def test_calibrate_needs_a_hub_that_answers(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["calibrate", "--port", "socket://127.0.0.1:9", "--hub", "socket://127.0.0.1:9"])
    assert code == 1 and "cannot connect" in capsys.readouterr().err
    assert main(["calibrate", "--port", "loop://", "--hub", "loop://", "--turns", "9"]) == 2
    assert "--turns" in capsys.readouterr().err
